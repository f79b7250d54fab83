"""Tests of baselines.benchmark.metrics.

Oracles: closed forms on a synthetic episode (e1 = 0.1 e^(−t) sampled every millisecond, u a
square wave of known amplitude and period), and the env's own bookkeeping for the rollout.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import flexjoint_gym  # noqa: F401 - registers FlexibleJoint-v0
from baselines.benchmark.metrics import (
    DEFAULT_TRANSIENT_TIME,
    STEADY_FROM,
    EpisodeMetrics,
    Trajectory,
    compute_metrics,
    episode_metrics,
    iae,
    rollout,
    settling_time,
    sliding_surface,
    steady_amplitude,
    time_rms,
    torque_rms,
    total_variation_rate,
)
from baselines.controllers.smc import SlidingModeController
from flexjoint_gym.core import TerminationReason

T_END, DT = 10.0, 1e-3
U0, PERIOD = 2.0, 1.0  # square wave: +U0 on the first half of each period, −U0 on the second


@pytest.fixture(scope="module")
def synthetic():
    n = int(round(T_END / DT))
    t = np.arange(n + 1) * DT
    e1 = 0.1 * np.exp(-t)
    e2 = -0.1 * np.exp(-t)
    phase = np.floor(t[:-1] / (PERIOD / 2) + 1e-9)
    u = np.where(phase % 2 == 0, U0, -U0)
    return t, e1, e2, u


def test_closed_forms(synthetic):
    t, e1, e2, u = synthetic
    m = compute_metrics(t, e1, e2, u, max_torque=4.0)
    assert m.duration == pytest.approx(T_END)
    assert m.n_steps == 10_000
    assert m.e1_iae == pytest.approx(0.1 * (1 - math.exp(-T_END)), rel=1e-6)  # trapezoid, O(dt²)
    rmse = math.sqrt(0.005 * (1 - math.exp(-2 * T_END)) / T_END)
    assert m.e1_rmse == pytest.approx(rmse, rel=1e-6)
    assert m.e2_rmse == pytest.approx(rmse, rel=1e-6)
    t0 = STEADY_FROM  # the one steady window, 5 s
    rmse_after = math.sqrt(0.005 * (math.exp(-2 * t0) - math.exp(-2 * T_END)) / (T_END - t0))
    assert m.e1_rmse_after == pytest.approx(rmse_after, rel=1e-6)
    assert m.e1_max == pytest.approx(0.1)
    assert m.steady_amplitude == pytest.approx(0.1 * math.exp(-(T_END - 2.0)), rel=1e-12)
    # |e1| >= 0.01 until ln 10 = 2.3026 s: the last sample at or above it is the one before.
    assert m.settling_time == pytest.approx(math.floor(math.log(10.0) / DT) * DT, abs=1e-9)
    assert m.settled
    # The held square wave: |u| = U0 throughout, one jump of 2 U0 every half period.
    assert m.torque_rms == pytest.approx(U0, rel=1e-12)
    assert m.torque_energy == pytest.approx(U0**2 * T_END, rel=1e-12)
    assert m.torque_peak == U0
    n_jumps = int(T_END / (PERIOD / 2)) - 1  # at 0.5, 1.0, ..., 9.5 s
    assert m.torque_tv_rate == pytest.approx(n_jumps * 2 * U0 / T_END, rel=1e-12)
    assert m.saturation_fraction == 0.0
    assert compute_metrics(t, e1, e2, u, max_torque=U0).saturation_fraction == 1.0
    assert compute_metrics(t, e1, e2, u, max_torque=U0 / 0.9995).saturation_fraction == 1.0  # 0.999 · limit
    # no σ given: not applicable
    assert math.isnan(m.sigma_entry_time) and m.sigma_stays is None


def test_the_steady_window_is_the_one_of_the_evaluation():
    from baselines.benchmark import evaluation

    assert DEFAULT_TRANSIENT_TIME == STEADY_FROM == evaluation.STEADY_FROM == 5.0


def test_pure_functions_agree_with_the_dataclass(synthetic):
    t, e1, e2, u = synthetic
    m = compute_metrics(t, e1, e2, u, max_torque=4.0, threshold=0.05, steady_window=1.0, transient_time=3.0)
    assert m.settling_time == settling_time(t, e1, 0.05)
    assert m.steady_amplitude == steady_amplitude(t, e1, 1.0)
    assert m.e1_rmse_after == time_rms(t, e1, 3.0)
    assert m.e1_iae == iae(t, e1)
    assert m.torque_rms == pytest.approx(torque_rms(t, u), rel=1e-14)
    assert m.torque_tv_rate == total_variation_rate(t, u)


def test_settling_edge_cases():
    t = np.linspace(0.0, 1.0, 11)
    assert settling_time(t, np.full(11, 0.001)) == 0.0  # below throughout
    assert settling_time(t, np.full(11, 0.02)) == math.inf  # never below
    e = np.full(11, 0.001)
    e[-1] = 0.01  # >= threshold at the last sample
    assert settling_time(t, e) == math.inf
    e[-1], e[4] = 0.0, -0.5  # the sign does not matter
    assert settling_time(t, e) == pytest.approx(0.4)
    e[6] = math.nan  # a NaN is not "below"
    assert settling_time(t, e) == pytest.approx(0.6)


def test_sigma_entry_and_stay(synthetic):
    t, e1, e2, u = synthetic
    sigma = 5.0 * np.exp(-t)  # enters |σ| < 0.5 just after ln 10 s and stays
    m = compute_metrics(t, e1, e2, u, max_torque=4.0, sigma=sigma, epsilon=0.5)
    assert m.sigma_entry_time == pytest.approx(math.ceil(math.log(10.0) / DT) * DT, abs=1.5 * DT)
    assert m.sigma_entry_time > math.log(10.0)
    assert m.sigma_stays is True and m.sigma_inside_fraction == 1.0
    assert m.sigma_steady_amplitude == pytest.approx(5.0 * math.exp(-8.0), rel=1e-12)
    leaves = sigma.copy()
    leaves[t > 9.0] = 0.6  # leaves the layer for the last second
    m = compute_metrics(t, e1, e2, u, max_torque=4.0, sigma=leaves, epsilon=0.5)
    assert m.sigma_stays is False
    assert m.sigma_inside_fraction == pytest.approx((9.0 - m.sigma_entry_time) / (10.0 - m.sigma_entry_time), abs=1e-3)
    m = compute_metrics(t, e1, e2, u, max_torque=4.0, sigma=np.ones_like(t), epsilon=0.5)
    assert m.sigma_entry_time == math.inf and m.sigma_stays is False and m.sigma_inside_fraction == 0.0


def test_to_dict_is_json_safe():
    t = np.linspace(0.0, 1.0, 11)
    m = compute_metrics(t, np.full(11, 0.5), np.zeros(11), np.ones(10), max_torque=1.0)
    d = m.to_dict()
    assert d["settling_time"] is None and d["settled"] is False
    assert d["sigma_entry_time"] is None and d["sigma_stays"] is None
    assert d["saturation_fraction"] == 1.0
    assert set(d) == {f for f in EpisodeMetrics.__dataclass_fields__} | {"settled"}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"u": np.ones(11)}, r"shape \(n\+1,\)"),
        ({"t": np.zeros(11)}, r"strictly increasing"),
        ({"max_torque": 0.0}, r"max_torque"),
        ({"sigma": np.zeros(11)}, r"sigma and epsilon together"),
        ({"sigma": np.zeros(10), "epsilon": 0.5}, r"sigma must have shape"),
        ({"sigma": np.zeros(11), "epsilon": -1.0}, r"epsilon must be finite and > 0"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    args = {"t": np.linspace(0, 1, 11), "e1": np.zeros(11), "e2": np.zeros(11), "u": np.zeros(10), "max_torque": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        compute_metrics(args.pop("t"), args.pop("e1"), args.pop("e2"), args.pop("u"), **args)


# ---------------------------------------------------------------------------------------------
# The rollout through the env
# ---------------------------------------------------------------------------------------------


def test_rollout_records_the_episode():
    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation")
    ctrl = SlidingModeController.for_env(env)
    traj = rollout(env, ctrl, seed=0)
    assert traj.n_steps == 1000 and traj.t[-1] == pytest.approx(10.0)
    np.testing.assert_allclose(np.diff(traj.t), 0.01, rtol=1e-9)
    np.testing.assert_array_equal(traj.state[0], [0.3, 0.5, 0.3, 0.5])
    assert traj.dt == 0.01 and traj.max_torque == 100.0 and not traj.terminated and traj.termination is None
    # the recorded torque is the one the policy asked for, scaled by the env's max_torque
    obs, _ = env.reset(seed=0)
    assert traj.torque[0] == pytest.approx(100.0 * float(ctrl.predict(obs)[0][0]), rel=1e-12)
    # replaying the recorded torques open loop gives the recorded states and rewards
    env.reset(seed=0)
    for i in (0, 1, 2):
        _, reward, _, _, info = env.step(np.array([traj.torque[i] / 100.0], dtype=np.float32))
        np.testing.assert_array_equal(info["state"], traj.state[i + 1])
        assert reward == traj.reward[i]
    again = rollout(env, ctrl, seed=0)
    for name in ("t", "state", "reference", "torque", "reward"):
        np.testing.assert_array_equal(getattr(again, name), getattr(traj, name))
    m = episode_metrics(traj, **dict(zip(("sigma", "epsilon"), sliding_surface(ctrl, traj), strict=True)))
    assert m.sigma_stays is True
    manual = compute_metrics(traj.t, traj.e1, traj.e2, traj.torque, max_torque=100.0)
    assert manual.steady_amplitude == m.steady_amplitude and manual.torque_tv_rate == m.torque_tv_rate


class _FullTorque:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.ones(1, dtype=np.float32), None


def test_rollout_records_termination():
    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation")
    traj = rollout(env, _FullTorque(), seed=0)
    assert traj.terminated and type(traj.termination) is str  # a plain string, not the enum
    assert traj.termination == TerminationReason.RUNAWAY.value
    assert traj.t[-1] < 10.0
    m = episode_metrics(traj)
    assert m.terminated and m.saturation_fraction == 1.0 and not m.settled
    assert sliding_surface(_FullTorque(), traj) is None


def test_trajectory_validates_shapes():
    with pytest.raises(ValueError, match=r"Trajectory.state"):
        Trajectory(np.zeros(3), np.zeros((2, 4)), np.zeros((3, 5)), np.zeros(2), np.zeros(2), 0.01, 1.0)
