"""Monte Carlo missions with attrition, locally or on a Ray cluster (issue 12).

A batch is ``points x policies x runs`` missions; run ``i`` is a pure function of the scenario,
the batch's inputs and ``i`` (its attrition seed derives from the batch seed, the point, the
policy and the run number), so the records do not depend on where or in how many pieces the runs
are computed. ``engine="ray"`` splits ``0..len(batch)`` into chunks run as Ray tasks and
concatenates them in order: the same records as ``engine="local"``.
"""

from __future__ import annotations

import numbers
from typing import Any, Mapping, Optional, Sequence, Union

from ._core import Batch, Scenario, ScenarioError

SweepValue = Union[str, float, Sequence[float]]


def sweep_strings(sweep: Optional[Mapping[str, SweepValue]]) -> list[str]:
    """The CLI's ``--sweep`` strings of a dict: ``{"alpha": "0:1:0.1"}``, ``{"alpha": (0, 1, 0.1)}``
    (start, stop, step) or ``{"kappa": 2e5}`` (one value)."""
    out = []
    for name, value in (sweep or {}).items():
        if isinstance(value, str):
            out.append(f"{name}={value}")
        elif isinstance(value, numbers.Real) and not isinstance(value, bool):
            out.append(f"{name}={float(value)!r}")
        else:
            try:
                start, stop, step = value
            except (TypeError, ValueError):
                raise ScenarioError(f"sweep[{name!r}]: give \"start:stop:step\", (start, stop, step) or one number") from None
            try:
                start, stop, step = float(start), float(stop), float(step)
            except (TypeError, ValueError):
                raise ScenarioError(f"sweep[{name!r}]: start, stop and step must be numbers") from None
            out.append(f"{name}={start!r}:{stop!r}:{step!r}")
    return out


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
    """Run a Monte Carlo batch as ``uavcoop batch`` does; return its runs.

    Returns one record per run in index order (point, policy, run): dicts with the columns of
    runs.csv (``point, policy, run, seed``, one per swept parameter, ``targets_destroyed,
    success, end_time, uavs_lost, exposure_total``), or a pandas DataFrame of them when
    ``as_frame`` is true, or None (the default) and pandas is installed.

    ``engine="local"`` runs on this machine's cores (rayon, GIL released). ``engine="ray"`` runs
    ``chunks`` Ray tasks (default: 4 per CPU of the cluster, at most one per 50 runs) on the
    cluster ``ray.init()`` connected to (started locally if none), one core each.
    """
    if engine not in ("local", "ray"):
        raise ScenarioError(f"engine: {engine!r} must be \"local\" or \"ray\"")
    if isinstance(policies, str):
        policies = [p for p in policies.split(",") if p]
    b = Batch(scenario, runs, seed, list(policies), sweep_strings(sweep))
    n = len(b)
    if engine == "local":
        records = b.run_range(0, n)
    else:
        records = _run_on_ray(b, n, chunks)
    return _frame(records, as_frame)


def _run_on_ray(b: Batch, n: int, chunks: Optional[int]) -> list[dict]:
    try:
        import ray
    except ImportError:
        raise ScenarioError("engine=\"ray\" needs Ray: pip install ray") from None
    if not ray.is_initialized():
        ray.init()
    if chunks is None:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        chunks = max(1, min(4 * cpus, n // 50 or 1))
    if not isinstance(chunks, int) or isinstance(chunks, bool) or chunks < 1:
        raise ScenarioError(f"chunks: {chunks!r} must be a positive integer")
    chunks = min(chunks, max(n, 1))
    bounds = [n * k // chunks for k in range(chunks + 1)]
    task = ray.remote(num_cpus=1)(_chunk)
    shared = ray.put(b)
    parts = ray.get([task.remote(shared, bounds[k], bounds[k + 1]) for k in range(chunks)])
    return [r for part in parts for r in part]


def _chunk(b: Batch, start: int, stop: int) -> list[dict]:
    # One core per task (num_cpus=1): a one-thread pool, not the worker's global one.
    return b.run_range(start, stop, threads=1)


def _frame(records: list[dict], as_frame: Optional[bool]) -> Any:
    if as_frame is False:
        return records
    try:
        import pandas as pd
    except ImportError:
        if as_frame:
            raise ScenarioError("as_frame=True needs pandas: pip install pandas") from None
        return records
    return pd.DataFrame.from_records(records)
