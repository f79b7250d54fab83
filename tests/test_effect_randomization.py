"""effect_randomization: a real arm's effects drawn anew at each reset (docs/model.md, "Randomized effects").

Oracles: an effect drawn from a one-point range equals the env with that effect fixed; the draws
lie in their ranges and cover them; the vector env equals SyncVectorEnv of single envs with
every drawn effect on; the integrator's check uses the largest friction a draw can give.
"""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import SyncVectorEnv
from test_vector_env import _run_both

import flexjoint_gym  # noqa: F401
from flexjoint_gym.env import FlexibleJointEnv
from flexjoint_gym.scenarios import EffectRandomization, get_scenario
from flexjoint_gym.vector_env import FlexibleJointVectorEnv

#: Every effect drawn, zeros included (no friction, no delay, no lag, exact angles).
EVERY = {
    "link_coulomb_friction": [0.0, 1.0],
    "motor_coulomb_friction": [0.0, 4.0],
    "input_delay": [0, 2],
    "torque_lag": [0.0, 0.02],
    "encoder_counts": [1024, 4096, 0],
}


def _rollout(env, actions, seed=0):
    obs, info = env.reset(seed=seed)
    states, observations, infos = [info["state"]], [obs], [info]
    for a in actions:
        obs, _, _, _, info = env.step(np.array([a], np.float32))
        states.append(info["state"])
        observations.append(obs)
        infos.append(info)
    return np.array(states), np.array(observations), infos


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(scenario="hardware-like", substeps=6, episode_seconds=0.3, max_torque=3000.0, effect_randomization=EVERY),
        dict(
            scenario="tracking",
            episode_seconds=0.25,
            substeps=6,
            torque_slew_rate=3000.0,
            velocity_measurement="backward-difference",
            observation_noise=0.01,
            param_randomization={"J": 0.2, "I": 0.2},
            effect_randomization=EVERY,
        ),
        dict(scenario="tracking", episode_seconds=0.2, effect_randomization={"input_delay": [0, 3]}),
    ],
    ids=["hardware-like", "with-noise-and-plants", "delay-only"],
)
def test_vector_env_equals_sync_vector_env_with_the_effects_drawn(kwargs):
    vec = FlexibleJointVectorEnv(5, **kwargs)
    ref = SyncVectorEnv([lambda: FlexibleJointEnv(**kwargs) for _ in range(5)])
    assert _run_both(vec, ref, 5, n_steps=90) >= 5


def test_each_copy_holds_its_own_effects_in_the_vector_env():
    vec = FlexibleJointVectorEnv(64, scenario="hardware-like", substeps=6, effect_randomization=EVERY)
    _, info = vec.reset(seed=11)
    fx = info["effects"]
    assert sorted(k for k in fx if not k.startswith("_")) == sorted(EVERY)
    assert fx["input_delay"].dtype == np.int64 and fx["encoder_counts"].dtype == np.int64
    assert fx["torque_lag"].dtype == np.float64
    np.testing.assert_array_equal(vec._delays, fx["input_delay"])
    np.testing.assert_array_equal(vec._counts, fx["encoder_counts"])
    np.testing.assert_array_equal(vec._lags, fx["torque_lag"])
    np.testing.assert_array_equal(vec._friction_at, [fx["link_coulomb_friction"], fx["motor_coulomb_friction"]])
    np.testing.assert_array_equal(vec._friction.motor, fx["motor_coulomb_friction"] / 1.0)  # J = 1


def test_the_draws_lie_in_their_ranges_and_cover_them():
    env = FlexibleJointEnv(scenario="hardware-like", substeps=6, effect_randomization=EVERY, episode_seconds=0.02)
    draws = [env.reset(seed=s)[1]["effects"] for s in range(300)]
    for name in ("link_coulomb_friction", "motor_coulomb_friction", "torque_lag"):
        values = np.array([d[name] for d in draws])
        low, high = EVERY[name]
        assert np.all((low <= values) & (values <= high)) and all(type(d[name]) is float for d in draws)
        assert values.min() < low + 0.05 * (high - low) and values.max() > high - 0.05 * (high - low)
    assert {d["input_delay"] for d in draws} == {0, 1, 2} and all(type(d["input_delay"]) is int for d in draws)
    assert {d["encoder_counts"] for d in draws} == {0, 1024, 4096}
    # a reset without a seed continues the effects' stream
    env.reset(seed=5)
    assert env.reset()[1]["effects"] != env.reset(seed=5)[1]["effects"]


