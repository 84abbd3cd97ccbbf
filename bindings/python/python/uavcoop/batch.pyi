from typing import Any, Mapping, Optional, Sequence, Union

from ._core import Scenario

SweepValue = Union[str, float, Sequence[float]]

def sweep_strings(sweep: Optional[Mapping[str, SweepValue]]) -> list[str]:
    """The CLI's ``--sweep`` strings of a dict (``{"alpha": (0, 1, 0.1)}`` → ``alpha=0.0:1.0:0.1``)."""

def batch(
    scenario: Scenario,
    runs: int,
    seed: int = 0,
    policies: Sequence[str] = ("eq3", "nearest", "spread"),
    sweep: Optional[Mapping[str, SweepValue]] = None,
    engine: str = "local",
    chunks: Optional[int] = None,
    as_frame: Optional[bool] = None,
) -> Any:
    """Monte Carlo runs as ``uavcoop batch``: list of dicts, or a pandas DataFrame; engine "local" or "ray"."""
