"""Tests of baselines.rl.wrappers: the Gymnasium FeatureWrapper equals FeatureVecEnv step for step,
and the numpy-only modules import neither torch nor stable-baselines3."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flexjoint_gym  # noqa: F401 - registers FlexibleJoint-v0
from baselines.rl.actions import ActionMap
from baselines.rl.features import N_FEATURES, FeatureSet, TorqueLimits
from baselines.rl.wrappers import FeatureWrapper
from flexjoint_gym.scenarios import get_scenario

# short episodes with a tight runaway bound, so that an episode ends within the test
SCENARIO = dataclasses.replace(get_scenario("tracking"), angle_limit=0.3, episode_seconds=0.4, max_torque=50.0)
DESIGNS = [
    (ActionMap(), FeatureSet()),
    (ActionMap("feedforward", residual_torque=60.0, change_weight=2.0), FeatureSet()),
    (ActionMap("feedforward", residual_torque=60.0, expo=0.5, smoothing=0.6), FeatureSet(integral=False)),
    (ActionMap(smoothing=0.7, change_weight=1.0), FeatureSet()),
    (ActionMap("smc-residual", residual_torque=30.0, expo=0.3, smoothing=0.4, change_weight=1.0), FeatureSet()),
    (ActionMap("adaptive-smc-residual", residual_torque=30.0, smoothing=0.4), FeatureSet(identified=True)),
]


@pytest.mark.parametrize(
    "action_map, feature_set",
    DESIGNS,
    ids=["direct", "feedforward", "expo-smoothed", "direct-low-pass", "smc-residual", "identified"],
)
def test_wrapper_equals_feature_vec_env_step_for_step(action_map, feature_set):
    """The same actions into FeatureWrapper(gym.make(...)) and FeatureVecEnv(SB3VecEnv(1, ...)):
    the same features bit for bit (terminal ones included), the same rewards and episode ends."""
    limits = _step_both(action_map, feature_set)
    assert set(limits) == {SCENARIO.max_torque}


@pytest.mark.parametrize("design", ["direct", "adaptive-smc-residual"])
def test_wrapper_equals_feature_vec_env_under_torque_limits(design):
    """With TorqueLimits both wrappers draw the same limit for each episode from the same seed,
    and clip the torque there: the same features, rewards and episode ends, bit for bit."""
    action_map = ActionMap(design, residual_torque=30.0) if design != "direct" else ActionMap()
    feature_set = FeatureSet(identified=design != "direct")
    limits = _step_both(action_map, feature_set, TorqueLimits(share=0.7, low=10.0, high=30.0))
    reduced = [v for v in limits if v < SCENARIO.max_torque]
    assert reduced and len(reduced) < len(limits) and all(10.0 <= v <= 30.0 for v in reduced)


def _step_both(action_map, feature_set, torque_limits=None) -> list[float]:
    """Step both wrappers with the same random actions; the limit of each episode played."""
    pytest.importorskip("stable_baselines3")
    from baselines.rl.vec_env import FeatureVecEnv
    from flexjoint_gym.sb3 import SB3VecEnv

    env = FeatureWrapper(
        gym.make("FlexibleJoint-v0", scenario=SCENARIO),
        action=action_map,
        features=feature_set,
        torque_limits=torque_limits,
    )
    venv = FeatureVecEnv(
        SB3VecEnv(1, scenario=SCENARIO), action_map=action_map, feature_set=feature_set, torque_limits=torque_limits
    )
    rng = np.random.default_rng(7)
    venv.seed(5)
    f_vec = venv.reset()
    f_one, _ = env.reset(seed=5)
    limits = [float(env.tracker.limit[0])]
    episodes = 0
    for _ in range(300 if torque_limits else 150):
        np.testing.assert_array_equal(f_one, f_vec[0])
        assert env.tracker.limit[0] == venv.tracker.limit[0]
        action = rng.uniform(-1.2, 1.2, (1, 1)).astype(np.float32)
        f_vec, r_vec, dones, infos = venv.step(action)
        f_one, r_one, terminated, truncated, _ = env.step(action[0])
        assert dones[0] == (terminated or truncated)
        np.testing.assert_allclose(r_one, r_vec[0], rtol=1e-6)
        if dones[0]:
            np.testing.assert_array_equal(f_one, infos[0]["terminal_observation"])
            episodes += 1
            f_one, _ = env.reset()  # the next episode continues the seeded stream, as the vector env's autoreset
            limits.append(float(env.tracker.limit[0]))
    assert episodes >= 2
    assert env.observation_space.shape == (N_FEATURES,) and env.observation_space.contains(f_one)
    return limits


def test_wrapper_passes_gymnasium_env_checker():
    from gymnasium.utils.env_checker import check_env

    env = FeatureWrapper(gym.make("FlexibleJoint-v0"), action={"design": "feedforward"})
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        check_env(env, skip_render_check=True)


def test_numpy_modules_import_no_torch():
    code = (
        "import sys; import baselines.rl.features, baselines.rl.actions, baselines.rl.wrappers, "
        "baselines.rl.hyperparams, baselines.rl.agents; "
        "bad = [m for m in ('torch', 'stable_baselines3') if m in sys.modules]; print(bad); sys.exit(bool(bad))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr


def test_control_periods_runs_each_episode_at_a_drawn_period():
    """ControlPeriods draws each episode's period from a seeded stream: both periods occur, the
    same seeds give the same draws, and an episode at 20 ms is that of the env made at dt = 0.02
    (features with ∫e1 dt at 20 ms, rewards and its 50 steps), bit for bit."""
    from gymnasium.utils.env_checker import check_env

    from baselines.rl.wrappers import ControlPeriods

    sc = dataclasses.replace(SCENARIO, angle_limit=3.0, episode_seconds=1.0)
    action = {"design": "smc-residual", "residual_torque": 20.0}

    def drawn(env, seeds):
        out = []
        for s in seeds:
            env.reset(seed=s)
            out.append(env.unwrapped.dt)
        return out

    env = FeatureWrapper(ControlPeriods(gym.make("FlexibleJoint-v0", scenario=sc), [0.01, 0.02]), action=action)
    periods = drawn(env, range(20))
    assert set(periods) == {0.01, 0.02} and periods == drawn(env, range(20))
    seed = periods.index(0.02)
    twin = FeatureWrapper(gym.make("FlexibleJoint-v0", scenario=sc, dt=0.02), action=action)
    f, _ = env.reset(seed=seed)
    g, _ = twin.reset(seed=seed)
    rng = np.random.default_rng(1)
    for k in range(50):
        np.testing.assert_array_equal(f, g)
        a = rng.uniform(-1, 1, (1,)).astype(np.float32)
        f, r, term, trunc, _ = env.step(a)
        g, q, term2, trunc2, _ = twin.step(a)
        assert (r, term, trunc) == (q, term2, trunc2)
        if k == 48:  # the memory of the episode (zeroed when it ends)
            assert env.tracker.memory.integral[0] == twin.tracker.memory.integral[0] != 0
    assert trunc and env.tracker.dt == 0.02
    np.testing.assert_array_equal(f, g)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        check_env(env, skip_render_check=True)
    for bad in ([0.01], [0.01, 0.01], [0.02, "x"], [0.01, math.inf], 0.02):
        with pytest.raises(ValueError, match=r"ControlPeriods.periods must be a list of two or more distinct"):
            ControlPeriods(gym.make("FlexibleJoint-v0"), bad)
