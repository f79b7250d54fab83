"""Tests of flexjoint_gym.reward: the formula written out independently, its bounds, both paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_gym.reward import RewardWeights, reward

ALL_TERMS = RewardWeights(
    error=1.3,
    abs_error=0.4,
    log_error=0.7,
    log_error_scale=0.01,
    velocity_error=0.05,
    effort=0.2,
    action_change=0.3,
    error_clip=1.5,
    velocity_error_clip=4.0,
)


def _written_out(w: RewardWeights, e1: float, e2: float, a: float, a_prev: float) -> float:
    """The module docstring's formula, term by term, in plain Python."""
    ce = min(abs(e1), w.error_clip)
    cv = min(abs(e2), w.velocity_error_clip)
    return -(
        w.error * ce**2
        + w.abs_error * ce
        + w.log_error * math.log(1.0 + ce / w.log_error_scale)
        + w.velocity_error * cv**2
        + w.effort * a**2
        + w.action_change * (a - a_prev) ** 2
    )


@pytest.mark.parametrize("weights", [RewardWeights(), ALL_TERMS], ids=["defaults", "all-terms"])
def test_reward_is_the_formula_for_floats_and_arrays(weights):
    rng = np.random.default_rng(0)
    e1, e2 = rng.uniform(-3.0, 3.0, 200), rng.uniform(-8.0, 8.0, 200)
    a, a_prev = rng.uniform(-1.0, 1.0, 200), rng.uniform(-1.0, 1.0, 200)
    w = weights.as_tuple()
    batch = reward(e1, e2, a, a_prev, w, np.minimum)
    for i in range(200):
        args = (float(e1[i]), float(e2[i]), float(a[i]), float(a_prev[i]))
        single = reward(*args, w)
        assert single == pytest.approx(_written_out(weights, *args), rel=1e-12, abs=1e-15)
        assert batch[i] == single  # the vector env and the single env reward alike, bit for bit


def test_lower_bound_is_attained_at_the_clips_and_zero_at_exact_tracking():
    w = ALL_TERMS
    worst = reward(10.0, -50.0, 1.0, -1.0, w.as_tuple())
    assert worst == pytest.approx(w.lower_bound, rel=1e-14)
    expected = -(1.3 * 1.5**2 + 0.4 * 1.5 + 0.7 * math.log1p(150.0) + 0.05 * 16.0 + 0.2 + 0.3 * 4.0)
    assert w.lower_bound == pytest.approx(expected, rel=1e-14)
    assert reward(0.0, 0.0, 0.0, 0.0, w.as_tuple()) == 0.0
    rng = np.random.default_rng(1)
    r = reward(rng.normal(0, 5, 1000), rng.normal(0, 20, 1000), rng.uniform(-1, 1, 1000), rng.uniform(-1, 1, 1000),
               w.as_tuple(), np.minimum)  # fmt: skip
    assert np.all((r <= 0.0) & (r >= w.lower_bound))


def test_default_bound_is_the_documented_value():
    """−(π² + 0.01·10² + 0.01), the −10.88 of the module and env docstrings."""
    assert RewardWeights().lower_bound == -(math.pi**2 + 1.0 + 0.01)
    assert round(RewardWeights().lower_bound, 2) == -10.88


def test_log_term_slope_and_the_docstring_examples():
    w = RewardWeights(error=0.0, velocity_error=0.0, effort=0.0, log_error=1.0, log_error_scale=5e-4)
    cost = lambda e: -reward(e, 0.0, 0.0, 0.0, w.as_tuple())  # noqa: E731
    assert cost(1e-3) == pytest.approx(math.log(3.0), rel=1e-14)  # 1 mrad costs ln 3
    assert cost(50e-3) == pytest.approx(math.log(101.0), rel=1e-14)  # 50 mrad costs ln 101
    h = 1e-9
    assert (cost(0.002 + h) - cost(0.002 - h)) / (2 * h) == pytest.approx(1.0 / (5e-4 + 0.002), rel=1e-5)


def test_as_tuple_layout():
    assert ALL_TERMS.as_tuple() == (1.3, 0.4, 0.7, 100.0, 0.05, 0.2, 0.3, 1.5, 2.25, 16.0)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"error": -1.0}, "RewardWeights.error must be >= 0.0 and finite, got -1.0"),
        ({"effort": math.nan}, "RewardWeights.effort must be >= 0.0 and finite, got nan"),
        ({"error_clip": 0.0}, "RewardWeights.error_clip must be > 0.0 and finite, got 0.0"),
        ({"log_error_scale": -1e-3}, "RewardWeights.log_error_scale must be > 0.0 and finite, got -0.001"),
        ({"action_change": "big"}, "RewardWeights.action_change must be a real number (>= 0.0 and finite), got 'big'"),
    ],
)
def test_bad_weights_raise(changes, message):
    with pytest.raises(ValueError) as info:
        RewardWeights(**changes)
    assert str(info.value) == message
