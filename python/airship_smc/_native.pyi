"""Type stubs of the extension module (crates/py). Use the package's
functions (``airship_smc.run``, ``airship_smc.montecarlo``, ...), which wrap
these in typed results."""

from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

CODE_VERSION: str
"""The code that computes results: version and git commit."""

TRACE_COLUMNS: List[str]
"""The columns of a run's trace (``trace.csv``), in order."""

class ScenarioError(ValueError):
    """A scenario that cannot be read or is invalid: the command line's
    message (``path:line:col: `field` = value: reason`` for a file)."""

    field: Optional[str]
    """The field path, e.g. ``controllers[1].law.t_s``."""
    path: Optional[str]
    line: Optional[int]
    col: Optional[int]

class MonteCarloError(ValueError):
    """A batch that cannot run (an argument out of range, a sample's plant
    or disturbances refused)."""

    field: Optional[str]
    """The argument at fault (``samples``, ``jobs``), if one is."""

class TuneError(ValueError):
    """A tuning that cannot run: a bad argument or ``tuning:`` section, an
    output folder that holds another tuning."""

    field: Optional[str]
    """The argument (``max_evals``) or section field at fault."""
    path: Optional[str]
    line: Optional[int]
    col: Optional[int]

class IdentifyError(ValueError):
    """An identification that cannot run: a log refused, a bad ``fit`` or
    argument, logs that do not match the scenario."""

    field: Optional[str]
    """The argument at fault (``fit``, ``windows_s``), if one is."""
    path: Optional[str]
    """The log or file at fault, if one is."""
    row: Optional[int]
    """The log's row (the header is row 1), if one is named."""
    column: Optional[str]
    """The log's column, if one is named."""

class Scenario:
    """A validated scenario (immutable)."""

    @staticmethod
    def load(path: str) -> "Scenario":
        """Reads and validates a RON scenario file."""
    @staticmethod
    def from_ron(text: str, path: str = "<string>") -> "Scenario":
        """Parses and validates RON text (``path`` names it in messages)."""
    @staticmethod
    def from_dict(d: Dict[str, Any]) -> "Scenario":
        """Builds and validates a scenario from a dict of the RON's fields."""
    def to_dict(self) -> Dict[str, Any]:
        """The scenario as nested dicts and lists (SI units)."""
    def to_ron(self) -> str:
        """The scenario as RON text."""
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> Optional[str]:
        """The file it was loaded from (None for text or a dict)."""
    @property
    def controllers(self) -> List[str]:
        """The controllers' labels, in scenario order."""

def run(
    scenario: Scenario,
    trace: bool = True,
    max_steps: Optional[int] = None,
    max_trace_rows: Optional[int] = None,
) -> List[Tuple[str, Dict[str, Any], Optional[Dict[str, npt.NDArray[np.float64]]]]]:
    """Per controller: label, summary, trace columns (or None)."""

def montecarlo(
    scenario: Scenario,
    samples: int,
    seed: int,
    jobs: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
    max_steps: Optional[int] = None,
) -> Tuple[Dict[str, Union[np.ndarray, List[Any]]], Dict[str, str], Dict[str, Any]]:
    """The table's columns, their pandas dtypes, and the batch summary."""

def feasibility(
    scenario: Scenario,
    t_s: Optional[List[float]] = None,
    step_s: float = 0.01,
    controller: Optional[str] = None,
) -> Dict[str, Any]:
    """``feasibility.json`` as a dict."""

def tune(
    scenario: Scenario,
    out: str,
    *,
    controller: Optional[str] = None,
    params: List[str] = ...,
    objective: Optional[str] = None,
    max_diverged: Optional[float] = None,
    min_converged_by_t_s: Optional[float] = None,
    limits: List[str] = ...,
    optimiser: Optional[str] = None,
    samples: Optional[int] = None,
    seed: Optional[int] = None,
    holdout_samples: Optional[int] = None,
    holdout_seed: Optional[int] = None,
    max_evals: Optional[int] = None,
    t_end_s: Optional[float] = None,
    jobs: Optional[int] = None,
    progress: bool = False,
) -> Tuple[Dict[str, Any], List[str]]:
    """``tune.json`` as a dict, and the files written under ``out``."""

def identify(
    scenario: Scenario,
    train: List[str],
    *,
    fit: List[str],
    test: List[str] = ...,
    out: Optional[str] = None,
    windows_s: Optional[List[float]] = None,
    max_iterations: int = 20,
    optimiser: str = "levenberg-marquardt",
    attitude_weight_m_per_rad: float = 0.3,
    stride: int = 6,
    half_window: int = 7,
    smoother_order: int = 3,
    equation_error_only: bool = False,
    plots: bool = True,
) -> Tuple[Dict[str, Any], Scenario, List[str]]:
    """``identify.json`` as a dict, the identified scenario, and the files
    written under ``out``."""
