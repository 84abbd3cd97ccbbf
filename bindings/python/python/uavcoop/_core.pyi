"""Type stubs of the Rust extension ``uavcoop._core`` (re-exported by ``uavcoop``)."""

import os
import pathlib
from typing import Any, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

Solver = Literal["exact", "brute"]

class ScenarioError(ValueError):
    """Bad input (a scenario field, an argument or an array), refused with the CLI's message:
    the field and, for text, the line."""

    field: Optional[str]
    """The offending field or argument, e.g. ``uav[2].speed`` or ``points``."""
    line: Optional[int]
    """1-based line in the text, where known (TOML and JSON text, files)."""
    column: Optional[int]
    """1-based column in the line, where known (JSON)."""

class Scenario:
    """A validated mission scenario (FORMATS.md's scenario file)."""

    @staticmethod
    def load(path: Union[str, os.PathLike[str]]) -> Scenario:
        """Load a scenario file: JSON when the name ends in ``.json``, else TOML."""
    @staticmethod
    def from_toml(text: str) -> Scenario:
        """A scenario from TOML text."""
    @staticmethod
    def from_json(text: str) -> Scenario:
        """A scenario from JSON text (a scenario file, or plan.json's ``scenario`` section)."""
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Scenario:
        """A scenario from a dict with the scenario file's structure (as ``to_dict()`` gives)."""
    def to_dict(self) -> dict[str, Any]:
        """The scenario as a dict: defaults filled, headings in radians (plan.json's ``scenario``)."""
    def to_toml(self) -> str:
        """The scenario as TOML text (what ``uavcoop generate`` writes)."""
    def to_json(self) -> str:
        """The scenario as JSON text (plan.json's ``scenario`` section)."""
    @property
    def name(self) -> str:
        """The scenario's name."""
    @property
    def uav_ids(self) -> list[str]:
        """UAV ids, in scenario order."""
    @property
    def target_ids(self) -> list[str]:
        """Target ids, in scenario order."""
    @property
    def threats(self) -> npt.NDArray[np.float64]:
        """Known threats, (m, 3): x, y (m), strength."""
    @property
    def region(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((x_min, y_min), (x_max, y_max))`` (m)."""
    @property
    def notes(self) -> list[str]:
        """Remarks on how the input was read (as the CLI prints them)."""

class Route:
    """One UAV's route: target, waypoints and trajectory (plan.json's ``routes[i]``)."""

    @property
    def uav(self) -> str:
        """The UAV's id."""
    @property
    def target(self) -> str:
        """The target's id."""
    @property
    def waypoints(self) -> npt.NDArray[np.float64]:
        """(k, 2): where the trajectory crosses each portal (m)."""
    @property
    def waypoint_details(self) -> list[dict[str, Any]]:
        """Waypoints as plan.json's dicts (position, edge, window, midpoint, heading)."""
    @property
    def pieces(self) -> list[dict[str, Any]]:
        """Trajectory pieces as plan.json's dicts (kind, start, heading, length, curvature, ...)."""
    @property
    def length(self) -> float:
        """Trajectory length (m)."""
    @property
    def quality(self) -> dict[str, Any]:
        """Quality figures, as plan.json's ``quality``."""
    @property
    def keep_out(self) -> dict[str, Any]:
        """Keep-out figures, as plan.json's ``keep_out``."""
    def sample(self, step: float) -> npt.NDArray[np.float64]:
        """(n, 3) of x, y (m), heading (rad) every ``step`` m of arc length, both ends included."""

