"""Gymnasium's env checker, then a pickled copy that continues as the original does (mid-episode)."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

from flexjoint_gym.env import FlexibleJointEnv


def assert_checked_and_pickles(kwargs: dict, seed: int, warm_steps: int, keys: tuple = ()) -> FlexibleJointEnv:
    """``check_env`` on ``gym.make(**kwargs)`` with warnings as errors; then a FlexibleJointEnv stepped
    ``warm_steps`` times, pickled, and both stepped on: the same observations (and ``info[key]`` for
    ``keys``) for 10 steps. Returns the original env."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("FlexibleJoint-v0", **kwargs).unwrapped)
    env = FlexibleJointEnv(**kwargs)
    env.reset(seed=seed)
    for _ in range(warm_steps):
        env.step(np.array([0.4], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(10):
        a, b = env.step(np.array([-0.2], np.float32)), clone.step(np.array([-0.2], np.float32))
        np.testing.assert_array_equal(a[0], b[0])
        for key in keys:
            assert a[4][key] == b[4][key], key
    return env
