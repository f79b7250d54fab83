"""Tests of flexjoint_gym.observation: the layout and the split into state and reference."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint_gym import observation
from flexjoint_gym.env import FlexibleJointEnv


def test_layout_is_consistent():
    assert observation.SIZE == 9 == len(observation.NAMES) == len(observation.UNITS)
    assert observation.NAMES[observation.STATE] == ("x1", "x2", "x3", "x4")
    assert observation.NAMES[observation.REFERENCE] == ("xd", "xd1", "xd2", "xd3", "xd4")


def test_split_gives_views_of_one_and_of_a_batch():
    obs = np.arange(18.0).reshape(2, 9)
    state, reference = observation.split(obs)
    np.testing.assert_array_equal(state, obs[:, :4])
    np.testing.assert_array_equal(reference, obs[:, 4:])
    assert np.shares_memory(state, obs) and np.shares_memory(reference, obs)
    one_state, one_ref = observation.split(obs[0])
    assert one_state.shape == (4,) and one_ref.shape == (5,)
    with pytest.raises(ValueError, match=r"^observation.split: obs must have 9 entries on its last axis, got shape"):
        observation.split(np.zeros(10))


def test_the_env_observation_follows_the_layout():
    env = FlexibleJointEnv("paper-tracking-1hz")
    obs, info = env.reset(seed=0)
    state, reference = observation.split(obs)
    np.testing.assert_array_equal(state, np.float32(info["state"]))
    np.testing.assert_array_equal(reference, np.float32(info["reference"]))
