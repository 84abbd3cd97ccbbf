"""Ray's overhead: uavcoop.batch with engine="ray" on a local cluster against engine="local".

    python bindings/python/bench/bench_batch.py [--runs 10000] [--cpus 2]

Runs the paper mission with attrition (kappa = 2e5, p_kill = 0.8), policy eq3, `--runs` runs,
first locally (rayon on every core), then as Ray tasks on a local cluster of `--cpus` CPUs
started here (loopback; time to start it is not counted), checks that the records are equal,
and prints runs/s of both and the overhead. Run it in a loopback-only network namespace to keep
Ray's listeners off the network: `unshare -n sh -c 'ip link set lo up && python ...'`.
"""
import argparse
import os
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

import uavcoop


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=10000)
    ap.add_argument("--cpus", type=int, default=2)
    ap.add_argument("--chunks", type=int, default=None)
    a = ap.parse_args()
    d = uavcoop.paper_scenario().to_dict()
    d["attrition"] = {"kappa": 2.0e5, "p_kill": 0.8, "seed": 1}
    s = uavcoop.Scenario.from_dict(d)
    kw = dict(runs=a.runs, seed=0, policies=["eq3"], as_frame=False)

    t0 = time.perf_counter()
    local = uavcoop.batch(s, **kw)
    t_local = time.perf_counter() - t0

    import ray
    ray.init(num_cpus=a.cpus, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    uavcoop.batch(s, engine="ray", **{**kw, "runs": 50})  # warm-up: workers start, import uavcoop
    t0 = time.perf_counter()
    remote = uavcoop.batch(s, engine="ray", chunks=a.chunks, **kw)
    t_ray = time.perf_counter() - t0
    ray.shutdown()

    assert remote == local, "ray and local records differ"
    print(f"paper mission with attrition, {a.runs} runs, policy eq3; {os.cpu_count()} CPUs here, Ray cluster of {a.cpus}")
    print(f"local (rayon):  {t_local:7.2f} s  {a.runs / t_local:8.0f} runs/s")
    print(f"ray:            {t_ray:7.2f} s  {a.runs / t_ray:8.0f} runs/s  (records equal)")
    print(f"Ray overhead:   {100 * (t_ray / t_local - 1):+7.1f} %  (target <= +20 %)")


if __name__ == "__main__":
    main()
