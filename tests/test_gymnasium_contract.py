"""Gymnasium's own env test functions, run against every scenario.

The determinism rollout and the pickle test follow Gymnasium's ``tests/envs/test_envs.py``; the
checks of ``gymnasium.utils.env_checker`` and ``env_match.check_environments_match`` are called as
they are. The slow tier rolls whole episodes.
"""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import (
    check_reset_options,
    check_reset_seed_determinism,
    check_returned_data_not_reused,
    check_step_determinism,
    data_equivalence,
)
from gymnasium.utils.env_match import check_environments_match
from gymnasium.utils.passive_env_checker import env_render_passive_checker

import flexjoint_gym  # noqa: F401
from flexjoint_gym.env import FlexibleJointEnv
from flexjoint_gym.scenarios import ScenarioName

SCENARIOS = [s.value for s in ScenarioName]
ENV_ID = "FlexibleJoint-v0"


def _rollout_equal(env_a, env_b, steps: int, seed: int = 0) -> None:
    """Gymnasium's determinism rollout: the same seeds give identical obs, rewards, flags and infos."""
    assert data_equivalence(env_a.reset(seed=seed), env_b.reset(seed=seed), exact=True)
    env_a.action_space.seed(seed)
    for t in range(steps):
        action = env_a.action_space.sample()
        out_a, out_b = env_a.step(action), env_b.step(action)
        assert data_equivalence(out_a, out_b, exact=True), f"step {t}"
        if out_a[2] or out_a[3]:
            assert data_equivalence(env_a.reset(), env_b.reset(), exact=True)


def _check_scenario(scenario: str, steps: int) -> None:
    env_a, env_b = gym.make(ENV_ID, scenario=scenario), gym.make(ENV_ID, scenario=scenario)
    _rollout_equal(env_a, env_b, steps)
    for check in (check_reset_seed_determinism, check_reset_options, check_step_determinism):
        check(env_a.unwrapped)
    check_returned_data_not_reused(env_a.unwrapped)
    # pickle, mid-episode too
    clone = pickle.loads(pickle.dumps(env_a))
    _rollout_equal(env_a, clone, steps)
    # spec round trip: the remade env equals the original, and its spec too
    remade = gym.make(env_a.spec)
    assert remade.spec == env_a.spec and remade.spec.max_episode_steps == env_a.unwrapped.scenario.n_steps
    check_environments_match(env_a, remade, num_steps=steps, seed=3, info_comparison="equivalence")
    assert EnvSpec.from_json(env_a.spec.to_json()) == env_a.spec
    for env in (env_a, env_b, clone, remade):
        env.close()


def _check_render_modes(scenario: str) -> None:
    """Every declared render mode (and Gymnasium's rgb_array_list) renders through gym.make."""
    for mode in [*FlexibleJointEnv.metadata["render_modes"], "rgb_array_list"]:
        env = gym.make(ENV_ID, scenario=scenario, render_mode=mode)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        frame = env.render()
        env_render_passive_checker(env)
        if mode == "rgb_array":
            assert frame.shape == (500, 500, 3) and frame.dtype == np.uint8
        elif mode == "rgb_array_list":
            assert len(frame) >= 1 and frame[-1].shape == (500, 500, 3)
        else:
            assert frame is None
        env.close()


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_gymnasium_env_tests_pass(scenario):
    _check_scenario(scenario, steps=25)


@pytest.mark.parametrize("scenario", ["tracking"])
def test_render_modes(scenario):
    _check_render_modes(scenario)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_gymnasium_env_tests_pass_over_whole_episodes(scenario):
    _check_scenario(scenario, steps=1100)
    _check_render_modes(scenario)


def test_spec_round_trip_keeps_the_keywords():
    env = gym.make(ENV_ID, scenario="paper-tracking-1hz", dt=0.02)
    remade = gym.make(env.spec)
    assert remade.unwrapped.dt == 0.02 and remade.unwrapped.scenario == env.unwrapped.scenario
    assert remade.spec.max_episode_steps == 500
    check_environments_match(env, remade, num_steps=30, seed=1)
