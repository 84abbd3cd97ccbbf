"""How much does Python cost? uavcoop.plan against the CLI's plan stages, same scenario.

    python bindings/python/bench/bench_plan.py [--threats 20000] [--uavs 50] [--targets 10] [--runs 5]

Generates the benchmark scenario (mean threat spacing 300 m, as `uavcoop bench plan`), then
prints, as medians over the runs:
- the CLI's plan stages: `timings.total` of the plan.json that `uavcoop plan` writes;
- `uavcoop.plan(s)` wall time seen from Python (argument conversion, planning, result object);
- the plan stages inside that call (`Plan.timings["total"]`);
- the overhead of the Python call over the CLI's plan stages, in percent.
The CLI binary is target/release/uavcoop or $UAVCOOP_BIN.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy  # noqa: F401  (imported up front: its first import is not the call's cost)

import uavcoop

REPO = Path(__file__).resolve().parents[3]
BIN = Path(os.environ.get("UAVCOOP_BIN", REPO / "target" / "release" / "uavcoop"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threats", type=int, default=20000)
    ap.add_argument("--uavs", type=int, default=50)
    ap.add_argument("--targets", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--pattern-budget", type=float, default=5.0,
                    help="seconds for the Fig. 9 table in both (default 5, the CLI's; 0 leaves it out)")
    a = ap.parse_args()
    side = 300.0 * math.sqrt(max(a.threats, 1))
    s = uavcoop.generate(uavs=a.uavs, targets=a.targets, threats=a.threats, seed=a.seed, size=(side, side))
    cli, wall, inner = [], [], []
    uavcoop.plan(s, pattern_budget=a.pattern_budget)  # warm-up: page in the library, start the thread pool
    with tempfile.TemporaryDirectory() as d:
        scen = Path(d) / "bench.toml"
        scen.write_text(s.to_toml())
        # Interleaved, so that both see the same machine load.
        for _ in range(a.runs):
            subprocess.run([str(BIN), "--quiet", "plan", str(scen), "--out", d + "/out",
                            "--pattern-budget", str(a.pattern_budget)], check=True)
            cli.append(json.loads((Path(d) / "out" / "plan.json").read_text())["timings"]["total"])
            t0 = time.perf_counter()
            p = uavcoop.plan(s, pattern_budget=a.pattern_budget)
            wall.append(time.perf_counter() - t0)
            inner.append(p.timings["total"])
    c, w, i = (statistics.median(x) for x in (cli, wall, inner))
    print(f"scenario: {a.threats} threats, {a.uavs} UAVs, {a.targets} targets, {side / 1000:.1f} km square; "
          f"pattern budget {a.pattern_budget:g} s; median of {a.runs} runs; {os.cpu_count()} CPUs")
    print(f"CLI plan stages (timings.total):     {c * 1000:8.1f} ms")
    print(f"uavcoop.plan() wall, from Python:    {w * 1000:8.1f} ms")
    print(f"  of which plan stages (timings):    {i * 1000:8.1f} ms")
    print(f"overhead of the Python call vs CLI:  {100 * (w / c - 1):+8.1f} %  (target <= +10 %)")
    t0 = time.perf_counter()
    costs = p.costs
    t1 = time.perf_counter()
    routes = p.routes
    t2 = time.perf_counter()
    samples = [r.sample(50.0) for r in routes]
    t3 = time.perf_counter()
    print(f"then: costs {(t1 - t0) * 1000:.1f} ms ({costs['threat'].shape}), routes {(t2 - t1) * 1000:.1f} ms, "
          f"sample(50 m) of {len(routes)} routes {(t3 - t2) * 1000:.1f} ms ({sum(len(x) for x in samples)} samples)")


if __name__ == "__main__":
    main()
