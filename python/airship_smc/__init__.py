"""Trajectory-tracking sliding-mode control of robotic airships, from Python.

The Rust toolkit (``airship-smc``) behind a thin door: load or build a
scenario, fly its controllers, run Monte Carlo batches over the parameter
dispersion, check the feasibility of a specified time, tune gains over the
dispersion, identify an airship from logged flights. Results are dicts,
numpy arrays and (with pandas installed) DataFrames, bit for bit the numbers
of the ``airship-sim`` and ``cargo xtask montecarlo`` command lines.

    >>> import airship_smc as smc
    >>> paper = smc.load_scenario("scenarios/paper.ron")
    >>> runs = smc.run(paper)
    >>> runs["ts-ntsmc-20"].summary["convergence_time_s"]
    19.625
    >>> batch = smc.montecarlo(paper, samples=64, seed=1)
    >>> batch.samples.groupby("label")["convergence_time_s"].median()

Errors raise :class:`ScenarioError` (the scenario), :class:`MonteCarloError`
(the batch), :class:`TuneError` (the tuning) or :class:`IdentifyError` (the
identification), with the command line's message and the field, file, line
and column (a log's row and column) as attributes.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, Callable, Dict, Mapping, Optional, Sequence, Union

import numpy as np

from ._native import (
    CODE_VERSION,
    TRACE_COLUMNS,
    IdentifyError,
    MonteCarloError,
    Scenario,
    ScenarioError,
    TuneError,
)
from . import _native

__all__ = [
    "CODE_VERSION",
    "TRACE_COLUMNS",
    "IdentifyError",
    "IdentifyResult",
    "MonteCarloError",
    "MonteCarloResult",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "TuneError",
    "TuneResult",
    "feasibility",
    "identify",
    "load_scenario",
    "montecarlo",
    "run",
    "tune",
    "with_changes",
]

ScenarioLike = Union[Scenario, str, "PathLike[str]", Mapping[str, Any]]
Progress = Union[bool, Callable[[int, int], Any], None]


def load_scenario(path: Union[str, "PathLike[str]"]) -> Scenario:
    """Reads and validates a RON scenario file (as ``airship-sim check``)."""
    return Scenario.load(str(path))


def _scenario(s: ScenarioLike) -> Scenario:
    if isinstance(s, Scenario):
        return s
    if isinstance(s, Mapping):
        return Scenario.from_dict(dict(s))
    return load_scenario(s)


def _is_variant(v: Any) -> bool:
    return isinstance(v, Mapping) and len(v) == 1 and str(next(iter(v)))[:1].isupper()


def _merge(base: Dict[str, Any], changes: Mapping[str, Any]) -> Dict[str, Any]:
    out = dict(base)
    for k, v in changes.items():
        old = out.get(k)
        switch = _is_variant(v) and _is_variant(old) and set(v) != set(old)
        if isinstance(v, Mapping) and isinstance(old, dict) and not switch:
            out[k] = _merge(old, v)
        else:
            out[k] = v
    return out


def with_changes(scenario: ScenarioLike, changes: Mapping[str, Any]) -> Scenario:
    """A new scenario: ``scenario`` with ``changes`` merged into its dict.

    Nested dicts merge key by key, an enum of the same variant too
    (``{"TsNtsmc": {"t_s": 25.0}}`` changes one gain); another variant
    (``{"Helix": {...}}`` for a ``{"PerAxis": {...}}``), a list or a number
    replaces the old value. The result is validated like a file::

        short = smc.with_changes(paper, {"sim": {"t_end_s": 60.0}})
    """
    return Scenario.from_dict(_merge(_scenario(scenario).to_dict(), changes))


def _frame(columns: Mapping[str, Any], dtypes: Optional[Mapping[str, str]] = None):
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - exercised without pandas
        raise ImportError(
            "a DataFrame needs pandas (pip install pandas); the columns are "
            "also available as numpy arrays"
        ) from e
    data = {}
    for name, col in columns.items():
        if isinstance(col, np.ndarray):
            data[name] = col
        else:
            data[name] = pd.array(col, dtype=(dtypes or {}).get(name, "string"))
    return pd.DataFrame(data)


@dataclass(frozen=True)
class RunResult:
    """One controller's run.

    ``summary`` is its entry of ``summary.json`` (outcome, convergence
    times, IAE, chattering, ...); ``trace`` maps each column of
    ``trace.csv`` (``t_s``, ``x`` .. ``yaw``, the reference ``x_d`` ..,
    the errors ``e_x`` .., the sliding variables ``s1`` .., ``u1`` ..,
    ``tau1`` ..) to a float64 array, or is None when not recorded.
    """

    label: str
    summary: Dict[str, Any]
    trace: Optional[Dict[str, np.ndarray]] = field(repr=False, default=None)

    def frame(self):
        """The trace as a pandas DataFrame (one row per logged sample)."""
        if self.trace is None:
            raise ValueError(f"{self.label}: run with trace=True to get a trace")
        return _frame(self.trace)


def run(
    scenario: ScenarioLike,
    trace: bool = True,
    max_steps: Optional[int] = None,
    max_trace_rows: Optional[int] = None,
) -> Dict[str, RunResult]:
    """Flies every controller of ``scenario`` (a :class:`Scenario`, a file
    path or a dict), each on its own thread with the GIL released.

    ``max_steps`` and ``max_trace_rows`` are the command line's limits on a
    run's cost, checked before it starts (None: its defaults, 1e9 steps and
    1e6 rows). Returns the runs by label, in scenario order.
    """
    s = _scenario(scenario)
    return {
        label: RunResult(label, summary, columns)
        for label, summary, columns in _native.run(s, trace, max_steps, max_trace_rows)
    }


@dataclass(frozen=True)
class MonteCarloResult:
    """A batch: ``columns`` of ``samples.csv`` (one row per sample and
    controller) and ``summary``, the batch's ``summary.json``."""

    columns: Dict[str, Any] = field(repr=False)
    summary: Dict[str, Any] = field(repr=False)
    dtypes: Dict[str, str] = field(repr=False, default_factory=dict)

    @property
    def samples(self):
        """The per-run table as a pandas DataFrame (the columns and dtypes
        of ``samples.csv`` read by pandas: counts ``uint64``, metrics
        ``float64`` with NaN where missing, text ``string``,
        ``converged_by_t_s`` nullable ``boolean``)."""
        return _frame(self.columns, self.dtypes)

    def controller(self, label: str) -> Dict[str, Any]:
        """The summary of one controller (its quantiles, success rate, ...)."""
        for c in self.summary["controllers"]:
            if c["label"] == label:
                return c
        labels = [c["label"] for c in self.summary["controllers"]]
        raise KeyError(f"no controller {label!r} in this batch (it has {labels})")


