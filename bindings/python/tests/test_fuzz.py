"""Fuzz-style: random dicts and texts never crash the interpreter; each loads or is refused."""
import copy
import math
import random

import uavcoop

GARBAGE = [None, True, False, 0, -1, 1, 2**31, 2**63, 10**30, -(10**30), 0.5, -0.0, math.nan, math.inf,
           -math.inf, 1e308, 5e-324, "", "x", "corridor", "all", [], [1], [1.0, 2.0], [1.0, 2.0, 3.0],
           ["a", "b"], {}, {"x": 1}, [[1.0, 2.0]], {"position": [1.0, 2.0]}, (1.0, 2.0), b"bytes", 1 + 2j]


def paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from paths(v, prefix + (i,))


def mutate(d, rng):
    d = copy.deepcopy(d)
    for _ in range(rng.randint(1, 4)):
        all_paths = [p for p in paths(d) if p]
        if not all_paths:
            break
        p = rng.choice(all_paths)
        node = d
        for k in p[:-1]:
            node = node[k]
        op = rng.random()
        if op < 0.6:
            node[p[-1]] = rng.choice(GARBAGE)
        elif op < 0.8 and isinstance(node, dict):
            del node[p[-1]]
        elif isinstance(node, dict):
            node[rng.choice(["extra", "speed", "id", "position", "heading_deg"])] = rng.choice(GARBAGE)
        elif isinstance(node, list):
            node.append(copy.deepcopy(rng.choice(node)))
    return d


def test_random_dicts_load_or_are_refused():
    rng = random.Random(12345)
    base = uavcoop.paper_scenario().to_dict()
    loaded = refused = 0
    for _ in range(1500):
        d = mutate(base, rng)
        try:
            s = uavcoop.Scenario.from_dict(d)
            loaded += 1
            assert isinstance(s, uavcoop.Scenario)
        except uavcoop.ScenarioError as e:
            refused += 1
            assert str(e)
    assert loaded > 0 and refused > 0


def test_random_texts_load_or_are_refused():
    rng = random.Random(7)
    base = uavcoop.paper_scenario().to_toml()
    for _ in range(500):
        b = bytearray(base.encode())
        for _ in range(rng.randint(1, 6)):
            i = rng.randrange(len(b))
            b[i] = rng.choice(b"[]=.,\"'0123456789-+eE\n #xyz")
        text = b.decode(errors="replace")
        for load in (uavcoop.Scenario.from_toml, uavcoop.Scenario.from_json):
            try:
                load(text)
            except uavcoop.ScenarioError:
                pass


def test_some_mutated_scenarios_plan_or_refuse():
    rng = random.Random(99)
    base = uavcoop.paper_scenario().to_dict()
    planned = 0
    for _ in range(150):
        try:
            s = uavcoop.Scenario.from_dict(mutate(base, rng))
        except uavcoop.ScenarioError:
            continue
        try:
            uavcoop.plan(s, pattern_budget=0.5)
            planned += 1
        except uavcoop.ScenarioError:
            pass
    assert planned > 0
