"""Tests of flexjoint_gym.params: derived quantities, the coefficient record, batches, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_gym.dynamics import linearize
from flexjoint_gym.params import FlexibleJointParams, PlantCoefficients

P = FlexibleJointParams(m=0.7, k=80.0, l=0.5, g=9.81, I=0.9, J=1.3, link_damping=0.1, motor_damping=0.2)


def test_defaults_are_table_1():
    p = FlexibleJointParams()
    assert (p.m, p.k, p.l, p.g, p.I, p.J, p.link_damping, p.motor_damping) == (1.0, 100.0, 1.0, 9.8, 1.0, 1.0, 0, 0)


def test_coefficients_are_one_typed_record_of_the_written_out_ratios():
    c = P.coefficients()
    assert isinstance(c, PlantCoefficients) and c._fields == ("a", "k_i", "k_j", "b", "c_l", "c_m")
    expected = (0.7 * 9.81 * 0.5 / 0.9, 80.0 / 0.9, 80.0 / 1.3, 1.0 / 1.3, 0.1 / 0.9, 0.2 / 1.3)
    assert c == pytest.approx(expected, rel=1e-15)
    assert all(type(v) is float for v in c)
    assert (c.a, c.k_i, c.k_j, c.b) == (P.gravity_coefficient, P.link_stiffness, P.motor_stiffness, P.input_gain)


def test_dampings_are_numbers_and_the_flag_says_whether_they_are_zero():
    undamped = FlexibleJointParams().coefficients()
    assert (undamped.c_l, undamped.c_m) == (0.0, 0.0) and not undamped.damped
    assert FlexibleJointParams(link_damping=0.1).coefficients().damped
    assert FlexibleJointParams(motor_damping=0.1).coefficients().damped
    batch = FlexibleJointParams(k=np.array([90.0, 110.0]), motor_damping=np.array([0.0, 0.3])).coefficients()
    assert batch.damped and not FlexibleJointParams(k=np.array([90.0, 110.0])).coefficients().damped


def test_batched_coefficients_broadcast_every_field():
    p = FlexibleJointParams(k=np.array([90.0, 100.0, 110.0]))
    assert p.batch_size == 3 and FlexibleJointParams().batch_size is None
    c = p.coefficients()
    for value in c:
        assert isinstance(value, np.ndarray) and value.shape == (3,)
    np.testing.assert_array_equal(c.k_i, [90.0, 100.0, 110.0])
    np.testing.assert_array_equal(c.a, [9.8, 9.8, 9.8])
    for i, k in enumerate((90.0, 100.0, 110.0)):  # row i is the coefficients of plant i
        assert tuple(float(v[i]) for v in c) == FlexibleJointParams(k=k).coefficients()


def test_natural_frequencies_are_the_linearization_eigenvalues():
    """Oracle: the eigenvalues of A at x = 0 (undamped) are ±jω for the two natural frequencies."""
    p = FlexibleJointParams()
    low, high = p.natural_frequencies
    A, _ = linearize(p)
    omegas = np.sort(np.abs(np.linalg.eigvals(A).imag))[::2]
    np.testing.assert_allclose([low, high], omegas, rtol=1e-12)
    assert (low, high) == pytest.approx((2.186, 14.319), abs=5e-4)  # the docstring's figures


def test_replace_and_scaled_validate_again():
    assert P.replace(k=50.0).k == 50.0 and P.replace(k=50.0).m == P.m
    assert P.scaled(k=0.5, J=2.0) == P.replace(k=40.0, J=2.6)
    with pytest.raises(ValueError, match="^FlexibleJointParams.k must be > 0.0 and finite, got -40.0$"):
        P.scaled(k=-0.5)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"m": 0.0}, "FlexibleJointParams.m must be > 0.0 and finite, got 0.0"),
        ({"I": math.inf}, "FlexibleJointParams.I must be > 0.0 and finite, got inf"),
        ({"k": np.array([1.0, -2.0])}, "FlexibleJointParams.k must be > 0.0 and finite, got -2.0"),
        ({"link_damping": -0.1}, "FlexibleJointParams.link_damping must be >= 0.0 and finite, got -0.1"),
        ({"J": np.ones((2, 2))}, "FlexibleJointParams.J must be a scalar or a 1-D array, got shape (2, 2)"),
        (
            {"k": np.ones(2), "J": np.ones(3)},
            "FlexibleJointParams.J must have the length of the other array fields (k: 2), got 3",
        ),
    ],
)
def test_bad_fields_raise_naming_the_field_and_the_range(changes, message):
    with pytest.raises(ValueError) as info:
        FlexibleJointParams(**changes)
    assert str(info.value) == message


def test_zero_damping_is_valid():
    assert FlexibleJointParams(link_damping=0.0, motor_damping=0.0).coefficients().c_l == 0.0
