"""Trajectory-tracking sliding-mode control of robotic airships, from Python.

The Rust toolkit (``airship-smc``) behind a thin door: load or build a
scenario, fly its controllers, run Monte Carlo batches over the parameter
dispersion, check the feasibility of a specified time. Results are dicts,
numpy arrays and (with pandas installed) DataFrames, bit for bit the numbers
of the ``airship-sim`` and ``cargo xtask montecarlo`` command lines.

    >>> import airship_smc as smc
    >>> paper = smc.load_scenario("scenarios/paper.ron")
    >>> runs = smc.run(paper)
    >>> runs["ts-ntsmc-20"].summary["convergence_time_s"]
    19.625
    >>> batch = smc.montecarlo(paper, samples=64, seed=1)
    >>> batch.samples.groupby("label")["convergence_time_s"].median()

Errors raise :class:`ScenarioError` (the scenario) or
:class:`MonteCarloError` (the batch), with the command line's message and
the field, file, line and column as attributes.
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
    MonteCarloError,
    Scenario,
    ScenarioError,
)
from . import _native

__all__ = [
    "CODE_VERSION",
    "TRACE_COLUMNS",
    "MonteCarloError",
    "MonteCarloResult",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "feasibility",
    "load_scenario",
    "montecarlo",
    "run",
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


def _merge(base: Dict[str, Any], changes: Mapping[str, Any]) -> Dict[str, Any]:
    out = dict(base)
    for k, v in changes.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def with_changes(scenario: ScenarioLike, changes: Mapping[str, Any]) -> Scenario:
    """A new scenario: ``scenario`` with ``changes`` merged into its dict.

    Nested dicts merge key by key; any other value (a list, a number, an
    enum as ``{"Variant": {...}}``) replaces the old one. The result is
    validated like a file::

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


def run(scenario: ScenarioLike, trace: bool = True) -> Dict[str, RunResult]:
    """Flies every controller of ``scenario`` (a :class:`Scenario`, a file
    path or a dict), each on its own thread with the GIL released.

    Returns the runs by label, in scenario order.
    """
    s = _scenario(scenario)
    return {
        label: RunResult(label, summary, columns)
        for label, summary, columns in _native.run(s, trace)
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
) -> MonteCarloResult:
    """Runs samples ``0..samples`` of the batch with master ``seed`` over
    the scenario's dispersion, on ``jobs`` threads (None: every core).

    The same numbers as ``cargo xtask montecarlo --samples N --seed S``
    (whatever the thread count). The GIL is released while samples fly.
    ``progress``: True for a bar on stderr (tqdm's if installed), or a
    callable ``progress(done, total)`` called after each chunk of samples;
    Ctrl-C stops the batch.
    """
    s = _scenario(scenario)
    cb: Optional[Callable[[int, int], Any]]
    if progress is True:
        cb = _Bar()
    elif progress is False or progress is None:
        cb = None
    else:
        cb = progress
    columns, dtypes, summary = _native.montecarlo(s, samples, seed, jobs, cb)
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
