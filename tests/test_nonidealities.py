"""The non-idealities of a real arm: friction, the actuator, the sensors and the hardware-like preset.

Each is checked against an independent oracle: a tight solve_ivp of equations written out here,
the energy the friction dissipates, the closed forms of a lag and a slew limit on a step, the
encoder's grid. The vector env equals SyncVectorEnv of single envs with every effect on.
"""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import SyncVectorEnv
from scipy.integrate import solve_ivp
from test_vector_env import _run_both

import flexjoint_gym  # noqa: F401
from flexjoint_gym.dynamics import energy
from flexjoint_gym.env import FlexibleJointEnv
from flexjoint_gym.nonidealities import VelocityMeasurement
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.scenarios import SCENARIOS, ScenarioName, get_scenario
from flexjoint_gym.vector_env import FlexibleJointVectorEnv

P = FlexibleJointParams()
X0 = [0.3, 0.5, 0.3, 0.5]
QUIET = dict(scenario="paper-regulation", disturbance={"zero": {}}, initial_state=X0)


def _plant(x, u, friction=(0.0, 0.0), v_s=1.0):
    """The equations of motion written out, with tanh-smoothed Coulomb friction (F_l, F_m) [N·m]."""
    x1, x2, x3, x4 = x
    f_l, f_m = friction
    a2 = (-P.m * P.g * P.l * math.sin(x1) - P.k * (x1 - x3) - f_l * math.tanh(x2 / v_s)) / P.I
    a4 = (P.k * (x1 - x3) + u - f_m * math.tanh(x4 / v_s)) / P.J
    return [x2, a2, x4, a4]


def _rollout(env, actions):
    env.reset(seed=0)
    states, infos = [env.unwrapped.state], []
    for a in actions:
        _, _, _, _, info = env.step(np.array([a], np.float32))
        states.append(info["state"])
        infos.append(info)
    return np.array(states), infos


