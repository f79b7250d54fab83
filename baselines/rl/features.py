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
10     ∫ e1 dt since the episode began         / 0.01 rad·s (0 without it, see below)
11     the previous action a⁻                  (already in [−1, 1])
=====  ======================================  ===============================

A :class:`FeatureSet` can leave the integral out (``integral: false`` in a hyperparameter
file's ``features`` block): feature 10 is then 0. Every agent keeps the same 12-entry layout.

Every entry is clipped to ±:data:`CLIP`. e3 and e4 are the error coordinates of the sliding
mode controller (:mod:`baselines.controllers.smc`), computed with the *nominal* model, as the SMC
computes them; under parameter mismatch the features are as wrong as the SMC's model.

How an action becomes torque is the :class:`ActionMap`. With ``direct`` (the default) the
agent commands the torque itself, ``u = max_torque · a``. With ``feedforward`` it commands
a correction to the nominal model's flatness feedforward, ``u = u_ff + residual_torque · c(a)``,
where u_ff is the torque that holds the model on the reference
(:func:`flexjoint_gym.model.flat_inverse`, the feedforward of the LQR baseline): the
model supplies what the reference needs, and the agent learns the feedback. The curve
``c(a) = (1 − expo) a + expo a³`` (``expo`` as on a radio-control transmitter) gives fine
resolution near zero correction, where the steady state lives, and the full range for the
transient. Either way the env clips u at its torque limit.

The integral and the previous action are the policy's memory. They are carried as the
``state`` of stable-baselines3's ``predict(obs, state, episode_start)`` by
:class:`~baselines.rl.agents.AgentPolicy`, and kept per copy by :class:`FeatureVecEnv`
during training, with one update rule, :func:`advance`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces

from flexjoint_gym import observation as obs_layout
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.model import error_coordinates, flat_inverse
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.validation import check_real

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


@dataclass(frozen=True)
class FeatureSet:
    """Which of the optional features an agent sees.

    Args:
        integral: feature 10 carries ∫e1 dt; if False it is 0. The nominal plant under the
            feedforward design has no constant load for an integral to remove, and PPO never
            learned a useful gain on it (|w| < 0.01 of either sign over runs): a small positive
            one is a slow unstable mode, whose offset reached 6 mrad by the end of an episode.
    """

    integral: bool = True

    def __post_init__(self):
        if not isinstance(self.integral, bool):
            raise ValueError(f"FeatureSet.integral must be true or false, got {self.integral!r}")

    @classmethod
    def from_config(cls, raw: dict[str, Any] | None) -> FeatureSet:
        """From the ``features`` block of a hyperparameter file or manifest (absent: all features)."""
        return cls(**(raw or {}))

    def to_config(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class ActionDesign(ChoiceEnum):
    """What the agent's action ``a ∈ [-1, 1]`` commands."""

    DIRECT = "direct"  # u = max_torque · a
    FEEDFORWARD = "feedforward"  # u = u_ff(reference) + residual_torque · c(a)


@dataclass(frozen=True)
class ActionMap:
    """How an agent's action becomes the env's torque.

    Args:
        design: :class:`ActionDesign` (or its value).
        residual_torque: the torque [N·m] of a full action under ``feedforward``; ignored
            under ``direct``, where a full action is the torque scale the agent was trained at.
        expo: the cubic share of the correction curve ``c(a) = (1 − expo) a + expo a³``,
            in [0, 1): 0 is linear; near 1, small actions command very small torques.
        smoothing: a first-order low-pass on the correction under ``feedforward``, in [0, 1):
            the commanded correction is ``smoothing · c(a⁻) + (1 − smoothing) · c(a)``, a⁻ the
            previous applied action (0 at an episode's start). 0 is no filter.
        change_weight: training only: :class:`FeatureVecEnv` subtracts
            ``change_weight · (a − a⁻)²`` from each reward, a penalty on the change of what the
            agent commands. (The env's own ``action_change`` term sees the whole torque, whose
            feedforward part the agent cannot and should not smooth.)
    """

    design: ActionDesign = ActionDesign.DIRECT
    residual_torque: float = 20.0
    expo: float = 0.0
    smoothing: float = 0.0
    change_weight: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "design", ActionDesign.coerce(self.design))
        bounds = {
            "residual_torque": {"low": 0.0, "strict": True},
            "expo": {"low": 0.0, "high": 1.0},
            "smoothing": {"low": 0.0, "high": 1.0},
            "change_weight": {"low": 0.0},
        }
        for name, kwargs in bounds.items():
            object.__setattr__(self, name, check_real("ActionMap", name, getattr(self, name), **kwargs))

    @classmethod
    def from_config(cls, raw: dict[str, Any] | None) -> ActionMap:
        """From the ``action`` block of a hyperparameter file or manifest (absent: direct)."""
        return cls(**(raw or {}))

    def to_config(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "design": self.design.value}

    def torque(
        self, action: np.ndarray, obs: np.ndarray, coeffs: tuple, max_torque: float, prev: np.ndarray | None = None
    ) -> np.ndarray:
        """The ``(N,)`` torque [N·m] that actions ``(N, 1)`` command in raw observations ``(N, 9)``.

        ``max_torque`` is the torque scale the agent was trained with; ``prev`` the previous
        applied actions (the memory's ``prev_action``), which ``smoothing`` needs.
        """
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
        if self.design is ActionDesign.DIRECT:
            return max_torque * a
        c = self._curve(a)
        if self.smoothing:
            before = self._curve(np.zeros_like(c) if prev is None else np.asarray(prev, dtype=np.float64).reshape(-1))
            c = self.smoothing * before + (1.0 - self.smoothing) * c
        return self.feedforward(obs, coeffs) + self.residual_torque * c

    def _curve(self, a: np.ndarray) -> np.ndarray:
        return (1.0 - self.expo) * a + self.expo * a**3 if self.expo else a

    def env_action(
        self,
        action: np.ndarray,
        obs: np.ndarray,
        coeffs: tuple,
        max_torque: float,
        env_max_torque: float,
        prev: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The env's normalized ``(N, 1)`` float32 action for actions in raw observations, and the
        applied action (:meth:`applied`, for the memory) once the env's limit ``env_max_torque`` clips u."""
        u = np.clip(self.torque(action, obs, coeffs, max_torque, prev), -env_max_torque, env_max_torque)
        return (u / env_max_torque).astype(np.float32).reshape(-1, 1), self.applied(u, obs, coeffs, max_torque)

    def applied(self, torque: np.ndarray, obs: np.ndarray, coeffs: tuple, max_torque: float) -> np.ndarray:
        """The action that commands ``torque``: the inverse of :meth:`torque`, clipped to [-1, 1]."""
        if self.design is ActionDesign.DIRECT:
            return np.clip(torque / max_torque, -1.0, 1.0)
        c = np.clip((torque - self.feedforward(obs, coeffs)) / self.residual_torque, -1.0, 1.0)
        if not self.expo:
            return c
        # the one real root of expo a³ + (1 − expo) a − c = 0 (Cardano; the cubic is increasing)
        p, q = (1.0 - self.expo) / self.expo, -c / self.expo
        root = np.sqrt(q * q / 4.0 + p**3 / 27.0)
        return np.clip(np.cbrt(-q / 2.0 + root) + np.cbrt(-q / 2.0 - root), -1.0, 1.0)

    @staticmethod
    def feedforward(obs: np.ndarray, coeffs: tuple) -> np.ndarray:
        """The nominal model's flatness torque u_ff [N·m] along the reference in ``obs``."""
        _, ref = obs_layout.split(np.asarray(obs, dtype=np.float64).reshape(-1, obs_layout.SIZE))
        return flat_inverse(*(ref[:, i] for i in range(5)), coeffs, np.sin, np.cos)[2]


def space() -> spaces.Box:
    """The feature observation space."""
    return spaces.Box(-CLIP, CLIP, (N_FEATURES,), np.float32)


def features(obs: np.ndarray, memory: Memory, coeffs: tuple, feature_set: FeatureSet | None = None) -> np.ndarray:
    """The ``(N, 12)`` float32 features of raw observations ``obs`` ``(N, 9)``.

    Args:
        obs: environment observations (layout in :mod:`flexjoint_gym.observation`).
        memory: the integral and previous action of each copy.
        coeffs: the nominal model's :meth:`FlexibleJointParams.coefficients`.
        feature_set: the optional features (:class:`FeatureSet`; all of them if omitted).
    """
    x, ref = obs_layout.split(np.asarray(obs, dtype=np.float64).reshape(-1, obs_layout.SIZE))
    cols = [x[:, i] for i in range(4)] + [ref[:, i] for i in range(5)]
    e = np.stack(error_coordinates(*cols, coeffs, np.sin, np.cos)[:4], axis=1)
    out = np.empty((x.shape[0], N_FEATURES))
    out[:, 0:4] = e / ERROR_SCALES
    out[:, 4] = np.tanh(e[:, 0] / FINE_SCALE)
    out[:, 5:10] = ref / REFERENCE_SCALES
    out[:, 10] = memory.integral / INTEGRAL_SCALE if feature_set is None or feature_set.integral else 0.0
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
        action_map: how the agent's actions become the env's torque (:class:`ActionMap`;
            direct if omitted).
        feature_set: the optional features (:class:`FeatureSet`; all of them if omitted).
    """

    def __init__(
        self,
        venv: Any,
        params: FlexibleJointParams | None = None,
        dt: float | None = None,
        action_map: ActionMap | None = None,
        feature_set: FeatureSet | None = None,
    ):
        super().__init__(venv, observation_space=space())
        self.coeffs = (params or venv.get_attr("params")[0]).coefficients()
        self.dt = float(dt if dt is not None else venv.get_attr("dt")[0])
        self.action_map = action_map or ActionMap()
        self.feature_set = feature_set or FeatureSet()
        self.max_torque = float(venv.get_attr("max_torque")[0])
        self.memory = Memory.zeros(self.num_envs)
        self._actions = np.zeros(self.num_envs)
        self._obs = np.zeros((self.num_envs, obs_layout.SIZE))

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._obs = obs
        self.memory = Memory.zeros(self.num_envs)
        return features(obs, self.memory, self.coeffs, self.feature_set)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        if self.action_map.design is ActionDesign.DIRECT:
            self.venv.step_async(actions)
            return
        env_actions, self._actions = self.action_map.env_action(
            actions, self._obs, self.coeffs, self.max_torque, self.max_torque, prev=self.memory.prev_action
        )
        self.venv.step_async(env_actions)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        after = obs.copy()
        for i in np.flatnonzero(dones):
            after[i] = infos[i]["terminal_observation"]
        finished = advance(self.memory, after, self._actions, self.dt)
        if self.action_map.change_weight:
            change = finished.prev_action - self.memory.prev_action
            rewards = rewards - (self.action_map.change_weight * change * change).astype(rewards.dtype)
        for i in np.flatnonzero(dones):
            one = Memory(finished.integral[i : i + 1], finished.prev_action[i : i + 1])
            infos[i]["terminal_observation"] = features(after[i], one, self.coeffs, self.feature_set)[0]
        self.memory = reset_where(finished, dones)
        self._obs = obs
        return features(obs, self.memory, self.coeffs, self.feature_set), rewards, dones, infos


try:  # the odd policy needs torch and stable-baselines3 (the "rl" extra)
    from stable_baselines3.common.policies import ActorCriticPolicy
    from torch import nn
except ImportError:  # pragma: no cover
    ActorCriticPolicy = object  # type: ignore[assignment,misc]

#: activations f with f(−x) = −f(x), under which an MLP without biases is odd
ODD_ACTIVATIONS = ("Tanh", "Softsign", "Hardtanh", "Identity")


class OddMlpPolicy(ActorCriticPolicy):
    """PPO's ``MlpPolicy`` whose actor is an odd function of the features: μ(−f) = −μ(f).

    The plant and the task are symmetric under the mirror x → −x about the hanging
    position: gravity's sin x1 is odd, the distributions of references, disturbances and
    initial states are symmetric, and every feature above is odd. The best policy is then
    odd too. An MLP's biases break the symmetry, and what they learn is a constant torque
    that the feedback must balance with a constant error: with a linear actor, an offset of
    0.3–1 mrad, the larger part of its steady error. This actor's biases are fixed at zero and
    its activation must be odd (``tanh``, PPO's default); the critic is PPO's own. In YAML:
    ``policy: OddMlpPolicy``.
    """

    def _build(self, lr_schedule) -> None:
        if self.activation_fn.__name__ not in ODD_ACTIVATIONS:
            raise ValueError(
                f"OddMlpPolicy needs an odd activation_fn (one of {ODD_ACTIVATIONS}), got {self.activation_fn.__name__}"
            )
        super()._build(lr_schedule)
        for module in [*self.mlp_extractor.policy_net.modules(), self.action_net]:
            if isinstance(module, nn.Linear) and module.bias is not None:
                nn.init.zeros_(module.bias)
                module.bias.requires_grad_(False)  # no gradient: the optimizer leaves it at 0
