"""uavcoop: cooperative UAV mission planning (Zhu, Sun & Zhou, JGCD 2005) at Rust speed.

Plan and simulate missions in a notebook with numpy arrays::

    import uavcoop
    s = uavcoop.paper_scenario()
    p = uavcoop.plan(s)
    p.costs["threat"]          # N x M float64, NaN = unreachable
    p.routes[0].sample(10.0)   # (n, 3): x, y, heading
    sim = uavcoop.simulate(s)
    sim.tracks["U1"]           # (n, 4): t, x, y, heading
    runs = uavcoop.batch(s, runs=1000, sweep={"kappa": (1e5, 5e5, 1e5)})   # Monte Carlo, attrition

Every call runs the same library code as the ``uavcoop`` command line, so outputs match it
byte for byte (``Plan.to_json()`` is plan.json). Bad input raises :class:`ScenarioError`.
"""

from ._core import (
    Batch,
    Plan,
    Route,
    Scenario,
    ScenarioError,
    Simulation,
    __version__,
    generate,
    paper_scenario,
    plan,
    simulate,
    threat_cost,
    write_figures,
)
from .batch import batch

__all__ = [
    "Batch",
    "Plan",
    "Route",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "__version__",
    "batch",
    "generate",
    "paper_scenario",
    "plan",
    "simulate",
    "threat_cost",
    "write_figures",
]
