"""Tests of flexjoint_gym.validation: every check accepts, normalizes, and rejects with one wording."""

from __future__ import annotations

import math
from enum import Enum

import numpy as np
import pytest

from flexjoint_gym.validation import (
    check_array,
    check_bool,
    check_choice,
    check_count,
    check_enum,
    check_instance,
    check_int,
    check_range,
    check_real,
    check_real_array,
    check_state,
)


class Colour(str, Enum):
    RED = "red"
    BLUE = "blue"


def test_check_real_accepts_and_converts():
    assert check_real("A", "b", 3) == 3.0 and type(check_real("A", "b", 3)) is float
    assert check_real("A", "b", np.float32(0.5), low=0.0, high=1.0) == 0.5
    assert check_real("A", "b", 0.0, low=0.0) == 0.0  # >= low by default
    assert check_real("A", "b", 1.0, high=1.0, high_strict=False) == 1.0
    assert check_real("A", "b", np.array(2.5)) == 2.5


@pytest.mark.parametrize(
    ("value", "kwargs", "message"),
    [
        (-1.0, {"low": 0.0}, "A.b must be >= 0.0 and finite, got -1.0"),
        (0.0, {"low": 0.0, "strict": True}, "A.b must be > 0.0 and finite, got 0.0"),
        (1.0, {"low": 0.0, "high": 1.0}, "A.b must be >= 0.0 and < 1.0 and finite, got 1.0"),
        (3, {"high": 2}, "A.b must be < 2 and finite, got 3"),
        (3.0, {"high": 2.0, "high_strict": False}, "A.b must be <= 2.0 and finite, got 3.0"),
        (math.nan, {}, "A.b must be finite, got nan"),
        (math.inf, {"low": 0.0}, "A.b must be >= 0.0 and finite, got inf"),
        (True, {}, "A.b must be a real number (finite), got True"),
        ("x", {"low": 0.0, "strict": True}, "A.b must be a real number (> 0.0 and finite), got 'x'"),
        (None, {}, "A.b must be a real number (finite), got None"),
    ],
)
def test_check_real_rejects_with_the_range(value, kwargs, message):
    with pytest.raises(ValueError) as info:
        check_real("A", "b", value, **kwargs)
    assert str(info.value) == message


