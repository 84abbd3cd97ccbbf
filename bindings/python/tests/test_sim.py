"""simulate(): events, tracks, summary and figures against the CLI's sim.json and SVGs."""
import xml.dom.minidom

import numpy as np

import uavcoop
from conftest import load_json, without_wall_times


def strip(events):
    out = []
    for e in events:
        e = dict(e)
        e.pop("compute_s", None)
        e.pop("report_s", None)
        out.append(e)
    return out


def check_against(sim, out):
    doc = load_json(out / "sim.json")
    assert strip(sim.events) == strip(doc["events"])
    assert sim.summary == doc["summary"]
    assert list(sim.tracks) == list(doc["tracks"])
    for uid, a in sim.tracks.items():
        assert a.dtype == np.float64 and a.shape == (len(doc["tracks"][uid]), 4)
        np.testing.assert_array_equal(a, doc["tracks"][uid])
    assert without_wall_times(sim.to_json()) == without_wall_times((out / "sim.json").read_text())


def test_paper_simulation_equals_the_cli(paper_cli):
    sim = uavcoop.simulate(uavcoop.paper_scenario())
    check_against(sim, paper_cli)
    assert sim.summary["status"] == "completed"
    kinds = [e["kind"] for e in sim.events]
    assert kinds[0] == "popup_detected" and kinds[1] == "replan" and kinds[-1] == "end"
    assert "Simulation(" in repr(sim)
    assert sim.plan.objective == uavcoop.plan(uavcoop.paper_scenario()).objective


def test_generated_simulation_equals_the_cli(generated):
    scen, out = generated
    check_against(uavcoop.simulate(uavcoop.Scenario.load(scen)), out)


def test_figures_equal_the_cli(paper_cli, tmp_path):
    sim = uavcoop.simulate(uavcoop.paper_scenario())
    written = uavcoop.write_figures(sim, tmp_path / "figs")
    names = sorted(p.name for p in written)
    assert names == sorted(p.name for p in paper_cli.glob("*.svg"))
    for p in written:
        assert p.read_bytes() == (paper_cli / p.name).read_bytes(), p.name
    svg = sim._repr_svg_()
    xml.dom.minidom.parseString(svg)
    assert svg == (paper_cli / "fig11-replan.svg").read_text()
    plan_figs = uavcoop.write_figures(uavcoop.plan(uavcoop.paper_scenario()), tmp_path / "plan", heat_map=True)
    assert len(plan_figs) == 5 and all(p.stat().st_size > 0 for p in plan_figs)