class _Bar:
    """A progress line on stderr (tqdm's when it is installed)."""

    def __init__(self) -> None:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            tqdm = None
        self._tqdm = tqdm
        self._bar = None

    def __call__(self, done: int, total: int) -> None:
        if self._tqdm is not None:
            if self._bar is None:
                self._bar = self._tqdm(total=total, unit="sample")
            self._bar.update(done - self._bar.n)
            if done == total:
                self._bar.close()
            return
        width = 30
        filled = width * done // max(total, 1)
        end = "\n" if done == total else ""
        sys.stderr.write(
            f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} samples{end}"
        )
        sys.stderr.flush()


def montecarlo(
    scenario: ScenarioLike,
    samples: int = 256,
    seed: int = 1,
    jobs: Optional[int] = None,
    progress: Progress = None,
    max_steps: Optional[int] = None,
) -> MonteCarloResult:
    """Runs samples ``0..samples`` of the batch with master ``seed`` over
    the scenario's dispersion, on ``jobs`` threads (None: every core).

    The same numbers as ``cargo xtask montecarlo --samples N --seed S``
    (whatever the thread count). The GIL is released while samples fly.
    ``progress``: True for a bar on stderr (tqdm's if installed), or a
    callable ``progress(done, total)``, called at most every 100 ms as
    samples complete; an exception from it, or Ctrl-C, stops the batch.
    ``max_steps``: the limit on one run's steps (``--max-steps``; None: 1e9).
    """
    s = _scenario(scenario)
    cb: Optional[Callable[[int, int], Any]]
    if progress is True:
        cb = _Bar()
    elif progress is False or progress is None:
        cb = None
    else:
        cb = progress
    columns, dtypes, summary = _native.montecarlo(s, samples, seed, jobs, cb, max_steps)
    return MonteCarloResult(columns, summary, dtypes)


