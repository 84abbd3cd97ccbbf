"""Fixtures: the CLI binary whose outputs the package must reproduce.

The binary is target/release/uavcoop (built by .ci/run before pytest), or $UAVCOOP_BIN.
"""
import json
import os
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
BIN = Path(os.environ.get("UAVCOOP_BIN", REPO / "target" / "release" / "uavcoop"))
PAPER = REPO / "scenarios" / "paper.toml"

# Wall times: the only bytes allowed to differ between two runs.
TIMINGS = re.compile(r'"timings": \{[^}]*\}')
LATENCY = re.compile(r'"(compute_s|report_s)": [0-9.e+-]+')


def without_wall_times(text):
    """JSON text with its wall-time fields blanked."""
    return LATENCY.sub(r'"\1": 0', TIMINGS.sub('"timings": {}', text))


def cli(*args):
    """Run uavcoop; fail the test with its stderr when it fails."""
    r = subprocess.run([str(BIN), "--quiet", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"uavcoop {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}"
    return r


@pytest.fixture(scope="session")
def paper_cli(tmp_path_factory):
    """The CLI's `mission` outputs for the paper scenario."""
    out = tmp_path_factory.mktemp("paper-cli")
    cli("mission", "--out", out)
    return out


@pytest.fixture(scope="session")
def generated(tmp_path_factory):
    """A generated 400-threat scenario with pop-ups (file) and the CLI's mission outputs for it."""
    d = tmp_path_factory.mktemp("generated")
    scen = d / "scenario.toml"
    cli("generate", "--uavs", 8, "--targets", 3, "--threats", 400, "--popups", 3, "--seed", 7,
        "--size", 12000, 9000, "--out", scen)
    out = d / "out"
    cli("mission", scen, "--out", out)
    return scen, out


def load_json(path):
    return json.loads(Path(path).read_text())
