"""The paper's Fig. 3 and the Monte Carlo convergence-time histogram, from Python.

    python python/examples/paper_figures.py --out target/py-figures

Fig. 3: the desired and actual trajectories in the x-y plane under NTSMC and
TS-NTSMC (t_s = 20 s and 30 s), from the airship's start at (50, -50, 10) m.
The histogram: each law's convergence time over airships drawn within
+-15 % of Table 1 (``--samples``, seed ``--seed``), as in the README.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import airship_smc as smc  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
STYLE = {
    "ntsmc": dict(color="tab:blue", ls="-", label="NTSMC"),
    "ts-ntsmc-20": dict(color="tab:green", ls="-.", label="TS-NTSMC, $t_s$ = 20 s"),
    "ts-ntsmc-30": dict(color="tab:purple", ls="--", label="TS-NTSMC, $t_s$ = 30 s"),
}


def fig3(runs: dict, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    any_run = next(iter(runs.values())).trace
    ax.plot(any_run["x_d"], any_run["y_d"], "r:", lw=2, label="desired")
    for label, r in runs.items():
        ax.plot(r.trace["x"], r.trace["y"], lw=1.2, **STYLE.get(label, {"label": label}))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Fig. 3: desired and actual trajectories")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper right", fontsize=8)
    path = out / "fig3_xy.png"
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return path


def histogram(batch: smc.MonteCarloResult, out: Path) -> Path:
    df = batch.samples
    labels = list(dict.fromkeys(df["label"]))
    fig, axes = plt.subplots(1, len(labels), figsize=(4.2 * len(labels), 3.4))
    for ax, label in zip(np.atleast_1d(axes), labels):
        runs = df[df["label"] == label]
        t = runs["convergence_time_s"].dropna()
        diverged = int((runs["outcome"] == "diverged").sum())
        never = len(runs) - len(t) - diverged
        ax.hist(t, bins=20, color=STYLE.get(label, {}).get("color", "gray"))
        note = ", ".join(f"{n} {what}" for n, what in [(diverged, "diverged"), (never, "never converged")] if n)
        ax.set_title(f"{label} ({note})" if note else label, fontsize=9)
        ax.set_xlabel("convergence time (s)")
    np.atleast_1d(axes)[0].set_ylabel("airships")
    fig.suptitle(f"{batch.summary['samples']} airships within ±15 % of Table 1", fontsize=10)
    path = out / "convergence_histogram.png"
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper.ron"))
    p.add_argument("--samples", type=int, default=64)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default="target/py-figures")
    a = p.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    paper = smc.load_scenario(a.scenario)
    start = time.perf_counter()
    runs = smc.run(paper)
    print(f"{paper.name}: {len(runs)} controllers in {time.perf_counter() - start:.2f} s")
    for label, r in runs.items():
        t = r.summary["convergence_time_s"]
        print(f"  {label:<14} converged at {t:.3f} s" if t is not None else f"  {label:<14} never converged")
    print("wrote", fig3(runs, out))

    start = time.perf_counter()
    batch = smc.montecarlo(paper, samples=a.samples, seed=a.seed, progress=True)
    print(f"{a.samples} samples in {time.perf_counter() - start:.2f} s")
    print(batch.samples.groupby("label", sort=False)["convergence_time_s"].describe()[["count", "50%", "max"]])
    print("wrote", histogram(batch, out))


if __name__ == "__main__":
    main()
