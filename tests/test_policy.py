"""Tests of baselines.controllers.policy: the predict contract around a control law."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import flexjoint_gym  # noqa: F401
from baselines.controllers.policy import DEFAULT_MAX_TORQUE, ObservationPolicy, check_max_torque, check_params
from flexjoint_gym.params import FlexibleJointParams


class Linear(ObservationPolicy):
    """u = g · (xd - x1): a law whose torque is known in closed form."""

    def __init__(self, gain: float = 10.0, params: FlexibleJointParams | None = None, max_torque: float = 50.0):
        super().__init__(max_torque)
        self.gain = gain
        self.params = params

    def control(self, x, reference):
        return self.gain * (np.asarray(reference)[..., 0] - np.asarray(x)[..., 0])


def test_predict_one_observation_is_the_clipped_normalized_torque():
    policy = Linear()
    for x1, expected in ((0.0, 0.2), (-10.0, 1.0), (10.0, -1.0), (1.0, 0.0)):
        obs = np.array([x1, 0, 0, 0, 1.0, 0, 0, 0, 0], np.float32)
        action, state = policy.predict(obs)
        assert state is None and action.dtype == np.float32 and action.shape == (1,)
        assert action[0] == np.float32(expected)
    nan = np.array([math.nan] + [0.0] * 8)
    assert math.isnan(policy.predict(nan)[0][0])  # NaN propagates, as in np.clip


def test_predict_a_batch_equals_one_at_a_time():
    policy = Linear(gain=37.0)
    obs = np.random.default_rng(0).uniform(-2.0, 2.0, (64, 9)).astype(np.float32)
    actions, _ = policy.predict(obs, state=None, episode_start=np.ones(64, bool), deterministic=False)
    assert actions.shape == (64, 1) and actions.dtype == np.float32
    np.testing.assert_array_equal(actions[:, 0], [policy.predict(o)[0][0] for o in obs])
    np.testing.assert_allclose(actions[:, 0], np.clip(37.0 * (obs[:, 4] - obs[:, 0]) / 50.0, -1, 1), rtol=1e-6)


def test_control_values_defaults_to_control():
    policy = Linear()
    values = [0.25, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    assert policy.control_values(values) == 7.5
    batch = Linear(params=None)
    batch.control = lambda x, reference: np.zeros(3)  # a law for a batch of 3 plants
    with pytest.raises(ValueError, match=r"acts on a batch of 3 plants; predict needs \(N, 9\) observations"):
        batch.predict(np.zeros(9))


def test_bad_observations_raise():
    with pytest.raises(ValueError, match=r"^Linear.predict: observation must have 9 entries, got shape \(8,\)$"):
        Linear().predict(np.zeros(8))
    with pytest.raises(ValueError, match=r"^observation.split: obs must have 9 entries on its last axis"):
        Linear().predict(np.zeros((2, 8)))


def test_for_env_reads_the_params_and_the_torque_scale_once():
    env = gym.make("FlexibleJoint-v0", max_torque=30.0, params=FlexibleJointParams(k=80.0))

    class WithParams(Linear):
        def __init__(self, params, max_torque, gain=1.0):
            super().__init__(gain, params, max_torque)

    policy = WithParams.for_env(env, gain=3.0)
    assert policy.max_torque == 30.0 and policy.params.k == 80.0 and policy.gain == 3.0
    for reserved in ("params", "max_torque"):
        with pytest.raises(TypeError, match=f"^WithParams.for_env reads '{reserved}' from the env; do not pass it$"):
            WithParams.for_env(env, **{reserved: 1.0})


def test_the_checks():
    assert DEFAULT_MAX_TORQUE == 100.0
    assert check_max_torque(5) == 5.0
    with pytest.raises(ValueError, match=r"^ObservationPolicy.max_torque must be > 0.0 and finite, got 0$"):
        check_max_torque(0)
    with pytest.raises(ValueError, match=r"^Linear.max_torque must be > 0.0 and finite, got inf$"):
        Linear(max_torque=math.inf)
    p = FlexibleJointParams()
    assert check_params(p) is p
    with pytest.raises(TypeError, match=r"^Mine.params must be a FlexibleJointParams, got dict"):
        check_params({"k": 1.0}, "Mine")
