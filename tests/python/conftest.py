"""Fixtures: the real uavcoop binary writes the files the readers check.

The binary is target/release/uavcoop (built by .ci/run before pytest), or $UAVCOOP_BIN.
"""
import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("UAVCOOP_BIN", REPO / "target" / "release" / "uavcoop"))


def run(*args):
    """Run uavcoop; fail the test with its stderr when it fails."""
    r = subprocess.run([str(BIN), "--quiet", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"uavcoop {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}"
    return r


@pytest.fixture(scope="session")
def paper(tmp_path_factory):
    """The paper mission with every export (PX4), and the same plan exported for ArduPilot."""
    out = tmp_path_factory.mktemp("paper")
    run("mission", "--out", out, "--export", "geojson,qgc,wpl")
    ardu = out / "ardupilot"
    run("export", out / "plan.json", "--format", "qgc,wpl", "--firmware", "ardupilot", "--out", ardu)
    return out


@pytest.fixture(scope="session")
def wide(tmp_path_factory):
    """A generated mission over 400 km x 300 km (corners up to 500 km from the origin)."""
    d = tmp_path_factory.mktemp("wide")
    scenario = d / "wide.toml"
    run("generate", "--uavs", 3, "--targets", 2, "--threats", 40, "--size", 400000, 300000, "--seed", 3,
        "--out", scenario)
    with open(scenario, "a") as f:
        f.write("\n[origin]\nlat = -33.9\nlon = 18.4\nalt = 20.0\n")
    run("plan", scenario, "--out", d, "--export", "geojson,qgc,wpl")
    return d


def load_json(path):
    with open(path) as f:
        return json.load(f)
