"""Long calls release the GIL; results do not depend on the thread count."""
import os
import subprocess
import sys
import threading
import time

import uavcoop


def test_gil_is_released_during_a_large_plan():
    s = uavcoop.generate(uavs=10, targets=3, threats=100_000, seed=1, size=(94868.0, 94868.0))
    count = 0
    done = threading.Event()

    def counter():
        nonlocal count
        while not done.is_set():
            count += 1

    t = threading.Thread(target=counter)
    t.start()
    time.sleep(0.05)
    before = count
    start = time.perf_counter()
    p = uavcoop.plan(s)
    elapsed = time.perf_counter() - start
    during = count - before
    done.set()
    t.join()
    assert len(p.routes) == 10
    # Holding the GIL for the whole plan would freeze the counter; released, it runs at full
    # speed (millions per second) while Rust plans on the other core.
    assert elapsed > 0.2, elapsed
    assert during > 10_000 * elapsed, (during, elapsed)


SCRIPT = """
import sys, uavcoop
s = uavcoop.generate(uavs=12, targets=4, threats=3000, popups=3, seed=5)
sys.stdout.write(uavcoop.plan(s).to_json())
sys.stdout.write(uavcoop.simulate(s).to_json())
"""


def test_results_do_not_depend_on_the_thread_count():
    from conftest import without_wall_times
    outs = []
    for n in ("1", "2", "3"):
        env = dict(os.environ, RAYON_NUM_THREADS=n)
        r = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True)
        outs.append(without_wall_times(r.stdout))
    assert outs[0] == outs[1] == outs[2]
