"""MAVSDK-Python's MissionRaw.import_qgroundcontrol_mission accepts every .plan.

mavsdk_server (shipped in the mavsdk wheel) is started on free local ports; a pymavlink
HEARTBEAT sent over loopback gives it a system. Nothing leaves 127.0.0.1.
"""
import asyncio
import socket
import threading

import pytest
from pymavlink import mavutil

from conftest import load_json

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import System  # noqa: E402


def free_port(kind):
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Heartbeat(threading.Thread):
    """A vehicle's HEARTBEAT to 127.0.0.1:port every 0.2 s: mavsdk_server waits for a system
    before it even starts its gRPC server."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
        self.stop = threading.Event()

    def run(self):
        while not self.stop.is_set():
            self.link.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_FIXED_WING, mavutil.mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)
            self.stop.wait(0.2)


async def import_all(paths):
    udp = free_port(socket.SOCK_DGRAM)
    grpc = free_port(socket.SOCK_STREAM)
    beat = Heartbeat(udp)
    beat.start()
    drone = None
    try:
        drone = System(port=grpc)
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{udp}"), 60)
        async for state in drone.core.connection_state():
            if state.is_connected:
                break
        results = {}
        for p in paths:
            results[p] = await drone.mission_raw.import_qgroundcontrol_mission(str(p))
        return results
    finally:
        if drone is not None:
            drone._stop_mavsdk_server()
        beat.stop.set()
        beat.join()
        beat.link.close()


def check(qgc_dir):
    paths = sorted(qgc_dir.glob("*.plan"))
    assert paths
    results = asyncio.run(import_all(paths))
    for p, data in results.items():
        plan = load_json(p)
        items = plan["mission"]["items"]
        got = data.mission_items
        assert len(got) == len(items), f"{p.name}: {len(got)} items imported of {len(items)}"
        for item, g in zip(items, got):
            assert g.command == item["command"] and g.frame == item["frame"]
            if item["frame"] == 3:
                assert abs(g.x - round(item["params"][4] * 1e7)) <= 1
                assert abs(g.y - round(item["params"][5] * 1e7)) <= 1
                assert abs(g.z - item["params"][6]) < 1e-3
        polygons = plan["geoFence"]["polygons"]
        print(f"{p.name}: MAVSDK imported {len(got)} mission items, "
              f"{len(data.geofence_items)} geofence items ({len(polygons)} polygons), "
              f"{len(data.rally_items)} rally points")
        assert len(data.geofence_items) == sum(len(q["polygon"]) for q in polygons)


def test_paper_plans_import(paper):
    check(paper / "qgc")
    check(paper / "ardupilot" / "qgc")


def test_wide_plans_import(wide):
    check(wide / "qgc")


def test_plan_fields(paper):
    for fw, d in ((12, paper / "qgc"), (3, paper / "ardupilot" / "qgc")):
        for p in sorted(d.glob("*.plan")):
            plan = load_json(p)
            m = plan["mission"]
            assert (plan["fileType"], plan["version"], m["version"]) == ("Plan", 1, 2)
            assert m["firmwareType"] == fw and m["vehicleType"] == 1
            assert plan["rallyPoints"] == {"points": [], "version": 2}
            assert m["items"][0]["command"] == 178 and m["items"][0]["params"][1] == m["cruiseSpeed"]
            assert all(i["command"] == 16 and i["frame"] == 3 for i in m["items"][1:])
