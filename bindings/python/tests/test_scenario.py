"""Scenario: loading, conversions, the paper scenario and the generator, against the CLI."""
import json
import pickle

import numpy as np
import pytest

import uavcoop
from conftest import PAPER, cli, load_json


def test_paper_scenario_is_the_cli_default(paper_cli):
    s = uavcoop.paper_scenario()
    assert s == uavcoop.Scenario.load(PAPER)
    assert s.to_dict() == load_json(paper_cli / "plan.json")["scenario"]
    assert s.name == "paper-fig8"
    assert s.uav_ids == ["U1", "U2", "U3", "U4", "U5", "U6"]
    assert s.target_ids == ["TA1", "TA2", "TA3", "TA4"]
    t = s.threats
    assert t.shape == (30, 3) and t.dtype == np.float64
    assert s.region == ((0.0, 0.0), (8000.0, 6000.0))
    assert "Scenario(" in repr(s)


def test_text_and_dict_round_trips(tmp_path):
    s = uavcoop.paper_scenario()
    assert uavcoop.Scenario.from_toml(s.to_toml()) == s
    assert uavcoop.Scenario.from_json(s.to_json()) == s
    assert uavcoop.Scenario.from_dict(s.to_dict()) == s
    assert uavcoop.Scenario.from_dict(json.loads(s.to_json())) == s
    (tmp_path / "s.json").write_text(s.to_json())
    (tmp_path / "s.toml").write_text(s.to_toml())
    assert uavcoop.Scenario.load(tmp_path / "s.json") == s
    assert uavcoop.Scenario.load(str(tmp_path / "s.toml")) == s
    assert pickle.loads(pickle.dumps(s)) == s


@pytest.mark.parametrize("args", [
    dict(uavs=6, targets=4, threats=40),
    dict(uavs=3, targets=2, threats=500, popups=4, seed=11),
    dict(uavs=20, targets=5, threats=2000, popups=1, seed=3, size=(30000.0, 20000.0)),
])
def test_generate_equals_the_cli(args, tmp_path):
    flags = []
    for k, v in args.items():
        flags += [f"--{k}", *(map(str, v) if isinstance(v, tuple) else [str(v)])]
    text = cli("generate", *flags).stdout
    s = uavcoop.generate(**args)
    assert s.to_toml() == text
    assert s == uavcoop.Scenario.from_toml(text)


def test_generate_defaults_match_the_cli():
    assert uavcoop.generate(uavs=6, targets=4, threats=40, popups=0, seed=0, size=[8000, 6000]) == \
        uavcoop.generate(uavs=6, targets=4, threats=40)
    assert uavcoop.generate(uavs=np.int64(2), targets=np.int32(1), threats=np.uint8(3)).uav_ids == ["U1", "U2"]