@pytest.mark.parametrize(
    "drawn, fixed",
    [
        ({"input_delay": [2, 2]}, {"input_delay": 2}),
        ({"encoder_counts": [1024]}, {"encoder_counts": 1024}),
        (
            {"motor_coulomb_friction": [1.5, 1.5], "link_coulomb_friction": [0.5, 0.5]},
            {"motor_coulomb_friction": 1.5, "link_coulomb_friction": 0.5},
        ),
        ({"input_delay": [0, 0], "encoder_counts": [0]}, {}),
    ],
)
def test_an_effect_drawn_from_one_value_is_that_effect_fixed(drawn, fixed):
    """Bit for bit: the draw only sets the episode's value; the plant, the actuator and the sensors are the same."""
    base = dict(scenario="tracking", substeps=4, velocity_measurement="backward-difference")
    actions = np.random.default_rng(0).uniform(-1, 1, 60)
    a = _rollout(FlexibleJointEnv(**base, effect_randomization=drawn), actions)
    b = _rollout(FlexibleJointEnv(**base, **fixed), actions)
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
    assert a[2][0]["effects"] == {k: v[0] for k, v in EffectRandomization(drawn).ranges}
    assert "effects" not in b[2][0]


def test_a_lag_drawn_from_one_value_is_that_lag_and_a_lag_of_zero_is_no_lag():
    """The per-copy lag's closed form (numpy's exp) against the fixed lag's (math.exp): to rounding."""
    actions = np.random.default_rng(1).uniform(-1, 1, 60)
    a = _rollout(FlexibleJointEnv("tracking", effect_randomization={"torque_lag": [0.02, 0.02]}), actions)
    b = _rollout(FlexibleJointEnv("tracking", torque_lag=0.02), actions)
    np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-12)
    c = _rollout(FlexibleJointEnv("tracking", effect_randomization={"torque_lag": [0.0, 0.0]}), actions)
    d = _rollout(FlexibleJointEnv("tracking"), actions)
    assert c[0].tobytes() == d[0].tobytes()  # a range of no lag: the ideal actuator


def test_without_the_keyword_nothing_changes_and_no_effects_are_reported():
    actions = [0.3] * 40
    a = _rollout(FlexibleJointEnv("hardware-like"), actions)
    b = _rollout(FlexibleJointEnv("hardware-like", effect_randomization={}), actions)
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
    assert "effects" not in a[2][0] and "effects" not in b[2][0]
    assert get_scenario("hardware-like").effect_randomization == EffectRandomization()


@pytest.mark.parametrize(
    "ranges, message",
    [
        ({"input_lag": [0, 1]}, r"ranges key must be one of 'link_coulomb_friction', .*, got 'input_lag'"),
        ({"torque_lag": [0.02, 0.01]}, r"ranges\['torque_lag'\] must have low <= high \[s\], got \[0.02, 0.01\]"),
        ({"motor_coulomb_friction": [-1.0, 1.0]}, r"ranges\['motor_coulomb_friction'\]\[0\] must be >= 0.0"),
        ({"link_coulomb_friction": [0.0, math.inf]}, r"ranges\['link_coulomb_friction'\]\[1\] must be >= 0.0 and <="),
        ({"input_delay": [0, 1.5]}, r"ranges\['input_delay'\]\[1\] must be an integer >= 0 and <= 10000, got 1.5"),
        ({"input_delay": [2, 1]}, r"ranges\['input_delay'\] must have low <= high \[control periods\]"),
        ({"input_delay": 1}, r"ranges\['input_delay'\] must be a \(low, high\) pair \[control periods\], got 1"),
        ({"torque_lag": "0.01"}, r"ranges\['torque_lag'\] must be a \(low, high\) pair \[s\]"),
        ({"encoder_counts": []}, r"ranges\['encoder_counts'\] must be a non-empty list of integers >= 0"),
        ({"encoder_counts": 4096}, r"ranges\['encoder_counts'\] must be a non-empty list of integers >= 0"),
        ({"encoder_counts": [4096, -1]}, r"ranges\['encoder_counts'\]\[1\] must be an integer >= 0"),
    ],
)
def test_bad_ranges_are_refused_naming_the_keyword_the_effect_and_its_range(ranges, message):
    pattern = rf"^FlexibleJoint-v0 keyword effect_randomization=.*: EffectRandomization\.{message}"
    for make in (
        lambda: gym.make("FlexibleJoint-v0", effect_randomization=ranges),
        lambda: FlexibleJointVectorEnv(2, effect_randomization=ranges),
    ):
        with pytest.raises(ValueError, match=pattern):
            make()


