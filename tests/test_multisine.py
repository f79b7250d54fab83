"""Tests of flexjoint_gym.multisine: sums of sines and their derivatives against the written-out
formula, the random draws against numpy's uniform, and the bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_gym import multisine as ms

THETA = np.array([0.3, 0.2, 1.5, 0.7, 0.4, 2.5])  # n = 2: amplitudes, frequencies [Hz], phases


def _written_out(theta, t: float, order: int) -> float:
    """d^order/dt^order of sum a_i sin(2π f_i t + φ_i), differentiated by hand."""
    n = len(theta) // 3
    total = 0.0
    for a, f, phi in zip(theta[:n], theta[n : 2 * n], theta[2 * n :], strict=True):
        w = 2 * math.pi * f
        total += a * w**order * math.sin(w * t + phi + order * math.pi / 2)
    return total


def test_value_and_derivatives_are_the_formula():
    t = np.linspace(0.0, 3.0, 31)
    np.testing.assert_allclose(ms.value(THETA, t, 2), [_written_out(THETA, ti, 0) for ti in t], rtol=1e-13, atol=1e-15)
    d = ms.derivatives(THETA, t, 2)
    assert d.shape == (31, 5)
    for k in range(5):
        expected = [_written_out(THETA, ti, k) for ti in t]
        np.testing.assert_allclose(d[:, k], expected, rtol=1e-12, atol=1e-12 * (2 * math.pi * 2.5) ** k)


def test_single_sine_paths_agree():
    theta = np.array([[0.8, 0.5, 0.3], [1.0, 2.0, -1.0]])
    t = np.array([[0.0], [0.7]])  # broadcast: (2, 1) times against a batch of 2
    general = ms.derivatives(theta, t, 1)
    np.testing.assert_allclose(ms.sine_derivatives(theta, t), general, rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(ms.sine_rows(ms.sine_prepared(theta), t), ms.sine_derivatives(theta, t))


def test_uniform_between_is_numpys_uniform_bit_for_bit():
    low, high = np.array([0.0, -1.0, 5.0]), np.array([1.0, 1.0, 5.0])
    got = ms.uniform_between(np.random.default_rng(3), low, high - low)
    np.testing.assert_array_equal(got, np.random.default_rng(3).uniform(low, high))
    rows = ms.uniform_between([np.random.default_rng(s) for s in range(4)], low, high - low)
    for s in range(4):
        np.testing.assert_array_equal(rows[s], np.random.default_rng(s).uniform(low, high))
    np.testing.assert_array_equal(ms.uniforms([np.random.default_rng(9)], 3)[0], np.random.default_rng(9).random(3))


def test_sample_keeps_the_promised_bounds():
    for seed in range(20):
        theta = ms.sample(np.random.default_rng(seed), total=0.5, bandwidth=2.0, n=5)
        amps, freqs, phases = theta[:5], theta[5:10], theta[10:]
        assert math.isclose(amps.sum(), 0.5, rel_tol=1e-14) and np.all(amps > 0)
        assert np.all((freqs >= ms.LOW_EDGE * 2.0) & (freqs <= 2.0))
        assert np.all((phases >= 0.0) & (phases < 2 * math.pi))
    np.testing.assert_allclose(ms.derivative_bounds(0.5, 2.0), 0.5 * (4 * math.pi) ** np.arange(5), rtol=1e-15)
    assert ms.derivative_bounds(-0.5, 2.0)[0] == 0.5


def test_as_theta_checks_the_last_axis():
    assert ms.as_theta([1, 2, 3], 3, "Sine").dtype == np.float64
    with pytest.raises(ValueError, match=r"^Sine.evaluate: theta must have shape \(..., 3\), got shape \(2,\)$"):
        ms.as_theta([1.0, 2.0], 3, "Sine")