def test_check_int_and_check_count():
    assert check_int("A", "n", np.int64(5), low=1, high=5) == 5 and type(check_int("A", "n", np.int64(5))) is int
    assert check_count("A", "n", 1) == 1
    cases = [
        (lambda: check_int("A", "n", 0, low=1, high=10), "A.n must be an integer >= 1 and <= 10, got 0"),
        (lambda: check_int("A", "n", 11, low=1, high=10), "A.n must be an integer >= 1 and <= 10, got 11"),
        (lambda: check_int("A", "n", 2.0), "A.n must be an integer, got 2.0"),
        (lambda: check_int("A", "n", True, low=0), "A.n must be an integer >= 0, got True"),
        (lambda: check_count("A", "n", 0), "A.n must be an integer >= 1, got 0"),
        (lambda: check_count("A", "n", "3"), "A.n must be an integer >= 1, got '3'"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value) == message


def test_check_bool():
    assert check_bool("A", "flag", np.bool_(True)) is True
    assert check_bool("A", "flag", False) is False
    for bad in (1, 0, "yes", None):
        with pytest.raises(ValueError) as info:
            check_bool("A", "flag", bad)
        assert str(info.value) == f"A.flag must be True or False, got {bad!r}"


def test_check_instance_raises_type_error():
    assert check_instance("A", "x", 3, int) == 3
    with pytest.raises(TypeError) as info:
        check_instance("A", "x", "3", int)
    assert str(info.value) == "A.x must be an int, got str: '3'"


def test_check_choice_lists_the_valid_values():
    assert check_choice("A", "mode", None, ("a", "b", None)) is None
    assert check_choice("A", "mode", "b", ("a", "b")) == "b"
    with pytest.raises(ValueError) as info:
        check_choice("A", "mode", "c", ("a", "b", None))
    assert str(info.value) == "A.mode must be one of 'a', 'b' or None, got 'c'"
    with pytest.raises(ValueError) as info:
        check_choice("A", "mode", None, ("a", "b"))
    assert str(info.value) == "A.mode must be one of 'a', 'b', got None"
    with pytest.raises(ValueError) as info:
        check_choice("A", "mode", "x", ("rgb_array", None))
    assert str(info.value) == "A.mode must be one of 'rgb_array' or None, got 'x'"


def test_check_enum_takes_members_and_values_and_never_guesses():
    assert check_enum("A", "colour", Colour.RED, Colour) is Colour.RED
    assert check_enum("A", "colour", "blue", Colour) is Colour.BLUE
    for bad in ("Blue", "reed", 1, None):
        with pytest.raises(ValueError) as info:
            check_enum("A", "colour", bad, Colour)
        assert str(info.value) == f"A.colour must be a Colour or one of 'red', 'blue', got {bad!r}"
    with pytest.raises(ValueError, match="^colour must be a Colour or one of"):
        check_enum(None, "colour", "x", Colour)


def test_check_range():
    assert check_range("A", "r", (1, 2)) == (1.0, 2.0)
    assert check_range("A", "r", [0.5, 0.5], low=0.0) == (0.5, 0.5)
    cases = [
        ((2.0, 1.0), {}, "A.r must have low <= high, got (2.0, 1.0)"),
        ((-1.0, 1.0), {"low": 0.0}, "A.r[0] must be >= 0.0 and finite, got -1.0"),
        (3.0, {}, "A.r must be a (low, high) pair, got 3.0"),
        ((1.0, 2.0, 3.0), {}, "A.r must be a (low, high) pair, got (1.0, 2.0, 3.0)"),
    ]
    for value, kwargs, message in cases:
        with pytest.raises(ValueError) as info:
            check_range("A", "r", value, **kwargs)
        assert str(info.value) == message


def test_check_real_array_names_the_first_bad_entry():
    np.testing.assert_array_equal(check_real_array("A", "v", [1, 2], low=0.0), [1.0, 2.0])
    assert check_real_array("A", "v", 3.0, max_ndim=1).shape == ()
    with pytest.raises(ValueError) as info:
        check_real_array("A", "v", [1.0, -2.0, -3.0], low=0.0)
    assert str(info.value) == "A.v must be >= 0.0 and finite, got -2.0"
    with pytest.raises(ValueError) as info:
        check_real_array("A", "v", [[1.0]], max_ndim=1)
    assert str(info.value) == "A.v must be a scalar or a 1-D array, got shape (1, 1)"
    with pytest.raises(ValueError, match=r"^A.v must be real numbers, got 'x'$"):
        check_real_array("A", "v", "x")


def test_check_array_and_check_state():
    np.testing.assert_array_equal(check_state("A", "x0", (1, 2, 3, 4)), [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError) as info:
        check_state("A", "x0", [0.0, 0.0, 0.0])
    assert str(info.value) == "A.x0 must be 4 finite numbers (x1, x2, x3, x4), got shape (3,)"
    with pytest.raises(ValueError) as info:
        check_state("A", "x0", np.array([0.0, np.nan, 0.0, 0.0]))
    assert str(info.value) == "A.x0 must be 4 finite numbers (x1, x2, x3, x4), got [0.0, nan, 0.0, 0.0]"
    with pytest.raises(ValueError) as info:
        check_array("A", "Q", np.eye(3), (4, 4))
    assert str(info.value) == "A.Q must be 4 x 4 finite numbers, got shape (3, 3)"
    with pytest.raises(ValueError, match=r"^A.x0 must be 4 finite numbers \(x1, x2, x3, x4\), got 'abcd'$"):
        check_state("A", "x0", "abcd")
