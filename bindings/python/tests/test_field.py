"""threat_cost(): the planner's fast field against a direct numpy sum of Eq. 1."""
import numpy as np
import pytest

import uavcoop


def direct(threats, points):
    d2 = ((points[:, None, :] - threats[None, :, :2]) ** 2).sum(axis=2)
    return (threats[None, :, 2] / d2**2).sum(axis=1)


def test_matches_the_direct_sum():
    rng = np.random.default_rng(1)
    threats = np.column_stack([rng.uniform(0, 10000, (3000, 2)), rng.uniform(0.5, 2, 3000)])
    points = rng.uniform(0, 10000, (5000, 2))
    j = uavcoop.threat_cost(threats, points)
    assert j.shape == (5000,) and j.dtype == np.float64
    np.testing.assert_allclose(j, direct(threats, points), rtol=1.5e-6)


def test_scenario_and_array_forms_agree():
    s = uavcoop.paper_scenario()
    pts = np.array([[1000.0, 1000.0], [4000.0, 3000.0], [7900.0, 5900.0]])
    a = uavcoop.threat_cost(s, pts)
    np.testing.assert_array_equal(a, uavcoop.threat_cost(s.threats, pts))
    np.testing.assert_array_equal(uavcoop.threat_cost(s.threats[:, :2], pts),
                                  uavcoop.threat_cost(np.column_stack([s.threats[:, :2], np.ones(30)]), pts))
    # lists, ints and float32 are converted
    np.testing.assert_allclose(uavcoop.threat_cost(s, pts.astype(np.float32).tolist()), a, rtol=1e-6)
    np.testing.assert_array_equal(uavcoop.threat_cost(s, pts[:, ::1].copy(order="F")), a)


def test_empty_inputs():
    assert uavcoop.threat_cost(np.empty((0, 3)), np.zeros((4, 2))).tolist() == [0.0] * 4
    assert uavcoop.threat_cost(uavcoop.paper_scenario(), np.empty((0, 2))).shape == (0,)


def test_at_a_threat_is_infinite():
    assert uavcoop.threat_cost(np.array([[5.0, 5.0]]), np.array([[5.0, 5.0]]))[0] == np.inf


def test_independent_of_batching():
    rng = np.random.default_rng(2)
    threats = rng.uniform(0, 5000, (800, 2))
    pts = rng.uniform(0, 5000, (40000, 2))
    whole = uavcoop.threat_cost(threats, pts)
    np.testing.assert_allclose(np.concatenate([uavcoop.threat_cost(threats, pts[:1]), whole[1:]]), whole, rtol=1e-6)
    np.testing.assert_array_equal(uavcoop.threat_cost(threats, pts), whole)
