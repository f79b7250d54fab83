"""The observation an RL agent sees: scaled tracking-error features, with memory.

The environment's observation is the raw state and reference in SI units, whose entries
span six orders of magnitude (xd'''' reaches 1.6e3 rad/s⁴ at 1 Hz). A learned policy does
better on fixed, physically scaled features than on running normalization (whose spread
grows early in training until small errors vanish). The features are:

=====  ======================================  ===============================
index  feature                                 scale
=====  ======================================  ===============================
0      e1 = x1 − xd                            / 0.02 rad
1      e2 = x2 − xd' (= e1')                   / 0.2 rad/s
2      e3 = f1(x) − xd'' (= e1'')              / 2 rad/s²
3      e4 = ḟ1(x) − xd''' (= e1''')            / 20 rad/s³
4      tanh(e1 / 2 mrad)                       fine resolution near zero error
5-9    xd, xd', xd'', xd''', xd''''            / (2π · 1 Hz)^k, k = 0..4
10     ∫ e1 dt since the episode began         / 0.01 rad·s
11     the previous action a⁻                  (already in [−1, 1])
=====  ======================================  ===============================

Every entry is clipped to ±:data:`CLIP`. e3 and e4 are the error coordinates of the sliding
mode controller (:mod:`baselines.smc`), computed with the *nominal* model, as the SMC
computes them; under parameter mismatch the features are as wrong as the SMC's model.

The integral and the previous action are the policy's memory. They are carried as the
``state`` of stable-baselines3's ``predict(obs, state, episode_start)`` by
:class:`~baselines.agents.AgentPolicy`, and kept per copy by :class:`FeatureVecEnv`
during training, with one update rule, :func:`advance`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces

from baselines.smc import _error_coordinates
from flexjoint_gym import observation as obs_layout
from flexjoint_gym.params import FlexibleJointParams

N_FEATURES = 12
CLIP = 20.0
ERROR_SCALES = np.array([0.02, 0.2, 2.0, 20.0])
FINE_SCALE = 0.002
REFERENCE_SCALES = (2.0 * math.pi) ** np.arange(5)
INTEGRAL_SCALE = 0.01


class Memory(NamedTuple):
    """What the features remember, per copy: ∫e1 dt [rad·s] and the previous action."""

    integral: np.ndarray
    prev_action: np.ndarray

    @classmethod
    def zeros(cls, n: int) -> Memory:
        return cls(np.zeros(n), np.zeros(n))


def space() -> spaces.Box:
    """The feature observation space."""
    return spaces.Box(-CLIP, CLIP, (N_FEATURES,), np.float32)


def features(obs: np.ndarray, memory: Memory, coeffs: tuple) -> np.ndarray:
    """The ``(N, 12)`` float32 features of raw observations ``obs`` ``(N, 9)``.

    Args:
        obs: environment observations (layout in :mod:`flexjoint_gym.observation`).
        memory: the integral and previous action of each copy.
        coeffs: the nominal model's :meth:`FlexibleJointParams.coefficients`.
    """
    x, ref = obs_layout.split(np.asarray(obs, dtype=np.float64).reshape(-1, obs_layout.SIZE))
    cols = [x[:, i] for i in range(4)] + [ref[:, i] for i in range(5)]
    e = np.stack(_error_coordinates(*cols, coeffs, np.sin, np.cos)[:4], axis=1)
    out = np.empty((x.shape[0], N_FEATURES))
    out[:, 0:4] = e / ERROR_SCALES
    out[:, 4] = np.tanh(e[:, 0] / FINE_SCALE)
    out[:, 5:10] = ref / REFERENCE_SCALES
    out[:, 10] = memory.integral / INTEGRAL_SCALE
    out[:, 11] = memory.prev_action
    return np.clip(out, -CLIP, CLIP).astype(np.float32)


def advance(memory: Memory, obs_after: np.ndarray, action: np.ndarray, dt: float) -> Memory:
    """The memory after a step: ∫e1 dt gains e1 (at the step's end) · dt; a⁻ becomes the clipped action."""
    obs_after = np.asarray(obs_after, dtype=np.float64).reshape(-1, obs_layout.SIZE)
    e1 = obs_after[:, 0] - obs_after[:, 4]
    a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
    return Memory(memory.integral + e1 * dt, a)


def reset_where(memory: Memory, done: np.ndarray) -> Memory:
    """Zero the memory of the copies that start a new episode."""
    keep = ~np.asarray(done, dtype=bool)
    return Memory(memory.integral * keep, memory.prev_action * keep)


try:  # the training wrapper needs stable-baselines3 (the "rl" extra)
    from stable_baselines3.common.vec_env import VecEnvWrapper
except ImportError:  # pragma: no cover
    VecEnvWrapper = object  # type: ignore[assignment,misc]


class FeatureVecEnv(VecEnvWrapper):
    """An SB3 ``VecEnvWrapper`` that turns raw observations into :func:`features`.

    Args:
        venv: an SB3 VecEnv of ``FlexibleJoint-v0`` (e.g. :class:`flexjoint_gym.sb3.SB3VecEnv`).
        params: the nominal model (``venv.get_attr("params")[0]`` if omitted).
        dt: the control period [s] (``venv.get_attr("dt")[0]`` if omitted).
    """

    def __init__(self, venv: Any, params: FlexibleJointParams | None = None, dt: float | None = None):
        super().__init__(venv, observation_space=space())
        self.coeffs = (params or venv.get_attr("params")[0]).coefficients()
        self.dt = float(dt if dt is not None else venv.get_attr("dt")[0])
        self.memory = Memory.zeros(self.num_envs)
        self._actions = np.zeros(self.num_envs)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.memory = Memory.zeros(self.num_envs)
        return features(obs, self.memory, self.coeffs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        self.venv.step_async(actions)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        after = obs.copy()
        for i in np.flatnonzero(dones):
            after[i] = infos[i]["terminal_observation"]
        finished = advance(self.memory, after, self._actions, self.dt)
        for i in np.flatnonzero(dones):
            one = Memory(finished.integral[i : i + 1], finished.prev_action[i : i + 1])
            infos[i]["terminal_observation"] = features(after[i], one, self.coeffs)[0]
        self.memory = reset_where(finished, dones)
        return features(obs, self.memory, self.coeffs), rewards, dones, infos
