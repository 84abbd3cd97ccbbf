"""pyproj's +proj=aeqd on WGS84 about the origin agrees with uavcoop's projection to 1 mm."""
import csv
import math

from pyproj import Transformer

from conftest import load_json

MM = 1e-3


def transformer(origin):
    aeqd = f"+proj=aeqd +lat_0={origin['lat']!r} +lon_0={origin['lon']!r} +datum=WGS84 +units=m"
    return Transformer.from_crs("EPSG:4326", aeqd, always_xy=True)


def pairs(plan):
    """(local position, lat_lon) of every located item plan.json gives."""
    s = plan["scenario"]
    for key in ("uav", "target", "threat", "popup"):
        for item in s[key]:
            yield item["position"], item["lat_lon"]
    t = plan["triangulation"]
    yield from zip(t["vertices"], t["vertices_lat_lon"])
    for n in plan["graph"]["nodes"]:
        yield n["position"], n["lat_lon"]
    for r in plan["routes"]:
        for w in r["waypoints"]:
            yield w["position"], w["lat_lon"]
        for p in r["trajectory"]:
            yield p["start"], p["lat_lon"]


def check(plan_path):
    plan = load_json(plan_path)
    tr = transformer(plan["scenario"]["origin"])
    worst, far, n = 0.0, 0.0, 0
    for (x, y), (lat, lon) in pairs(plan):
        px, py = tr.transform(lon, lat)
        err = math.hypot(px - x, py - y)
        worst, far, n = max(worst, err), max(far, math.hypot(x, y)), n + 1
    print(f"{plan_path.parent.name}: {n} points up to {far / 1e3:.1f} km from the origin; "
          f"largest difference from pyproj aeqd {worst * 1e3:.6f} mm")
    assert worst < MM
    return far


def test_paper_projection(paper):
    check(paper / "plan.json")


def test_wide_projection_over_400_km(wide):
    assert check(wide / "plan.json") > 400e3


def test_tracks_csv_lat_lon(paper):
    origin = load_json(paper / "sim.json")["scenario"]["origin"]
    tr = transformer(origin)
    with open(paper / "tracks.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows and list(rows[0]) == ["uav", "t", "x", "y", "heading", "lat", "lon"]
    for r in rows:
        assert len(r["lat"].split(".")[1]) == 8 and len(r["lon"].split(".")[1]) == 8
        px, py = tr.transform(float(r["lon"]), float(r["lat"]))
        # 8 decimals of a degree: within 0.6 mm of north and 0.5 mm of east at 41° N.
        assert math.hypot(px - float(r["x"]), py - float(r["y"])) < 1.5 * MM
