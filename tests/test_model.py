"""Tests of flexjoint_gym.model: the error coordinates are derivatives along the model, the flat
inverse holds the model on a reference, and the input gain is ∂e1''''/∂u."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_gym.dynamics import state_derivative
from flexjoint_gym.model import error_coordinates, flat_inverse, input_gain, state_and_reference
from flexjoint_gym.params import FlexibleJointParams

DAMPED = FlexibleJointParams(m=0.8, k=70.0, l=0.6, I=0.9, J=1.2, link_damping=0.15, motor_damping=0.25)


def _sine_reference(t: float, amplitude: float = 0.6, omega: float = 2 * math.pi * 0.7) -> list[float]:
    """xd = A sin ωt and its first four derivatives, in closed form."""
    return [amplitude * omega**k * math.sin(omega * t + k * math.pi / 2) for k in range(5)]


@pytest.mark.parametrize("params", [FlexibleJointParams(), DAMPED], ids=["undamped", "damped"])
def test_each_error_is_the_time_derivative_of_the_previous_along_the_model(params):
    """Oracle: central differences along the flow x' = f(x, u, d) with the reference moving too.

    d/dt e_i = e_{i+1} for i = 1, 2, 3, and d/dt e4 = w + B u + C d with B = k/(I J), C = k/I.
    """
    coeffs = params.coefficients()
    rng = np.random.default_rng(0)
    B, C = params.k / (params.I * params.J), params.k / params.I
    h = 1e-6
    for _ in range(20):
        x, t = rng.uniform(-1.0, 1.0, 4), rng.uniform(0.0, 5.0)
        u, d = rng.uniform(-5.0, 5.0), rng.uniform(-0.5, 0.5)
        flow = state_derivative(x, u, d, params)
        ahead = error_coordinates(*(x + h * flow), *_sine_reference(t + h), coeffs, math.sin, math.cos)
        behind = error_coordinates(*(x - h * flow), *_sine_reference(t - h), coeffs, math.sin, math.cos)
        here = error_coordinates(*x, *_sine_reference(t), coeffs, math.sin, math.cos)
        rates = [(a - b) / (2 * h) for a, b in zip(ahead[:4], behind[:4], strict=True)]
        expected = [here[1], here[2], here[3], here[4] + B * u + C * d]
        np.testing.assert_allclose(rates, expected, rtol=1e-6, atol=1e-5)
        assert here[0] == x[0] - _sine_reference(t)[0]


def test_float_and_array_paths_agree():
    coeffs = DAMPED.coefficients()
    rng = np.random.default_rng(1)
    x, ref = rng.uniform(-1, 1, (32, 4)), rng.uniform(-2, 2, (32, 5))
    batch = error_coordinates(*x.T, *ref.T, coeffs)
    inverse = flat_inverse(*ref.T, coeffs)
    for i in range(32):
        single = error_coordinates(*x[i].tolist(), *ref[i].tolist(), coeffs, math.sin, math.cos)
        np.testing.assert_allclose([b[i] for b in batch], single, rtol=1e-14, atol=1e-13)
        one = flat_inverse(*ref[i].tolist(), coeffs, math.sin, math.cos)
        np.testing.assert_allclose([v[i] for v in inverse], one, rtol=1e-14, atol=1e-13)


def test_input_gain_is_k_over_i_j():
    assert input_gain(DAMPED) == pytest.approx(70.0 / (0.9 * 1.2), rel=1e-15)
    batch = FlexibleJointParams(k=np.array([50.0, 100.0]), J=np.array([1.0, 2.0]))
    np.testing.assert_allclose(input_gain(batch), [50.0, 50.0], rtol=1e-15)


def test_the_flat_inverse_state_has_zero_error():
    """At the flat state of a reference, every error coordinate is zero and the drift w is -B u_ff."""
    coeffs = DAMPED.coefficients()
    ref = _sine_reference(0.37)
    x3, x4, u = flat_inverse(*ref, coeffs, math.sin, math.cos)
    e1, e2, e3, e4, w = error_coordinates(ref[0], ref[1], x3, x4, *ref, coeffs, math.sin, math.cos)
    np.testing.assert_allclose([e1, e2, e3, e4], 0.0, atol=1e-12)
    assert w == pytest.approx(-input_gain(DAMPED) * u, rel=1e-10)


def test_state_and_reference_checks_the_last_axes():
    parts = state_and_reference([1, 2, 3, 4], np.arange(5))
    assert [float(p) for p in parts] == [1, 2, 3, 4, 0, 1, 2, 3, 4]
    assert state_and_reference(np.zeros((3, 4)), np.zeros((3, 5)))[0].shape == (3,)
    with pytest.raises(
        ValueError, match=r"^state_and_reference: x must have shape \(4,\) or \(N, 4\), got shape \(3,\)$"
    ):
        state_and_reference(np.zeros(3), np.zeros(5))
    with pytest.raises(ValueError, match=r"^state_and_reference: reference must have shape \(5,\) or \(N, 5\)"):
        state_and_reference(np.zeros(4), np.zeros(4))


def test_flat_inverse_holds_the_model_on_the_reference():
    """Independent of the formula: along xd = A sin ωt + B sin(3ωt + φ) the flat state
    (xd, xd', x3, x4) and torque u satisfy the state equations, with x3' and x4' taken by
    central differences of flat_inverse's own x3 and x4 (damped model, all terms live)."""
    p = FlexibleJointParams(m=0.8, k=70.0, l=0.6, I=0.9, J=1.2, link_damping=0.15, motor_damping=0.25)
    coeffs = p.coefficients()
    w = 2 * math.pi * 0.7

    def ref(t):
        out = []
        for kk in range(5):
            a = 0.6 * w**kk * math.sin(w * t + kk * math.pi / 2)
            b = 0.2 * (3 * w) ** kk * math.sin(3 * w * t + 0.4 + kk * math.pi / 2)
            out.append(a + b)
        return out

    h = 1e-4
    for t in np.linspace(0.0, 2.0, 9):
        xd = ref(t)
        x3, x4, u = flat_inverse(*xd, coeffs, math.sin, math.cos)
        x3p, _, _ = flat_inverse(*ref(t + h), coeffs, math.sin, math.cos)
        x3m, _, _ = flat_inverse(*ref(t - h), coeffs, math.sin, math.cos)
        _, x4p, _ = flat_inverse(*ref(t + h), coeffs, math.sin, math.cos)
        _, x4m, _ = flat_inverse(*ref(t - h), coeffs, math.sin, math.cos)
        rhs = state_derivative(np.array([xd[0], xd[1], x3, x4]), u, 0.0, p)
        np.testing.assert_allclose(rhs[0], xd[1], rtol=1e-14)
        np.testing.assert_allclose(rhs[1], xd[2], rtol=1e-10, atol=1e-10)  # the link follows: f1 = xd''
        np.testing.assert_allclose(rhs[2], (x3p - x3m) / (2 * h), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(rhs[3], (x4p - x4m) / (2 * h), rtol=1e-6, atol=1e-5)
