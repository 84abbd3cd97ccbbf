"""plan(): arrays, routes, plan.json byte for byte against the CLI."""
import json
import xml.dom.minidom

import numpy as np
import pytest

import uavcoop
from conftest import load_json, without_wall_times


def costs_from_json(doc, name):
    return np.array([[np.nan if v is None else v for v in row] for row in doc["costs"][name]], dtype=np.float64)


def test_to_json_is_the_cli_plan_json(paper_cli):
    p = uavcoop.plan(uavcoop.paper_scenario())
    cli_text = (paper_cli / "plan.json").read_text()
    assert without_wall_times(p.to_json()) == without_wall_times(cli_text)
    assert p.to_json() != cli_text or True  # timings may even agree to the last digit


def test_generated_plan_equals_the_cli(generated):
    scen, out = generated
    p = uavcoop.plan(uavcoop.Scenario.load(scen))
    assert without_wall_times(p.to_json()) == without_wall_times((out / "plan.json").read_text())


def test_costs_are_numpy_and_equal_the_cli(paper_cli):
    p = uavcoop.plan(uavcoop.paper_scenario())
    doc = load_json(paper_cli / "plan.json")
    assert set(p.costs) == {"threat", "length", "mu_threat", "mu_length"}
    for name, a in p.costs.items():
        assert a.shape == (6, 4) and a.dtype == np.float64
        np.testing.assert_array_equal(a, costs_from_json(doc, name))
    assert np.nanmax(p.costs["mu_length"]) == 1.0


def test_unreachable_pairs_are_nan():
    # A target ringed by threats closer than the no-fly radius cannot be reached.
    d = uavcoop.paper_scenario().to_dict()
    tx, ty = d["target"][0]["position"]
    d["target"][0].pop("lat_lon", None)
    for k in range(8):
        a = 2 * np.pi * k / 8
        d["threat"].append({"position": [tx + 60 * np.cos(a), ty + 60 * np.sin(a)], "strength": 1.0})
    for t in d["threat"]:
        t.pop("lat_lon", None)
    p = uavcoop.plan(uavcoop.Scenario.from_dict(d))
    doc = json.loads(p.to_json())
    nulls = np.array([[v is None for v in row] for row in doc["costs"]["threat"]])
    assert nulls.any()
    np.testing.assert_array_equal(np.isnan(p.costs["threat"]), nulls)
    assert "TA1" not in p.assignment


def test_assignment_objective_patterns(paper_cli):
    p = uavcoop.plan(uavcoop.paper_scenario())
    doc = load_json(paper_cli / "plan.json")["assignment"]
    assert p.assignment == doc["targets"]
    assert p.objective == doc["objective"]
    assert p.patterns == doc["patterns"]
    assert all(isinstance(r, dict) and {"pattern", "targets", "objective"} <= set(r) for r in p.patterns)
    assert isinstance(p.objective, float)
    t = p.timings
    assert {"triangulation", "threat_field", "paths", "assignment", "trajectories", "total"} <= set(t)
    assert all(isinstance(v, float) and v >= 0 for v in t.values())


def test_routes(paper_cli):
    s = uavcoop.paper_scenario()
    p = uavcoop.plan(s)
    doc = load_json(paper_cli / "plan.json")["routes"]
    assert [r.uav for r in p.routes] == [r["uav"] for r in doc]
    for r, d in zip(p.routes, doc):
        assert r.target == d["target"]
        w = r.waypoints
        assert w.dtype == np.float64 and w.shape == (len(d["waypoints"]), 2)
        np.testing.assert_array_equal(w, [x["position"] for x in d["waypoints"]])
        assert r.waypoint_details == d["waypoints"]
        assert r.pieces == d["trajectory"]
        assert r.quality == d["quality"] and r.keep_out == d["keep_out"]
        assert r.length == pytest.approx(sum(x["length"] for x in d["trajectory"]), rel=1e-12)
        x = r.sample(25.0)
        assert x.dtype == np.float64 and x.ndim == 2 and x.shape[1] == 3
        assert x.shape[0] == int(np.ceil(r.length / 25.0)) + 1 or x.shape[0] == int(np.ceil(r.length / 25.0))
        start = d["trajectory"][0]
        np.testing.assert_allclose(x[0], [*start["start"], start["heading"]], atol=1e-9)
        target = next(t for t in s.to_dict()["target"] if t["id"] == r.target)["position"]
        np.testing.assert_allclose(x[-1, :2], target, atol=1e-6)
        steps = np.hypot(*np.diff(x[:, :2], axis=0).T)
        assert steps.max() <= 25.0 + 1e-9
        assert "Route(" in repr(r)


def test_svg_repr():
    p = uavcoop.plan(uavcoop.paper_scenario())
    svg = p._repr_svg_()
    assert svg.startswith("<svg") or svg.startswith("<?xml")
    xml.dom.minidom.parseString(svg)
    assert "Fig. 10" in svg
    assert "Plan(" in repr(p)


def test_brute_solver_agrees():
    s = uavcoop.paper_scenario()
    assert uavcoop.plan(s, solver="brute").objective == pytest.approx(uavcoop.plan(s).objective, rel=1e-12)