# -- friction ----------------------------------------------------------------------------------
def test_friction_matches_a_tight_solve_ivp():
    friction, v_s, dt, steps = (2.0, 1.0), 0.2, 0.002, 500
    env = FlexibleJointEnv(
        **QUIET, dt=dt, link_coulomb_friction=2.0, motor_coulomb_friction=1.0, friction_velocity_scale=v_s
    )
    states, _ = _rollout(env, [0.0] * steps)
    t = np.arange(steps + 1) * dt
    ref = solve_ivp(lambda _, x: _plant(x, 0.0, friction, v_s), (0, t[-1]), X0, t_eval=t, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(states, ref.y.T, atol=1e-6)
    assert np.abs(states[:, 1]).min() < 0.05  # the link's velocity crossed zero: the smoothed sign was exercised


def test_friction_dissipates_energy_at_the_rate_of_its_model():
    """dE/dt = −x2 F_l tanh(x2/v_s) − x4 F_m tanh(x4/v_s) with u = d = 0: the energy lost equals its integral."""
    f_l, f_m, v_s, dt, steps = 1.5, 0.8, 0.1, 0.002, 400
    env = FlexibleJointEnv(
        **QUIET, dt=dt, link_coulomb_friction=f_l, motor_coulomb_friction=f_m, friction_velocity_scale=v_s
    )
    states, _ = _rollout(env, [0.0] * steps)

    def augmented(_, y):
        x2, x4 = y[1], y[3]
        power = x2 * f_l * math.tanh(x2 / v_s) + x4 * f_m * math.tanh(x4 / v_s)
        return [*_plant(y[:4], 0.0, (f_l, f_m), v_s), power]

    t = np.arange(steps + 1) * dt
    sol = solve_ivp(augmented, (0, t[-1]), [*X0, 0.0], t_eval=t, rtol=1e-11, atol=1e-12)
    lost = energy(states[0], P) - energy(states, P)
    assert sol.y[4, -1] > 0.1  # a substantial loss
    np.testing.assert_allclose(lost, sol.y[4], atol=1e-6)


# -- the actuator ------------------------------------------------------------------------------
@pytest.mark.parametrize("delay", [1, 3])
def test_the_delayed_env_applies_action_k_at_step_k_plus_d(delay):
    rng = np.random.default_rng(delay)
    actions = rng.uniform(-1, 1, 40).astype(np.float32).astype(float)
    _, infos = _rollout(FlexibleJointEnv(**QUIET, input_delay=delay), actions)
    applied = [info["applied_torque"] for info in infos]
    expected = [0.0] * delay + [100.0 * a for a in actions[:-delay]]
    assert applied == expected
    # and the plant moves as the undelayed one fed the shifted actions
    delayed, _ = _rollout(FlexibleJointEnv(**QUIET, input_delay=delay), actions)
    shifted, _ = _rollout(FlexibleJointEnv(**QUIET), [0.0] * delay + list(actions[:-delay]))
    np.testing.assert_allclose(delayed, shifted, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "lag, rate, closed_form",
    [
        (0.05, math.inf, lambda t: 50.0 * (1.0 - np.exp(-t / 0.05))),
        (0.0, 400.0, lambda t: np.minimum(400.0 * t, 50.0)),
    ],
)
def test_lag_and_slew_limit_match_their_closed_forms_on_a_step(lag, rate, closed_form):
    steps, dt = 40, 0.01
    _, infos = _rollout(FlexibleJointEnv(**QUIET, torque_lag=lag, torque_slew_rate=rate), [0.5] * steps)
    t = np.arange(1, steps + 1) * dt
    np.testing.assert_allclose([info["applied_torque"] for info in infos], closed_form(t), rtol=1e-12, atol=1e-12)


def test_lag_with_slew_limit_and_the_plant_match_a_tight_solve_ivp():
    """The torque as a fifth state of solve_ivp: the env integrates the actuator exactly and the plant to 1e-6.

    The torque's rate jumps where the ramp meets the exponential, inside a period: RK4 loses its order
    at the kink, and eight substeps keep the plant within 1e-6.
    """
    lag, rate, dt, steps = 0.03, 1500.0, 0.005, 120
    actions = np.where(np.arange(steps) < 60, 0.8, -0.6)
    env = FlexibleJointEnv(**QUIET, dt=dt, substeps=8, torque_lag=lag, torque_slew_rate=rate)
    states, infos = _rollout(env, actions)
    y, out = np.array([*X0, 0.0]), [np.array([*X0, 0.0])]
    for a in actions:  # one solve per period, the command held

        def rhs(_, z, uc=100.0 * a):
            return [*_plant(z[:4], z[4]), float(np.clip((uc - z[4]) / lag, -rate, rate))]

        y = solve_ivp(rhs, (0, dt), y, rtol=1e-11, atol=1e-12).y[:, -1]
        out.append(y)
    out = np.array(out)
    np.testing.assert_allclose([i["applied_torque"] for i in infos], out[1:, 4], atol=1e-6)
    np.testing.assert_allclose(states, out[:, :4], atol=1e-6)
    assert np.any(np.abs(np.diff(out[:, 4])) > 0.99 * rate * dt)  # the slew limit was reached


# -- the sensors -------------------------------------------------------------------------------
@pytest.mark.parametrize("counts", [64, 4096])
def test_quantized_observations_lie_on_the_encoder_grid(counts):
    q = 2 * math.pi / counts
    env = FlexibleJointEnv(scenario="tracking", encoder_counts=counts, velocity_measurement="backward-difference")
    obs, info = env.reset(seed=3)
    reads, rng = [], np.random.default_rng(0)
    assert obs[1] == obs[3] == 0.0  # no previous reading at a reset: the velocity estimate is 0
    for _ in range(50):
        reads.append(q * np.floor(info["state"][[0, 2]] / q))
        np.testing.assert_array_equal(obs[[0, 2]], reads[-1].astype(np.float32))
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        n = obs[[0, 2]] / np.float32(q)
        np.testing.assert_allclose(n, np.round(n), atol=1e-4)  # on the grid, to float32 rounding
        estimate = (q * np.floor(info["state"][[0, 2]] / q) - reads[-1]) / env.dt
        np.testing.assert_array_equal(obs[[1, 3]], estimate.astype(np.float32))


# -- keywords, backends, the preset --------------------------------------------------------------
@pytest.mark.parametrize(
    "name, value, valid",
    [
        ("link_coulomb_friction", -1.0, ">= 0.0"),
        ("motor_coulomb_friction", math.nan, ">= 0.0"),
        ("friction_velocity_scale", 0.0, "> 0.0"),
        ("input_delay", 1.5, "an integer >= 0 and <= 10000"),
        ("input_delay", -1, "an integer >= 0"),
        ("torque_lag", -0.1, ">= 0.0"),
        ("torque_slew_rate", 0.0, r"a real number > 0 \[N·m/s\] \(math.inf: no limit\)"),
        ("encoder_counts", True, "an integer >= 0"),
        ("velocity_measurement", "central", "a VelocityMeasurement or one of 'exact', 'backward-difference'"),
    ],
)
def test_bad_values_are_refused_naming_the_keyword_and_its_range(name, value, valid):
    pattern = rf"^FlexibleJoint-v0 keyword {name}=.*: {name} must be {valid}"
    for make in (
        lambda: gym.make("FlexibleJoint-v0", **{name: value}),
        lambda: FlexibleJointVectorEnv(2, **{name: value}),
    ):
        with pytest.raises(ValueError, match=pattern):
            make()


def test_a_misspelled_keyword_gets_a_suggestion():
    with pytest.raises(TypeError, match="has no keyword 'encoder_count'; did you mean 'encoder_counts'"):
        gym.make("FlexibleJoint-v0", encoder_count=4096)


def test_too_much_friction_for_the_integrator_asks_for_substeps():
    with pytest.raises(
        ValueError, match=r"^FlexibleJoint-v0 keyword motor_coulomb_friction=10.0: substeps must be >= "
    ):
        gym.make("FlexibleJoint-v0", motor_coulomb_friction=10.0)


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"input_delay": 1}, "keyword input_delay=1"),
        ({"encoder_counts": 4096}, "keyword encoder_counts=4096"),
        ({"scenario": "hardware-like"}, "keyword scenario='hardware-like' (its motor_coulomb_friction=3.75)"),
    ],
)
def test_the_torch_backend_refuses_every_effect_by_name(kwargs, named):
    pytest.importorskip("torch")
    with pytest.raises(ValueError, match=r'^FlexibleJoint-v0 .*backend="numpy" \(the default\) supports them') as err:
        FlexibleJointVectorEnv(2, backend="torch", compile=False, **kwargs)
    assert named in str(err.value)


