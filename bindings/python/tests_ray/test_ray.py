"""uavcoop.batch(engine="ray") on a local Ray cluster started here equals engine="local".

Run inside a loopback-only network namespace (.ci/run: `unshare -n`, `lo` up), because Ray
rewrites `_node_ip_address="127.0.0.1"` to the machine's external address and listens on every
interface otherwise; the test checks that every listening socket is on loopback.
"""
import ipaddress
import os

import pytest

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
ray = pytest.importorskip("ray")
import uavcoop  # noqa: E402


def listeners():
    """Local addresses of every listening TCP socket (IPv4 and IPv6) in this namespace."""
    out = []
    for name, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            lines = open(name).read().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            f = line.split()
            if f[3] != "0A":  # LISTEN
                continue
            addr_hex, port_hex = f[1].split(":")
            raw = bytes.fromhex(addr_hex)
            # /proc prints each 32-bit word in host (little-endian) order.
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            ip = ipaddress.ip_address(raw)
            if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped:
                ip = ip.ipv4_mapped
            out.append((ip, int(port_hex, 16)))
    return out


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    yield
    ray.shutdown()


def paper_with_losses():
    d = uavcoop.paper_scenario().to_dict()
    d["attrition"] = {"kappa": 2.0e5, "p_kill": 0.8, "seed": 1}
    return uavcoop.Scenario.from_dict(d)


def test_ray_equals_local(cluster):
    s = paper_with_losses()
    kw = dict(runs=60, seed=3, policies=["eq3", "nearest", "spread"], sweep={"alpha": (0.0, 1.0, 0.5)}, as_frame=False)
    local = uavcoop.batch(s, **kw)
    assert len(local) == 3 * 3 * 60
    for chunks in (None, 1, 7):
        assert uavcoop.batch(s, engine="ray", chunks=chunks, **kw) == local
    frame = uavcoop.batch(s, engine="ray", **{**kw, "as_frame": True})
    assert frame.to_dict("records") == local


def test_every_listener_is_loopback(cluster):
    ls = listeners()
    assert ls, "Ray is running, so something listens"
    assert all(ip.is_loopback for ip, _ in ls), ls