def test_a_value_that_is_not_a_dict_is_refused_by_name():
    with pytest.raises(
        TypeError, match=r"^FlexibleJoint-v0 keyword effect_randomization=\[.*must be an EffectRandomization"
    ):
        gym.make("FlexibleJoint-v0", effect_randomization=[("input_delay", (0, 1))])


def test_the_integrators_check_uses_the_largest_friction_a_draw_can_give():
    gym.make("FlexibleJoint-v0", scenario="hardware-like", motor_coulomb_friction=0.0)  # 4 substeps serve
    with pytest.raises(ValueError, match=r"^FlexibleJoint-v0 keyword effect_randomization=.*: substeps must be >= 7 "):
        gym.make(
            "FlexibleJoint-v0", scenario="hardware-like", effect_randomization={"motor_coulomb_friction": [0, 7.5]}
        )
    gym.make(
        "FlexibleJoint-v0",
        scenario="hardware-like",
        substeps=7,
        effect_randomization={"motor_coulomb_friction": [0, 7.5]},
    )


def test_the_observation_space_holds_the_coarsest_encoder():
    env = FlexibleJointEnv("hardware-like", effect_randomization={"encoder_counts": [64, 0, 4096]})
    fixed = FlexibleJointEnv("hardware-like", encoder_counts=64)
    np.testing.assert_array_equal(env.observation_space.high, fixed.observation_space.high)
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        for _ in range(20):
            obs = env.step(np.array([0.9], np.float32))[0]
            assert env.observation_space.contains(obs)


def test_the_torch_backend_refuses_it_by_name():
    pytest.importorskip("torch")
    with pytest.raises(
        ValueError,
        match=r"^FlexibleJoint-v0 keyword effect_randomization=\{'input_delay': \[0, 1\]\}: "
        r"the torch backend does not model the non-idealities \(effect_randomization\)",
    ):
        FlexibleJointVectorEnv(2, backend="torch", compile=False, effect_randomization={"input_delay": [0, 1]})


def test_it_passes_gymnasiums_checker_pickles_and_equals_its_dataclass_form():
    from _checked_env import assert_checked_and_pickles

    kwargs = dict(scenario="hardware-like", substeps=6, effect_randomization=EVERY)
    env = assert_checked_and_pickles(kwargs, seed=2, warm_steps=5)
    dataclass_form = FlexibleJointEnv(
        scenario="hardware-like", substeps=6, effect_randomization=EffectRandomization(EVERY)
    )
    assert dataclass_form.scenario == env.scenario
    assert EffectRandomization(EffectRandomization(EVERY).ranges) == EffectRandomization(EVERY)


@pytest.mark.parametrize("rate", [math.inf, 400.0, 3e6])
def test_the_per_copy_lag_is_the_fixed_lags_closed_form_copy_by_copy(rate):
    """A lag of 0 in the batch: the command at once (an unlimited rate) or a ramp (a finite one)."""
    from flexjoint_gym.nonidealities import actuator_torque, actuator_torque_per_lag

    lags = np.array([0.0, 0.001, 0.02, 0.3])
    u0, command = np.array([0.0, -3.0, 10.0, 50.0]), np.array([50.0, 4.0, -10.0, 50.0])
    for s in (0.0, 0.0025, 0.01):
        got = actuator_torque_per_lag(u0, command, s, lags, rate)
        for i, lag in enumerate(lags):
            if lag == 0.0 and math.isinf(rate):
                want = command[i]  # the ideal actuator holds the command over the whole period
            else:
                want = actuator_torque(np.float64(u0[i]), np.float64(command[i]), s, float(lag), rate)
            assert got[i] == pytest.approx(float(want), rel=1e-14, abs=1e-12)