ALL_ON = dict(
    scenario="tracking",
    episode_seconds=0.25,
    substeps=4,
    link_coulomb_friction=2.0,
    motor_coulomb_friction=1.0,
    input_delay=2,
    torque_lag=0.02,
    torque_slew_rate=3000.0,
    encoder_counts=1024,
    velocity_measurement="backward-difference",
    observation_noise=0.01,
    param_randomization={"J": 0.2, "I": 0.2},
)


ALL_DRAWN = {
    **ALL_ON,
    "substeps": 8,
    "effect_randomization": {
        "motor_coulomb_friction": [0.0, 4.0],
        "input_delay": [0, 3],
        "torque_lag": [0.0, 0.02],
        "encoder_counts": [512, 0],
    },
}


@pytest.mark.parametrize(
    "kwargs", [ALL_ON, ALL_DRAWN, dict(scenario="hardware-like", episode_seconds=0.3, max_torque=3000.0)]
)
def test_vector_env_equals_sync_vector_env_with_every_effect_on(kwargs):
    vec = FlexibleJointVectorEnv(4, **kwargs)
    ref = SyncVectorEnv([lambda: FlexibleJointEnv(**kwargs) for _ in range(4)])
    assert _run_both(vec, ref, 4, n_steps=70) >= 4


def test_effects_set_to_off_change_nothing():
    off = dict(
        link_coulomb_friction=0.0,
        motor_coulomb_friction=0.0,
        friction_velocity_scale=0.5,
        input_delay=0,
        torque_lag=0.0,
        torque_slew_rate=math.inf,
        encoder_counts=0,
        velocity_measurement="exact",
    )
    a = _rollout(FlexibleJointEnv("tracking"), [0.3] * 50)[0]
    b = _rollout(FlexibleJointEnv("tracking", **off), [0.3] * 50)[0]
    assert a.tobytes() == b.tobytes()
    assert all(not sc.nonidealities() for name, sc in SCENARIOS.items() if name is not ScenarioName.HARDWARE_LIKE)


def test_the_hardware_like_preset_keeps_the_papers_plant_and_adds_the_testbeds_effects():
    preset, tracking = get_scenario("hardware-like"), get_scenario("tracking")
    assert preset.params == FlexibleJointParams() and preset.max_torque == tracking.max_torque == 100.0
    assert preset.reference == tracking.reference and preset.disturbance == tracking.disturbance
    assert preset.input_delay == 1 and preset.encoder_counts == 4096
    assert preset.motor_coulomb_friction == pytest.approx(0.0375 * preset.max_torque)
    assert preset.torque_lag == pytest.approx(0.18e-3 / 2.6)
    env = gym.make("FlexibleJoint-v0", scenario="hardware-like")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_scenario_fields_are_validated_without_the_env():
    base = get_scenario("tracking")
    with pytest.raises(ValueError, match=r"^Scenario.input_delay must be an integer >= 0 and <= 10000, got -1$"):
        dataclasses.replace(base, input_delay=-1)
    sc = dataclasses.replace(base, torque_slew_rate=10**400, velocity_measurement="backward-difference")
    assert sc.torque_slew_rate == math.inf and sc.velocity_measurement is VelocityMeasurement.BACKWARD_DIFFERENCE
    assert sc.nonidealities() == {"velocity_measurement": VelocityMeasurement.BACKWARD_DIFFERENCE}


def test_every_effect_on_passes_gymnasiums_checker_and_pickles_mid_episode():
    from _checked_env import assert_checked_and_pickles

    kwargs = {k: v for k, v in ALL_ON.items() if k != "param_randomization"}
    assert_checked_and_pickles(kwargs, seed=1, warm_steps=7, keys=("applied_torque",))
