"""The agent's observation and action designs as a Gymnasium wrapper, for any trainer.

:class:`FeatureWrapper` wraps one ``FlexibleJoint-v0`` env: the agent sees the 12 scaled
features of :mod:`baselines.rl.features` (with the memory ∫e1 dt and the previous action), and
its action goes through the :class:`~baselines.rl.actions.ActionMap`. It runs the same numpy
functions as the batched :class:`~baselines.rl.vec_env.FeatureVecEnv` that ``flexjoint train``
uses (one :class:`~baselines.rl.features.FeatureTracker`), so rl-zoo3, CleanRL or a
hand-written loop train on exactly the same designs::

    env = FeatureWrapper(gym.make("FlexibleJoint-v0"), action={"design": "feedforward"})
    env = FeatureWrapper(gym.make("FlexibleJoint-v0"), action={"design": "smc-residual"})  # a = 0: the tuned SMC

In an rl-zoo3 hyperparameter file (``baselines/hyperparams/*.yml``)::

    env_wrapper:
      - baselines.rl.wrappers.FeatureWrapper:
          action: {design: feedforward, residual_torque: 20.0, change_weight: 1.0}
          features: {integral: true}

:class:`ControlPeriods`, listed before it, runs each episode at one of several control periods
(domain randomization of dt; ``flexjoint train`` splits its copies among the periods instead)::

    env_wrapper:
      - baselines.rl.wrappers.ControlPeriods: {periods: [0.01, 0.02]}
      - baselines.rl.wrappers.FeatureWrapper: {action: {design: smc-residual}}

Needs numpy and Gymnasium only.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from baselines.rl.actions import ActionMap
from baselines.rl.features import FeatureSet, FeatureTracker, TorqueLimits, space
from baselines.rl.hyperparams import RunError, check_periods
from flexjoint_gym.params import FlexibleJointParams

__all__ = ["ControlPeriods", "FeatureWrapper"]


class ControlPeriods(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Each episode at one of ``periods``, drawn uniformly at reset: the control period randomized.

    Args:
        env: a ``FlexibleJoint-v0`` env (possibly wrapped, e.g. in a ``Monitor``).
        periods: two or more distinct control periods [s], e.g. ``[0.01, 0.02]``.

    An episode at the env's own period runs in ``env``; one at another period runs in a twin
    ``FlexibleJointEnv`` of the same scenario at that period (which outer wrappers see, but
    wrappers inside ``env``, such as a ``Monitor``, do not). ``unwrapped`` is the env of the
    current episode, so ``unwrapped.dt`` is its period. ``reset(seed=s)`` seeds the draw too.
    """

    def __init__(self, env: gym.Env, periods: Any):
        gym.utils.RecordConstructorArgs.__init__(self, periods=periods)
        gym.Wrapper.__init__(self, env)
        try:
            self.periods = check_periods(periods)
        except RunError as err:
            raise ValueError(str(err)) from None
        from flexjoint_gym.env import FlexibleJointEnv

        base = env.unwrapped
        self._envs = [
            env if p == base.dt else FlexibleJointEnv(scenario=base.scenario.with_overrides(dt=p)) for p in self.periods
        ]
        self._draws: np.random.Generator | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None or self._draws is None:
            self._draws = np.random.default_rng(seed)
        self.env = self._envs[int(self._draws.integers(len(self._envs)))]
        return self.env.reset(seed=seed, options=options)

    def close(self):
        for env in self._envs:
            env.close()


class FeatureWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Features in, actions through the action map, for a single ``FlexibleJoint-v0`` env.

    Args:
        env: a ``FlexibleJoint-v0`` env (possibly wrapped, e.g. in a ``Monitor``).
        action: the :class:`ActionMap`, or its keywords (direct if omitted).
        features: the :class:`FeatureSet`, or its keywords (all features if omitted).
        params: the nominal model the features and the feedforward use (the env's own
            nominal parameters if omitted, as the controllers use them).
        torque_limits: a per-episode actuator limit in training (:class:`TorqueLimits`, or its
            keywords; the env's own limit if omitted), its draws seeded by ``reset(seed=...)``.

    The reward is the env's less the action map's penalties (:meth:`ActionMap.penalized`). ``tracker`` holds the memory
    and the settings (``params``, ``dt``, ``max_torque``, ``action_map``, ``feature_set``),
    which evaluation callbacks read to act as the trained agent.
    """

    def __init__(
        self,
        env: gym.Env,
        action: dict[str, Any] | ActionMap | None = None,
        features: dict[str, Any] | FeatureSet | None = None,
        params: FlexibleJointParams | None = None,
        torque_limits: dict[str, Any] | TorqueLimits | None = None,
    ):
        gym.utils.RecordConstructorArgs.__init__(
            self, action=action, features=features, params=params, torque_limits=torque_limits
        )
        gym.Wrapper.__init__(self, env)
        inner = env.unwrapped
        self.tracker = FeatureTracker(
            1,
            params or inner.params,
            inner.dt,
            inner.max_torque,
            action_map=ActionMap.from_config(action),
            feature_set=FeatureSet.from_config(features),
            torque_limits=TorqueLimits.from_config(torque_limits),
        )
        self.observation_space = space()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self.tracker.seed([seed])
        self.tracker.dt = float(self.env.unwrapped.dt)  # the episode's period (ControlPeriods may change it)
        return self.tracker.reset(obs)[0], info

    def step(self, action: np.ndarray):
        env_action = self.tracker.act(np.asarray(action).reshape(1, -1))
        obs, reward, terminated, truncated, info = self.env.step(np.asarray(env_action).reshape(-1))
        rewards, finished, finished_plant = self.tracker.observe(
            obs, np.array([reward], dtype=np.float64), np.array([terminated or truncated])
        )
        return self.tracker.features(obs, finished, finished_plant)[0], float(rewards[0]), terminated, truncated, info
