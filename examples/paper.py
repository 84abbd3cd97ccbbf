"""The paper's mission from Python: plan, simulate, and draw it with matplotlib.

    pip install ./bindings/python matplotlib
    python examples/paper.py [OUT_DIR]

Prints the assignment, the costs and the mission summary. With matplotlib installed it also draws
the routes over the threats and the objective of every vehicle pattern (the paper's Fig. 9)
from the arrays, into OUT_DIR (default: the current directory).
"""
import sys
from pathlib import Path

import numpy as np

import uavcoop


def main(out_dir: Path) -> None:
    scenario = uavcoop.paper_scenario()
    plan = uavcoop.plan(scenario)
    print(plan)
    for uav, target in zip(scenario.uav_ids, plan.assignment):
        print(f"  {uav} -> {target}")
    print(f"objective (Eq. 3): {plan.objective:.4f}")
    with np.printoptions(precision=3, suppress=True):
        print("normalised threat cost (UAVs x targets):")
        print(plan.costs["mu_threat"])

    sim = uavcoop.simulate(scenario)
    summary = sim.summary
    print(sim)
    for target, t in summary["destroyed"].items():
        print(f"  {target} destroyed at {t:.1f} s")

    try:
        import matplotlib
    except ImportError:
        print("matplotlib is not installed: no plots (pip install matplotlib)")
        return
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    target_colour = {t: colours[i % len(colours)] for i, t in enumerate(scenario.target_ids)}

    fig, ax = plt.subplots(figsize=(9, 7))
    (x0, y0), (x1, y1) = scenario.region
    ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1, color="0.3"))
    t = scenario.threats
    ax.scatter(t[:, 0], t[:, 1], s=18 * t[:, 2], c="0.4", marker="^", label="threats")
    for route in plan.routes:
        xy = route.sample(10.0)
        ax.plot(xy[:, 0], xy[:, 1], color=target_colour[route.target], lw=1.5)
        ax.plot(*route.waypoints.T, ".", color=target_colour[route.target], ms=3)
        ax.annotate(route.uav, xy[0, :2], textcoords="offset points", xytext=(4, 4), fontsize=8)
    for uid, track in sim.tracks.items():
        ax.plot(track[:, 1], track[:, 2], color="0.2", lw=0.6, ls=":")
    targets = {d["id"]: d["position"] for d in scenario.to_dict()["target"]}
    for tid, (x, y) in targets.items():
        ax.plot(x, y, "*", ms=14, color=target_colour[tid])
        ax.annotate(tid, (x, y), textcoords="offset points", xytext=(6, -10), fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Planned routes (solid) and flown tracks (dotted)")
    fig.savefig(out_dir / "paper-routes.png", dpi=120, bbox_inches="tight")

    rows = [r for r in plan.patterns if r.get("objective") is not None]
    fig, ax = plt.subplots(figsize=(9, 4))
    labels = ["-".join(map(str, r["pattern"])) for r in rows]
    values = [r["objective"] for r in rows]
    best = int(np.argmin(values))
    ax.bar(range(len(rows)), values, color=["C3" if i == best else "C0" for i in range(len(rows))])
    ax.set_xticks(range(len(rows)), labels, rotation=90, fontsize=7)
    ax.set_ylabel("Eq. 3 objective")
    ax.set_title("Best assignment of each vehicle pattern (paper Fig. 9)")
    fig.savefig(out_dir / "paper-patterns.png", dpi=120, bbox_inches="tight")
    print(f"wrote {out_dir / 'paper-routes.png'} and {out_dir / 'paper-patterns.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("."))