class Plan:
    """The t = 0 plan of a scenario (what plan.json holds)."""

    @property
    def scenario(self) -> Scenario:
        """The scenario as understood."""
    @property
    def costs(self) -> dict[str, npt.NDArray[np.float64]]:
        """N x M arrays ``threat``, ``length``, ``mu_threat``, ``mu_length``; NaN = unreachable."""
    @property
    def assignment(self) -> list[Optional[str]]:
        """Per UAV its target id, None where unassigned."""
    @property
    def objective(self) -> Optional[float]:
        """Eq. 3 at the optimum (None when no UAV reaches a target)."""
    @property
    def patterns(self) -> list[dict[str, Any]]:
        """The per-pattern table (paper Fig. 9), as plan.json's ``assignment.patterns``."""
    @property
    def routes(self) -> list[Route]:
        """One route per routed UAV, in scenario order."""
    @property
    def timings(self) -> dict[str, float]:
        """Stage wall times (s), as plan.json's ``timings``."""
    @property
    def notes(self) -> list[str]:
        """Notes a user must know about (plan.json's ``notes``)."""
    def to_json(self) -> str:
        """plan.json as text, as ``uavcoop plan`` writes it (apart from ``timings``)."""
    def _repr_svg_(self) -> str:
        """Paper Fig. 10 as SVG (Jupyter shows it inline)."""

class Simulation:
    """A finished mission simulation (what sim.json holds)."""

    @property
    def scenario(self) -> Scenario:
        """The scenario."""
    @property
    def plan(self) -> Plan:
        """The t = 0 plan."""
    @property
    def events(self) -> list[dict[str, Any]]:
        """Every event as sim.json's dicts (``kind``, ``t``, ...)."""
    @property
    def tracks(self) -> dict[str, npt.NDArray[np.float64]]:
        """Per UAV id: (n, 4) of t (s), x, y (m), heading (rad)."""
    @property
    def summary(self) -> dict[str, Any]:
        """sim.json's ``summary``."""
    @property
    def notes(self) -> list[str]:
        """Notes on the mission a user must know about."""
    def to_json(self) -> str:
        """sim.json as text, as ``uavcoop simulate`` writes it (apart from wall times)."""
    def _repr_svg_(self) -> str:
        """Paper Fig. 11 as SVG (Jupyter shows it inline)."""

class Batch:
    """A prepared Monte Carlo batch (points x policies x runs missions with attrition); run ``i``
    is a pure function of the inputs and ``i``. Pickles as its inputs."""

    def __init__(
        self,
        scenario: Scenario,
        runs: int,
        seed: int = 0,
        policies: Optional[Sequence[str]] = None,
        sweeps: Optional[Sequence[str]] = None,
    ) -> None:
        """Prepare a batch; ``sweeps`` are the CLI's ``--sweep`` strings (``"alpha=0:1:0.1"``)."""
    def __len__(self) -> int:
        """Total runs: parameter points x policies x runs."""
    @property
    def parameters(self) -> list[str]:
        """The swept parameters' names, in sweep order."""
    def run_range(self, start: int, stop: int, threads: Optional[int] = None) -> list[dict[str, Any]]:
        """Runs ``start..stop`` as runs.csv's rows (dicts), in index order (GIL released)."""

def paper_scenario() -> Scenario:
    """The paper's mission (SPEC §8), the CLI's default scenario."""

def generate(
    *,
    uavs: int,
    targets: int,
    threats: int,
    popups: int = 0,
    seed: int = 0,
    size: Optional[Sequence[float]] = None,
) -> Scenario:
    """A seeded random scenario, the same as ``uavcoop generate`` for the same arguments."""

def plan(scenario: Scenario, solver: Solver = "exact", pattern_budget: float = 5.0) -> Plan:
    """Plan the t = 0 decision as ``uavcoop plan`` does (GIL released)."""

def simulate(
    scenario: Scenario,
    solver: Solver = "exact",
    max_samples: Optional[int] = None,
    max_record_threats: Optional[int] = None,
) -> Simulation:
    """Fly the mission as ``uavcoop simulate`` does (GIL released)."""

def threat_cost(
    threats: Union[Scenario, npt.ArrayLike],
    points: npt.ArrayLike,
) -> npt.NDArray[np.float64]:
    """Threat cost J (Eq. 1) at (n, 2) ``points``: (n,) float64, within 1e-6 relative."""

def write_figures(
    result: Union[Plan, Simulation],
    out_dir: Union[str, os.PathLike[str]],
    heat_map: bool = False,
) -> list[pathlib.Path]:
    """Write the CLI's SVG figures of a plan (Figs. 2, 3, 8, 9, 10) or a simulation (also Fig. 11)."""