def feasibility(
    scenario: ScenarioLike,
    t_s: Optional[Sequence[float]] = None,
    step_s: float = 0.01,
    controller: Optional[str] = None,
) -> Dict[str, Any]:
    """Whether the wrench a TS-NTSMC asks for at each specified time
    ``t_s`` fits the scenario's actuators (SPEC section 9): the
    ``feasibility.json`` of ``airship-sim feasibility`` as a dict.

    ``t_s``: the times to check, s (None: 1 to 100 s in 100 steps, the
    command line's default); ``controller``: the TS-NTSMC's label (None:
    the first one).
    """
    s = _scenario(scenario)
    return _native.feasibility(s, None if t_s is None else [float(t) for t in t_s], step_s, controller)


@dataclass(frozen=True)
class TuneResult:
    """A tuning: ``report`` is ``tune.json`` (every candidate, the winner,
    both sides of the held-out check, a verdict); ``tuned`` the scenario
    with the winner's gains (``tuned.ron``; None when no candidate beat
    the scenario's own); ``files`` what was written under the folder."""

    report: Dict[str, Any] = field(repr=False)
    tuned: Optional[Scenario]
    files: Sequence[str]

    @property
    def best(self) -> Optional[Dict[str, Any]]:
        """The winning candidate (its gains and in-sample evaluation)."""
        i = self.report["best"]
        return None if i is None else self.report["candidates"][i]


def tune(
    scenario: ScenarioLike,
    out: Union[str, "PathLike[str]"],
    *,
    controller: Optional[str] = None,
    params: Sequence[str] = (),
    objective: Optional[str] = None,
    max_diverged: Optional[float] = None,
    min_converged_by_t_s: Optional[float] = None,
    limits: Sequence[str] = (),
    optimiser: Optional[str] = None,
    samples: Optional[int] = None,
    seed: Optional[int] = None,
    holdout_samples: Optional[int] = None,
    holdout_seed: Optional[int] = None,
    max_evals: Optional[int] = None,
    t_end_s: Optional[float] = None,
    jobs: Optional[int] = None,
    progress: bool = False,
) -> TuneResult:
    """Tunes one controller's gains over the dispersion (SPEC 9.4), as
    ``cargo xtask tune`` does with the same arguments; each overrides the
    field of its name in the scenario's ``tuning:`` section.

    ``params`` are ``"name=lo:hi"`` or ``"name=lo:hi:log"``; ``objective``
    ``"p95:convergence_time_s"``-like; ``limits`` ``"p99:peak_force_n<=2000"``-like.
    Candidates are journalled under ``out``, so a rerun resumes; the GIL is
    released while they fly. ``progress`` prints a line per candidate on
    stderr.
    """
    s = _scenario(scenario)
    report, files = _native.tune(
        s,
        str(out),
        controller=controller,
        params=list(params),
        objective=objective,
        max_diverged=max_diverged,
        min_converged_by_t_s=min_converged_by_t_s,
        limits=list(limits),
        optimiser=optimiser,
        samples=samples,
        seed=seed,
        holdout_samples=holdout_samples,
        holdout_seed=holdout_seed,
        max_evals=max_evals,
        t_end_s=t_end_s,
        jobs=jobs,
        progress=progress,
    )
    tuned_ron = [f for f in files if f.endswith("tuned.ron")]
    tuned = load_scenario(tuned_ron[0]) if tuned_ron else None
    return TuneResult(report, tuned, files)


