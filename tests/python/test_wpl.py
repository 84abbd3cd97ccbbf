"""pymavlink's MAVWPLoader reads every .waypoints file, with the coordinates the other formats give."""
import json

from pymavlink import mavwp

from conftest import load_json


def rows(path):
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110"
    return [line.split("\t") for line in lines[1:]]


def check_dir(wpl_dir, qgc_dir):
    files = sorted(wpl_dir.glob("*.waypoints"))
    assert files, f"no .waypoints in {wpl_dir}"
    for path in files:
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(path))
        text = rows(path)
        assert n == len(text) == loader.count()
        for wp, row in zip((loader.wp(i) for i in range(n)), text):
            assert len(row) == 12
            assert wp.seq == int(row[0]) and wp.command == int(row[3]) and wp.frame == int(row[2])
            assert len(row[8].split(".")[1]) >= 8 and len(row[9].split(".")[1]) >= 8
            assert wp.x == float(row[8]) and wp.y == float(row[9]) and abs(wp.z - float(row[10])) < 1e-3
        # Row 0 is home at the plan's home position; then the same items as the .plan, in order.
        plan = load_json(qgc_dir / (path.stem + ".plan"))
        home = plan["mission"]["plannedHomePosition"]
        assert (loader.wp(0).x, loader.wp(0).y) == (home[0], home[1])
        items = plan["mission"]["items"]
        assert n == len(items) + 1
        for i, item in enumerate(items, start=1):
            wp = loader.wp(i)
            assert wp.command == item["command"] and wp.frame == item["frame"]
            assert abs(wp.x - item["params"][4]) < 1e-9 and abs(wp.y - item["params"][5]) < 1e-9
            assert abs(wp.z - item["params"][6]) < 1e-3
        print(f"{path.name}: pymavlink read {n} items, coordinates equal to {path.stem}.plan")


def test_paper_waypoints(paper):
    check_dir(paper / "wpl", paper / "qgc")
    check_dir(paper / "ardupilot" / "wpl", paper / "ardupilot" / "qgc")


def test_wide_waypoints(wide):
    check_dir(wide / "wpl", wide / "qgc")


def test_waypoints_follow_the_geojson_route(paper):
    gj = load_json(paper / "plan.geojson")
    routes = {f["properties"]["uav"]: f for f in gj["features"] if f["properties"]["kind"] == "route"}
    for path in sorted((paper / "wpl").glob("*.waypoints")):
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(path))
        nav = [loader.wp(i) for i in range(2, n)]  # after home and DO_CHANGE_SPEED
        coords = routes[path.stem]["geometry"]["coordinates"]
        assert len(nav) == len(coords)
        for wp, (lon, lat, _) in zip(nav, coords):
            assert abs(wp.x - lat) < 1e-9 and abs(wp.y - lon) < 1e-9
