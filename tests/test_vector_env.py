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
    # every non-ideality on, with noise and randomized inertias (docs/model.md)
    "nonidealities": dict(
        scenario="hardware-like",
        episode_seconds=0.3,
        max_torque=3000.0,
        link_coulomb_friction=2.0,
        friction_velocity_scale=0.2,
        input_delay=2,
        torque_lag=0.02,
        torque_slew_rate=5e4,
        observation_noise=0.01,
        param_randomization={"I": 0.2, "J": 0.2},
    ),
    # the effects drawn per copy and per episode (effect_randomization), zeros included
    "randomized-effects": dict(
        scenario="hardware-like",
        episode_seconds=0.3,
        max_torque=3000.0,
        substeps=6,
        effect_randomization={
            "link_coulomb_friction": [0.0, 1.0],
            "motor_coulomb_friction": [0.0, 4.0],
            "input_delay": [0, 3],
            "torque_lag": [0.0, 0.02],
            "encoder_counts": [256, 4096, 0],
        },
    ),
}


def assert_same(a, b, path="") -> None:
    """``a`` and ``b`` equal in everything: dict keys, array shapes, dtypes and every bit of the values."""
    if isinstance(a, dict) or isinstance(b, dict):
        assert isinstance(a, dict) and isinstance(b, dict), path
        assert sorted(a) == sorted(b), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for key in a:
            assert_same(a[key], b[key], f"{path}[{key!r}]")
    elif isinstance(a, tuple) or isinstance(b, tuple):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape and a.dtype == b.dtype, f"{path}: {a.shape} {a.dtype} != {b.shape} {b.dtype}"
        if a.dtype == object:
            for i, (x, y) in enumerate(zip(a.tolist(), b.tolist(), strict=True)):
                assert_same(x, y, f"{path}[{i}]")
        else:
            np.testing.assert_array_equal(a, b, err_msg=path, strict=True)
    else:
        assert type(a) is type(b) and (a == b or (a != a and b != b)), f"{path}: {a!r} != {b!r}"


def _actions(n_envs, n_steps, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 2.0, size=(n_steps, n_envs, 1)).astype(np.float32)  # biased: some run away


def _run_both(vec, ref, n, n_steps=120, seed=123):
    """Step both vector envs with the same actions; every output must be the same. Returns the episode ends."""
    assert_same(vec.reset(seed=seed), ref.reset(seed=seed), "reset")
    n_done = 0
    for t, actions in enumerate(_actions(n, n_steps)):
        out_v, out_r = vec.step(actions), ref.step(actions)
        assert_same(out_v, out_r, f"step {t}")
        n_done += int(np.sum(out_r[2] | out_r[3]))
    return n_done


@pytest.mark.slow
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_vector_env_equals_sync_vector_env_of_single_envs(name, mode):
    """Bit for bit, info keys, masks and masked-out entries included, autoreset out of step included."""
    kwargs, n = CONFIGS[name], 5
    vec = FlexibleJointVectorEnv(n, autoreset_mode=mode, **kwargs)
    ref = SyncVectorEnv([lambda: FlexibleJointEnv(**kwargs) for _ in range(n)], autoreset_mode=mode)
    assert _run_both(vec, ref, n) >= n  # autoreset really was exercised


@pytest.mark.slow
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_make_vec_vector_entry_point_equals_sync_with_frames(mode):
    """gym.make_vec's two modes under the random disturbance, copies terminating out of step; frames too."""
    kwargs = dict(episode_seconds=0.3, max_torque=3000.0, render_mode="rgb_array")
    n = 4
    native = gym.make_vec("FlexibleJoint-v0", n, "vector_entry_point", autoreset_mode=mode, **kwargs)
    sync = gym.make_vec("FlexibleJoint-v0", n, "sync", vector_kwargs={"autoreset_mode": mode}, **kwargs)
    assert isinstance(native.unwrapped, FlexibleJointVectorEnv)
    assert native.metadata["render_fps"] == sync.metadata["render_fps"] == 100.0
    assert_same(native.reset(seed=7), sync.reset(seed=7), "reset")
    assert_same(native.render(), sync.render(), "first frames")
    kinds = set()
    for t, actions in enumerate(_actions(n, 70, seed=3)):
        out_n, out_s = native.step(actions), sync.step(actions)
        assert_same(out_n, out_s, f"step {t}")
        kinds |= {("terminated", bool(out_s[2].any())), ("truncated", bool(out_s[3].any()))}
        if t % 20 == 0:
            assert_same(native.render(), sync.render(), f"frames {t}")
    assert ("terminated", True) in kinds and ("truncated", True) in kinds
    native.close(), sync.close()


def test_reset_options_set_every_copys_initial_state():
    kwargs = dict(scenario="tracking", episode_seconds=0.2)
    x0 = [0.1, -0.2, 0.05, 0.3]
    vec = FlexibleJointVectorEnv(3, **kwargs)
    ref = SyncVectorEnv([lambda: FlexibleJointEnv(**kwargs) for _ in range(3)])
    out_v, out_r = vec.reset(seed=1, options={"initial_state": x0}), ref.reset(seed=1, options={"initial_state": x0})
    assert_same(out_v, out_r)
    np.testing.assert_array_equal(vec.state, np.tile(x0, (3, 1)))
    rows = np.arange(12.0).reshape(3, 4) * 0.01
    vec.reset(seed=1, options={"initial_state": rows})
    np.testing.assert_array_equal(vec.state, rows)
    with pytest.raises(ValueError, match=r"^FlexibleJointVectorEnv.reset.options\['initial_state'\] must lie within"):
        vec.reset(options={"initial_state": [100.0, 0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"^FlexibleJointVectorEnv.reset.options\['initial_state'\] must be 4"):
        vec.reset(options={"initial_state": [0.0, 0.0]})


def test_step_after_close_raises():
    vec = FlexibleJointVectorEnv(2)
    vec.reset(seed=0)
    vec.close()
    with pytest.raises(RuntimeError, match="closed"):
        vec.step(np.zeros((2, 1), np.float32))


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
        (np.array([[0.5 + 1j], [0.0], [0.0]]), "real numbers"),
        (np.array([["0.5"], ["0"], ["0"]]), "real numbers"),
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


def test_termination_reasons_of_runaway_and_non_finite_copies_in_one_batch():
    """Each terminated copy reports core.termination_reason of its state; the others None."""
    from flexjoint_gym import core

    env = FlexibleJointVectorEnv(3, "paper-regulation", max_torque=1e308)
    env.reset(seed=0)
    actions = np.array([[1.0], [1e-305], [0.0]])  # float64: an overflow, a runaway (u = 1000 N·m), neither
    seen = set()
    for _ in range(40):
        _, _, terminated, _, info = env.step(actions)
        if terminated.any():
            for i in range(3):
                expected = core.termination_reason(info["state"][i]) if terminated[i] else None
                assert info["termination"][i] == expected and info["_termination"][i] == terminated[i]
                seen.add(expected)
    assert {core.TerminationReason.RUNAWAY, core.TerminationReason.NON_FINITE} <= seen