@dataclass(frozen=True)
class IdentifyResult:
    """An identification: ``report`` is ``identify.json`` (every estimate
    with its interval, bounds and why it is undetermined if it is; the
    correlations; each stage's account; the validation table; the
    dispersion); ``identified`` the base scenario with the identified
    airship and the fit's dispersion (``identified.ron``); ``files`` what
    was written under ``out`` (empty without one)."""

    report: Dict[str, Any] = field(repr=False)
    identified: Scenario
    files: Sequence[str]

    def parameters(self) -> Any:
        """A row per parameter (``identify.csv``'s columns), as a pandas
        DataFrame when pandas is installed, else a list of dicts."""
        rows = [
            {
                "name": p["name"],
                "base": p["base"],
                "value": p["value"],
                "std": p["std"],
                "ci95_lo": None if p["ci95"] is None else p["ci95"][0],
                "ci95_hi": None if p["ci95"] is None else p["ci95"][1],
                "lower_bound": p["bounds"][0],
                "upper_bound": p["bounds"][1],
                "at_bound": p["at_bound"],
                "undetermined": None
                if p["undetermined"] is None
                else (
                    p["undetermined"]
                    if isinstance(p["undetermined"], str)
                    else next(iter(p["undetermined"]))
                ),
                "poorly_determined": p["poorly_determined"],
                "equation_error": p["equation_error"],
            }
            for p in self.report["parameters"]
        ]
        try:
            import pandas as pd
        except ImportError:
            return rows
        return pd.DataFrame(rows)


def identify(
    scenario: ScenarioLike,
    train: Union[str, "PathLike[str]", Sequence[Union[str, "PathLike[str]"]]],
    *,
    fit: Union[str, Sequence[str]],
    test: Union[str, "PathLike[str]", Sequence[Union[str, "PathLike[str]"]]] = (),
    out: Optional[Union[str, "PathLike[str]"]] = None,
    windows_s: Optional[Sequence[float]] = None,
    max_iterations: int = 20,
    optimiser: str = "levenberg-marquardt",
    attitude_weight_m_per_rad: float = 0.3,
    stride: int = 6,
    half_window: int = 7,
    smoother_order: int = 3,
    equation_error_only: bool = False,
    plots: bool = True,
) -> IdentifyResult:
    """Identifies the scenario's airship from logged flights (SPEC 10), as
    ``airship-sim identify`` does with the same arguments
    (docs/identification.md): equation error, then output error over
    ``windows_s`` (default 3 s then whole segments, ``float("inf")``), and,
    with ``test`` logs, the base and the identified airship replayed side
    by side on them.

    ``train`` and ``test`` are log files (the toolkit's CSV or Parquet
    format, or the RGBlimp's); ``fit`` names the parameters and groups as
    ``--fit`` does (``"masses,buoyancy_ratio,aero"`` or a list, each with
    optional ``=lo..hi`` bounds). With ``out``, writes ``identify.json``,
    ``identify.csv``, ``identified.ron`` and the validation's files there.
    The GIL is released while it fits.
    """
    s = _scenario(scenario)

    def paths(logs):
        # One log may be given alone, as a path.
        return [str(logs)] if isinstance(logs, (str, PathLike)) else [str(p) for p in logs]

    report, identified, files = _native.identify(
        s,
        paths(train),
        # Split at commas as the command line's `--fit` is, so that the
        # report's config is the CLI's.
        fit=[part for f in ([fit] if isinstance(fit, str) else fit) for part in str(f).split(",") if part],
        test=paths(test),
        out=None if out is None else str(out),
        windows_s=None if windows_s is None else [float(w) for w in windows_s],
        max_iterations=max_iterations,
        optimiser=optimiser,
        attitude_weight_m_per_rad=attitude_weight_m_per_rad,
        stride=stride,
        half_window=half_window,
        smoother_order=smoother_order,
        equation_error_only=equation_error_only,
        plots=plots,
    )
    return IdentifyResult(report, identified, files)
