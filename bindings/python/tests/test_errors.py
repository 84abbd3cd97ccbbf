"""Bad input raises ScenarioError (a ValueError) with the CLI's message; nothing crashes."""
import math

import numpy as np
import pytest

import uavcoop
from conftest import BIN, PAPER
import subprocess


def refused(call, *args, **kwargs):
    with pytest.raises(uavcoop.ScenarioError) as e:
        call(*args, **kwargs)
    assert isinstance(e.value, ValueError)
    return e.value


def test_toml_refusal_is_the_cli_message(tmp_path):
    text = PAPER.read_text().replace("speed = 30.0", "speed = -3.0", 1)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    r = subprocess.run([str(BIN), "plan", str(bad), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2
    e = refused(uavcoop.Scenario.load, bad)
    assert str(e) in r.stderr
    assert e.field.endswith(".speed") and e.line is not None and str(e.line) in str(e)
    e = refused(uavcoop.Scenario.from_toml, text)
    assert str(e).startswith(f"line {e.line}: ") and e.field in str(e)


def test_json_refusal_has_line_and_column():
    s = uavcoop.paper_scenario().to_json().replace('"speed": 30.0', '"speed": "fast"', 1)
    e = refused(uavcoop.Scenario.from_json, s)
    assert e.field == "uav[0].speed" and e.line and e.column


def test_missing_file_and_syntax():
    e = refused(uavcoop.Scenario.load, "/nonexistent/scenario.toml")
    assert "cannot read" in str(e)
    e = refused(uavcoop.Scenario.from_toml, "[[uav]\nid = 1\n")
    assert e.line == 1


def paper_dict():
    return uavcoop.paper_scenario().to_dict()


@pytest.mark.parametrize("path,value,field", [
    (("uav", 0, "speed"), -3, "uav[0].speed"),
    (("uav", 0, "speed"), math.nan, "uav[0].speed"),
    (("uav", 0, "speed"), math.inf, "uav[0].speed"),
    (("uav", 0, "speed"), "fast", "uav[0].speed"),
    (("uav", 0, "speed"), None, "uav[0].speed"),
    (("simulation", "hits_required"), 10**30, "simulation.hits_required"),
    (("simulation", "hits_required"), -(10**30), "simulation.hits_required"),
    (("simulation", "hits_required"), 0, "simulation.hits_required"),
    (("simulation", "hits_required"), 1.5, "simulation.hits_required"),
    (("threat", 3, "position"), [1.0], "threat[3].position"),
    (("threat", 3, "position"), [1e300, 2.0], "threat[3].position"),
    (("uav", 1, "id"), 7, "uav[1].id"),
    (("region", "max"), {"x": 1}, "region.max"),
    (("planner", "trajectory"), "straight", "planner.trajectory"),
    (("target", 0, "colour"), "red", "target[0].colour"),
])
def test_dict_refusals_name_the_field(path, value, field):
    d = paper_dict()
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    if path[-1] == "position":
        node.pop("lat_lon", None)  # else the refusal is that the two disagree
    e = refused(uavcoop.Scenario.from_dict, d)
    assert e.field is not None and e.field.startswith(field), (e.field, str(e))
    assert str(e).startswith(field)


def test_not_a_dict():
    refused(uavcoop.Scenario.from_dict, [1, 2])
    refused(uavcoop.Scenario.from_dict, {"uav": "x"})
    refused(uavcoop.Scenario.from_dict, {1: 2})


@pytest.mark.parametrize("kwargs", [
    dict(uavs=-1, targets=1, threats=1),
    dict(uavs=10**30, targets=1, threats=1),
    dict(uavs=1.5, targets=1, threats=1),
    dict(uavs=True, targets=1, threats=1),
    dict(uavs="3", targets=1, threats=1),
    dict(uavs=0, targets=1, threats=1),
    dict(uavs=1, targets=1, threats=10**9),
    dict(uavs=1, targets=1, threats=1, seed=-1),
    dict(uavs=1, targets=1, threats=1, seed=2**64),
    dict(uavs=1, targets=1, threats=1, size=(1.0,)),
    dict(uavs=1, targets=1, threats=1, size=(math.nan, 1.0)),
    dict(uavs=1, targets=1, threats=1, size=(-5.0, 1.0)),
    dict(uavs=1, targets=1, threats=1, size="big"),
])
def test_generate_refusals(kwargs):
    refused(uavcoop.generate, **kwargs)


S = uavcoop.paper_scenario()


@pytest.mark.parametrize("threats,points", [
    (S, "x"),
    (S, np.zeros(3)),
    (S, np.zeros((3, 4))),
    (S, np.zeros((2, 2, 2))),
    (S, np.array([[np.nan, 0.0]])),
    (S, np.array([[np.inf, 0.0]])),
    (S, [["a", "b"]]),
    (S, np.array([[1 + 2j, 0]])),
    (S, None),
    (np.zeros((3, 4)), np.zeros((1, 2))),
    (np.array([[0.0, 0.0, -1.0]]), np.zeros((1, 2))),
    (np.array([[0.0, np.nan]]), np.zeros((1, 2))),
    ("paper", np.zeros((1, 2))),
])
def test_threat_cost_refusals(threats, points):
    refused(uavcoop.threat_cost, threats, points)


def test_call_refusals():
    p = uavcoop.plan(S)
    for step in [0, -1, math.nan, math.inf, "1", 1e-9]:
        refused(p.routes[0].sample, step)
    refused(uavcoop.plan, S, solver="fastest")
    refused(uavcoop.plan, S, solver=3)
    refused(uavcoop.plan, S, pattern_budget=-1)
    refused(uavcoop.plan, str(PAPER))
    refused(uavcoop.plan, None)
    refused(uavcoop.simulate, S, max_samples=-1)
    refused(uavcoop.simulate, S, max_samples=10)  # the tracks need more: the CLI's refusal
    refused(uavcoop.write_figures, "plan", "/tmp/x")


def test_unwritable_figure_directory(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    e = refused(uavcoop.write_figures, uavcoop.plan(S), blocker / "figs")
    assert "cannot write" in str(e)
