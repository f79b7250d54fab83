"""The native vector env equals N single envs step for step (autoreset included), and the
SB3 adapter equals stable-baselines3's DummyVecEnv over single envs."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import flexjoint_gym  # noqa: F401
from flexjoint_gym.env import FlexibleJointEnv
from flexjoint_gym.vector_env import FlexibleJointVectorEnv

# Short episodes so that autoresets happen; a strong random policy so that some copies run away.
CONFIGS = {
    "tracking": dict(scenario="tracking", episode_seconds=0.3),
    "randomized-noisy": dict(
        scenario="tracking",
        episode_seconds=0.25,
        param_randomization={"k": 0.4, "J": 0.2, "m": 0.3},
        observation_noise=[0.01, 0.05, 0.01, 0.05],
    ),
    "runaway": dict(scenario="paper-regulation", episode_seconds=0.5, max_torque=2000.0),
    # runaways desynchronize the copies: the grouped disturbance evaluation is exercised
    "desync": dict(scenario="tracking", episode_seconds=0.4, max_torque=3000.0),
    "log-reward": dict(
        scenario="paper-tracking-1hz", episode_seconds=0.3, reward_weights={"log_error": 2.0, "abs_error": 1.0}
    ),
    "fine-dt": dict(scenario="paper-tracking-1hz", dt=0.004, substeps=3, episode_seconds=0.1),
}
STEP_KEYS = ("time", "reference", "disturbance", "state", "torque")
# The random multi-sine disturbance contracts its sines with a matrix product in the vector
# env (one basis per group of copies at the same step) and per copy in the single env; the
# two round differently in the last bit. Everything else is bit-identical.
ROUNDS_DIFFERENTLY = {"tracking", "randomized-noisy", "desync"}


def _assert_equal(a, b, exact, err_msg=""):
    a, b = np.asarray(a), np.asarray(b)
    if exact or a.dtype == bool or a.dtype == object:
        np.testing.assert_array_equal(a, b, err_msg=err_msg)
    else:
        tol = 1e-6 if a.dtype == np.float32 else 1e-12
        np.testing.assert_allclose(a, b, rtol=tol, atol=tol * 1e-2, err_msg=err_msg)


def _actions(n_envs, n_steps, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 2.0, size=(n_steps, n_envs, 1)).astype(np.float32)  # biased: some run away


def _assert_info_equal(vec_info, ref_info, keys, exact=True):
    for key in keys:
        if key not in ref_info:
            assert key not in vec_info or not vec_info["_" + key].any(), key
            continue
        np.testing.assert_array_equal(vec_info["_" + key], ref_info["_" + key], err_msg=key)
        mask = ref_info["_" + key]
        _assert_equal(np.asarray(vec_info[key])[mask], np.asarray(ref_info[key])[mask], exact, err_msg=key)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_vector_env_equals_sync_vector_env_of_single_envs(name, mode):
    kwargs, n, exact = CONFIGS[name], 5, name not in ROUNDS_DIFFERENTLY
    vec = FlexibleJointVectorEnv(n, autoreset_mode=mode, **kwargs)
    ref = SyncVectorEnv([lambda: FlexibleJointEnv(**kwargs) for _ in range(n)], autoreset_mode=mode)
    obs_v, info_v = vec.reset(seed=123)
    obs_r, info_r = ref.reset(seed=123)
    np.testing.assert_array_equal(obs_v, obs_r)
    _assert_info_equal(info_v, info_r, ("time", "reference", "disturbance", "state"), exact)
    n_done = 0
    for actions in _actions(n, 120):
        out_v, out_r = vec.step(actions), ref.step(actions)
        for a, b in zip(out_v[:4], out_r[:4], strict=False):
            _assert_equal(a, b, exact)
        _assert_info_equal(out_v[4], out_r[4], STEP_KEYS, exact)
        if mode is AutoresetMode.SAME_STEP and "final_obs" in out_r[4]:
            mask = out_r[4]["_final_obs"]
            np.testing.assert_array_equal(out_v[4]["_final_obs"], mask)
            _assert_equal(out_v[4]["final_obs"][mask], np.stack(list(out_r[4]["final_obs"][mask])), exact)
            _assert_info_equal(out_v[4]["final_info"], out_r[4]["final_info"], STEP_KEYS, exact)
        n_done += int(np.sum(out_r[2] | out_r[3]))
    assert n_done >= n  # autoreset really was exercised


def test_runaway_config_really_terminates():
    vec = FlexibleJointVectorEnv(4, **CONFIGS["runaway"])
    vec.reset(seed=0)
    terminated_any = False
    for actions in _actions(4, 60, seed=1):
        _, _, terminated, _, info = vec.step(actions)
        if terminated.any():
            terminated_any = True
            assert set(info["termination"][terminated]) <= {"runaway state", "non-finite state"}
    assert terminated_any


def test_make_vec_passes_its_keywords():
    venv = gym.make_vec("FlexibleJoint-v0", num_envs=3, vectorization_mode="vector_entry_point", dt=0.02)
    assert isinstance(venv.unwrapped, FlexibleJointVectorEnv)
    assert venv.unwrapped.dt == 0.02
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 9) and obs.dtype == np.float32
    assert venv.observation_space.contains(obs)
    venv.close()


def test_max_episode_steps_sets_the_episode_length():
    vec = FlexibleJointVectorEnv(2, max_episode_steps=7)
    vec.reset(seed=0)
    truncs = [vec.step(np.zeros((2, 1), np.float32))[3] for _ in range(7)]
    assert not any(t.any() for t in truncs[:6]) and truncs[6].all()


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((3, 2), np.float32), "shape"),
        (np.zeros((2, 1), np.float32), "shape"),
        (np.array([[0.0], [np.nan], [0.0]], np.float32), "finite"),
    ],
)
def test_bad_actions_raise(bad, match):
    vec = FlexibleJointVectorEnv(3)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        vec.step(bad)


def test_invalid_arguments_raise():
    with pytest.raises(ValueError, match="^FlexibleJointVectorEnv.num_envs must be an integer >= 1, got 0$"):
        FlexibleJointVectorEnv(0)
    with pytest.raises(ValueError, match="^FlexibleJointVectorEnv.max_episode_steps must be an integer >= 1, got 1.5$"):
        FlexibleJointVectorEnv(2, max_episode_steps=1.5)
    message = "^FlexibleJointVectorEnv.autoreset_mode must be one of 'NextStep', 'SameStep', got "
    with pytest.raises(ValueError, match=message + "'sometimes'$"):
        FlexibleJointVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match=message + "'Disabled'$"):
        FlexibleJointVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(ValueError, match="^FlexibleJointVectorEnv.render_mode must be one of 'rgb_array' or None"):
        FlexibleJointVectorEnv(2, render_mode="human")
    assert FlexibleJointVectorEnv(2, autoreset_mode="SameStep").autoreset_mode is AutoresetMode.SAME_STEP
    with pytest.raises(TypeError):
        FlexibleJointVectorEnv(2, colour="red")


def test_batched_episode_draws_equal_single_draws():
    """core.draw_episodes (the vector env's reset) gives each copy what draw_episode gives it alone."""
    from flexjoint_gym import core
    from flexjoint_gym.scenarios import resolve_scenario

    kwargs = dict(CONFIGS["randomized-noisy"])
    sc = resolve_scenario(kwargs.pop("scenario"), kwargs)

    def gens(seed):
        return core.spawn_generators(np.random.default_rng(seed))

    batch = core.draw_episodes(sc, [gens(seed) for seed in range(6)])
    for seed in range(6):
        alone = core.draw_episode(sc, gens(seed))
        for field in ("x0", "reference_theta", "disturbance_theta", "noise"):
            np.testing.assert_array_equal(getattr(batch, field)[seed], getattr(alone, field), err_msg=field)
        assert batch.params[seed] == alone.params and batch.drawn_params[seed] == alone.drawn_params


def test_vector_info_arrays_cannot_be_written_into_the_env():
    """info's state, reference and disturbance are read-only views: a user cannot corrupt the env."""
    vec = FlexibleJointVectorEnv(3)
    vec.reset(seed=0)
    _, _, _, _, info = vec.step(np.zeros((3, 1), np.float32))
    before = info["state"].copy()
    for key in ("state", "reference", "disturbance"):
        with pytest.raises(ValueError, match="read-only"):
            info[key][(0,) * info[key].ndim] = 1.0
    np.testing.assert_array_equal(vec.state, before)
