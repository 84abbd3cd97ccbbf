"""uavcoop.batch (engine="local") and uavcoop.Batch: the CLI's runs, whatever the chunking."""
import csv
import math
import pickle

import pytest

import uavcoop
from conftest import cli


@pytest.fixture(scope="module")
def lossy(tmp_path_factory):
    d = uavcoop.paper_scenario().to_dict()
    d["attrition"] = {"kappa": 2.0e5, "p_kill": 0.8, "seed": 1}
    s = uavcoop.Scenario.from_dict(d)
    path = tmp_path_factory.mktemp("lossy") / "lossy.toml"
    path.write_text(s.to_toml())
    return s, path


def parse(v):
    for conv in (int, float):
        try:
            return conv(v)
        except ValueError:
            pass
    return v


def test_runs_equal_the_cli(lossy, tmp_path):
    s, path = lossy
    cli("batch", path, "--runs", 25, "--seed", 3, "--sweep", "alpha=0:1:0.5", "--out", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "runs.csv")))
    runs = uavcoop.batch(s, runs=25, seed=3, sweep={"alpha": "0:1:0.5"}, as_frame=False)
    assert len(runs) == len(rows) == 3 * 3 * 25
    for r, row in zip(runs, rows):
        assert list(r) == list(row)
        for k, v in row.items():
            want = parse(v)
            got = int(r[k]) if k == "success" else r[k]
            assert got == want, (k, got, want)


def test_chunks_threads_and_pickles_agree(lossy):
    s, _ = lossy
    b = uavcoop.Batch(s, 40, 9, ["eq3", "spread"], ["kappa=1e5:3e5:1e5"])
    n = len(b)
    assert n == 3 * 2 * 40 and b.parameters == ["kappa"]
    whole = b.run_range(0, n)
    cuts = [0, 1, 17, 100, n]
    assert [r for a, z in zip(cuts, cuts[1:]) for r in b.run_range(a, z, threads=1)] == whole
    assert pickle.loads(pickle.dumps(b)).run_range(0, n, threads=2) == whole
    assert b.run_range(5, 5) == []
    # a (point, policy, run)'s seed does not depend on the other policies or the run count
    other = uavcoop.Batch(s, 7, 9, ["spread"], ["kappa=1e5:3e5:1e5"]).run_range(0, 7)
    assert [r["seed"] for r in other] == [r["seed"] for r in whole if r["policy"] == "spread"][:7]


def test_sweep_forms_and_frames(lossy):
    s, _ = lossy
    a = uavcoop.batch(s, runs=5, sweep={"alpha": (0, 1, 0.5)}, as_frame=False)
    assert a == uavcoop.batch(s, runs=5, sweep={"alpha": "0:1:0.5"}, as_frame=False)
    assert [r["alpha"] for r in a[::15]] == [0.0, 0.5, 1.0]
    one = uavcoop.batch(s, runs=4, policies="eq3", sweep={"kappa": 3e5}, as_frame=False)
    assert len(one) == 4 and all(r["kappa"] == 3e5 for r in one)
    pd = pytest.importorskip("pandas")
    f = uavcoop.batch(s, runs=5, sweep={"alpha": (0, 1, 0.5)}, as_frame=True)
    assert isinstance(f, pd.DataFrame) and f.to_dict("records") == a


def test_no_attrition_is_the_deterministic_mission():
    runs = uavcoop.batch(uavcoop.paper_scenario(), runs=3, policies=["eq3"], as_frame=False)
    sim = uavcoop.simulate(uavcoop.paper_scenario())
    assert all(r["uavs_lost"] == 0 and r["success"] for r in runs)
    assert {r["end_time"] for r in runs} == {sim.summary["end_time"]}


@pytest.mark.parametrize("kwargs", [
    dict(sweep={"alpha": "1:0:0.1"}),
    dict(sweep={"alpha": "0:1:0"}),
    dict(sweep={"alpha": "0:1"}),
    dict(sweep={"alpha": (0, 1)}),
    dict(sweep={"alpha": ("a", 1, 0.1)}),
    dict(sweep={"alpha": math.nan}),
    dict(sweep={"foo": 1.0}),
    dict(sweep={"alpha": "0:1e9:1e-9"}),
    dict(policies=["best"]),
    dict(policies=["eq3", "eq3"]),
    dict(policies=[]),
    dict(engine="spark"),
    dict(runs=0),
    dict(runs=-1),
    dict(runs=2.5),
    dict(seed=-1),
])
def test_refusals(kwargs):
    args = dict(runs=2)
    args.update(kwargs)
    with pytest.raises(uavcoop.ScenarioError):
        uavcoop.batch(uavcoop.paper_scenario(), **args)
