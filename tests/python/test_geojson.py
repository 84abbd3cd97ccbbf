"""shapely: every GeoJSON geometry is valid, exteriors counter-clockwise, positions [lon, lat, alt]."""
from shapely.geometry import shape

from conftest import load_json


def check(path, origin):
    gj = load_json(path)
    assert gj["type"] == "FeatureCollection"
    kinds = {}
    for f in gj["features"]:
        g = shape(f["geometry"])
        assert g.is_valid, f"{f['properties']}: invalid {g.geom_type}"
        k = f["properties"]["kind"]
        kinds[k] = kinds.get(k, 0) + 1
        if g.geom_type == "Polygon":
            assert g.exterior.is_ccw, f"{k}: exterior clockwise"
            ring = f["geometry"]["coordinates"][0]
            assert ring[0] == ring[-1]
        for lon, lat, alt in coords(f["geometry"]):
            # [lon, lat]: near the origin, longitude first.
            assert abs(lon - origin["lon"]) < 10 and abs(lat - origin["lat"]) < 10, (lon, lat)
            assert alt >= origin["alt"] - 1e-6
    print(f"{path.name}: {len(gj['features'])} features, all valid, exteriors CCW: {kinds}")
    return kinds


def coords(geom):
    c = geom["coordinates"]
    if geom["type"] == "Point":
        return [c]
    if geom["type"] == "LineString":
        return c
    return [p for ring in c for p in ring]


def test_plan_geojson(paper):
    origin = load_json(paper / "plan.json")["scenario"]["origin"]
    kinds = check(paper / "plan.geojson", origin)
    for k in ("region", "threat", "no_fly", "target", "uav_start", "route", "waypoint"):
        assert kinds.get(k), f"no {k} feature"


def test_sim_geojson(paper):
    origin = load_json(paper / "sim.json")["scenario"]["origin"]
    kinds = check(paper / "sim.geojson", origin)
    assert kinds.get("track") and kinds.get("event") and kinds.get("route")


def test_wide_geojson(wide):
    check(wide / "plan.geojson", load_json(wide / "plan.json")["scenario"]["origin"])
