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
computes them; under parameter mismatch the features are as wrong as the SMC's model. Under the
``adaptive-smc-residual`` design a :class:`FeatureSet` can compute them on the model identified
online instead (``identified: true``), the model the base torque already runs on.

How an action becomes torque is :class:`baselines.rl.actions.ActionMap`.

The integral and the previous action are the policy's memory. They are carried as the
``state`` of stable-baselines3's ``predict(obs, state, episode_start)`` by
:class:`~baselines.rl.agents.AgentPolicy`, and kept per copy during training by
:class:`FeatureTracker`, with one update rule, :func:`advance`. The tracker is what both
training wrappers share: the Gymnasium one (:class:`baselines.rl.wrappers.FeatureWrapper`, for
rl-zoo3, CleanRL or any trainer) and the batched SB3 one
(:class:`baselines.rl.vec_env.FeatureVecEnv`, for ``flexjoint train``).

This module needs numpy only: it imports neither torch nor stable-baselines3.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces

from baselines.rl.actions import ActionMap
from flexjoint_gym import observation as obs_layout
from flexjoint_gym.model import error_coordinates
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.validation import check_real

N_FEATURES = 12
CLIP = 20.0
ERROR_SCALES = np.array([0.02, 0.2, 2.0, 20.0])
FINE_SCALE = 0.002
REFERENCE_SCALES = (2.0 * math.pi) ** np.arange(5)
INTEGRAL_SCALE = 0.01
_LIMIT_STREAM = 0x70F9  # the torque-limit draws' own stream, apart from any other use of a copy's seed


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
        reference: features 5–9 carry the reference xd … xd⁗; if False they are 0, so that the
            policy acts on the errors (and their integral) alone. Under ``smc-residual`` the SMC
            already holds the reference's feedforward, and a linear residual that reads the
            reference adds a torque that never vanishes in the steady state, which the SMC then
            rejects as a disturbance.
        identified: features 2–3 (e3, e4) are computed on the model identified online
            (:class:`~baselines.controllers.identification.CoefficientEstimator`) rather than on the
            nominal one. Only under the ``adaptive-smc-residual`` design, which identifies the plant.
            Under mismatch the nominal model's e3 = f1(x) − xd'' is biased: in the steady state of
            a plant with another gravity or stiffness it reads an acceleration error the link does
            not have, and a residual that acts on it pushes the link off the reference.
    """

    integral: bool = True
    reference: bool = True
    identified: bool = False

    def __post_init__(self):
        for name in ("integral", "reference", "identified"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"FeatureSet.{name} must be true or false, got {getattr(self, name)!r}")

    @classmethod
    def from_config(cls, raw: dict[str, Any] | FeatureSet | None) -> FeatureSet:
        """From the ``features`` keywords of a hyperparameter file or manifest (absent: all features)."""
        if isinstance(raw, FeatureSet):
            return raw
        if raw is not None and not isinstance(raw, dict):
            raise ValueError(f"FeatureSet: the feature settings must be a mapping, got {raw!r}")
        return cls(**(raw or {}))

    def to_config(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        if not self.identified:  # the settings of every agent trained before the option, as they were written
            del out["identified"]
        return out

    def check(self, action_map: ActionMap) -> None:
        """Raise if these features cannot go with ``action_map`` (``identified`` needs its identification)."""
        if self.identified and not action_map.adaptive:
            raise ValueError(
                "FeatureSet.identified needs the adaptive-smc-residual action design, which identifies the "
                f"plant; got design {action_map.design.value!r}"
            )

    def coefficients(self, nominal: tuple, estimator: Any, plant: Any) -> tuple:
        """The model the error features are computed on: ``plant``'s estimate if ``identified``, else ``nominal``."""
        return estimator.coefficients(plant) if self.identified else nominal


@dataclass(frozen=True)
class TorqueLimits:
    """Per-episode randomization of the actuator's torque limit in training (``torque_limits`` in a
    hyperparameter file's ``FeatureWrapper`` block).

    Args:
        share: the probability that an episode runs at a reduced limit, in [0, 1]; the other
            episodes run at the env's ``max_torque``. 0 (the default) is the env's limit always,
            bit for bit the training without this option.
        low, high: the reduced limit [N·m] is drawn uniformly in [low, high] (capped at the env's
            ``max_torque``), 0 < low <= high.

    The torque the action map commands is clipped at the episode's limit before the env sees
    it, as an actuator with that limit would clip it (the benchmark's ``torque-40Nm`` is one
    such episode at 40 N·m). The agent is not told the limit: it sees only the applied action
    among its features (feature 11). Each copy draws from its own generator, seeded with the
    copy's env seed, so that the batched and the single-env wrappers draw the same limits.
    """

    share: float = 0.0
    low: float = 40.0
    high: float = 40.0

    def __post_init__(self):
        owner = type(self).__name__
        object.__setattr__(self, "share", check_real(owner, "share", self.share, low=0.0, high=1.0, high_strict=False))
        object.__setattr__(self, "low", check_real(owner, "low", self.low, low=0.0, strict=True))
        object.__setattr__(self, "high", check_real(owner, "high", self.high, low=self.low))

    @classmethod
    def from_config(cls, raw: dict[str, Any] | TorqueLimits | None) -> TorqueLimits | None:
        """From the ``torque_limits`` keywords of a hyperparameter file (absent: None, the env's limit)."""
        if raw is None or isinstance(raw, TorqueLimits):
            return raw
        if not isinstance(raw, dict):
            raise ValueError(f"TorqueLimits: the torque_limits settings must be a mapping, got {raw!r}")
        unknown = sorted(set(raw) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise ValueError(f"TorqueLimits takes the keywords share, low and high, got {unknown}")
        return cls(**raw)

    def draw(self, rng: np.random.Generator, max_torque: float) -> float:
        """One episode's limit [N·m]: a reduced one with probability ``share``, else ``max_torque``.
        Two numbers are drawn either way, so that a copy's later draws do not depend on this one's."""
        reduced, value = rng.random() < self.share, rng.uniform(self.low, self.high)
        return min(value, max_torque) if reduced else max_torque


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
    out[:, 5:10] = ref / REFERENCE_SCALES if feature_set is None or feature_set.reference else 0.0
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


class FeatureTracker:
    """The features and memory of ``n`` copies of the env through training, one step at a time.

    The one bookkeeping of both training wrappers: :meth:`reset` at the start, then per step
    :meth:`act` (the agent's actions → the env's actions, through the :class:`ActionMap`) and
    :meth:`observe` (the memory after the step; the reward less the action map's penalties).

    Args:
        n: number of copies.
        params: the nominal model (for the error coordinates, the feedforward and the SMC of the action map).
        dt: the control period [s] (for ∫e1 dt), or one per copy (an ``(n,)`` array) when the
            copies run at different periods.
        max_torque: the env's torque limit [N·m], which is also the agent's torque scale.
        action_map: how actions become torque (direct if omitted).
        feature_set: the optional features (all of them if omitted).
        torque_limits: a per-episode actuator limit (:class:`TorqueLimits`; the env's own if omitted).
            :meth:`seed` seeds its draws; :attr:`limit` holds each copy's current limit [N·m].

    Under the ``adaptive-smc-residual`` design the tracker also identifies each copy's plant
    (:attr:`plant`, a :class:`~baselines.controllers.identification.CoefficientEstimate`): the
    estimate takes in each step's end state in :meth:`observe`, the base torque of :meth:`act`
    runs on it, and it is back at the prior when an episode ends. The features are those of the
    nominal model, or of the estimate with :attr:`FeatureSet.identified`.
    """

    def __init__(
        self,
        n: int,
        params: FlexibleJointParams,
        dt: float,
        max_torque: float,
        action_map: ActionMap | None = None,
        feature_set: FeatureSet | None = None,
        torque_limits: TorqueLimits | None = None,
    ):
        self.params = params
        self.coeffs = params.coefficients()
        self.dt = float(dt) if np.ndim(dt) == 0 else np.asarray(dt, dtype=np.float64).reshape(n)
        self.max_torque = float(max_torque)
        self.action_map = action_map or ActionMap()
        self.feature_set = feature_set or FeatureSet()
        self.feature_set.check(self.action_map)
        self.memory = Memory.zeros(n)
        self._applied = np.zeros(n)
        self._obs = np.zeros((n, obs_layout.SIZE))
        self.plant = None if self.estimator is None else self.estimator.initial(n)
        self.torque_limits = TorqueLimits.from_config(torque_limits)
        self.limit = np.full(n, self.max_torque)
        self.seed(range(n))

    def seed(self, seeds) -> None:
        """Seed each copy's draws of :class:`TorqueLimits` with its env seed (one per copy)."""
        seeds = [int(s) for s in seeds]
        if len(seeds) != len(self.limit):
            raise ValueError(f"FeatureTracker.seed needs one seed per copy ({len(self.limit)}), got {len(seeds)}")
        self._limit_rngs = [np.random.default_rng([_LIMIT_STREAM, s]) for s in seeds]
        self._drawn = np.zeros(len(seeds), dtype=bool)  # the next episode's limit is drawn already

    def _draw_limits(self, copies: np.ndarray) -> None:
        """Draw the next episode's limit of ``copies``: at an episode's end (:meth:`observe`, so that
        an autoreset starts at it), and at :meth:`reset` for the copies not drawn then."""
        if self.torque_limits is None:
            return
        for i in copies:
            self.limit[i] = self.torque_limits.draw(self._limit_rngs[i], self.max_torque)
        self._drawn[copies] = True

    @property
    def estimator(self):
        """The online identification at the current ``dt`` under ``adaptive-smc-residual``, else None."""
        return self.action_map.estimator(self.params, self.dt)

    def features(self, obs: np.ndarray, memory: Memory | None = None, plant=None) -> np.ndarray:
        """The ``(N, 12)`` features of raw observations under ``memory`` and ``plant`` (the current
        ones if omitted)."""
        coeffs = self.feature_set.coefficients(self.coeffs, self.estimator, self.plant if plant is None else plant)
        return features(obs, self.memory if memory is None else memory, coeffs, self.feature_set)

    def reset(self, obs: np.ndarray) -> np.ndarray:
        """Every copy starts an episode at raw observations ``obs`` ``(N, 9)``: their features."""
        self._obs = np.asarray(obs).reshape(-1, obs_layout.SIZE)
        self.memory = Memory.zeros(self._obs.shape[0])
        if self.estimator is not None:
            self.plant = self.estimator.initial(self._obs.shape[0])
        self._draw_limits(np.flatnonzero(~self._drawn))
        self._drawn[:] = False
        return self.features(self._obs)

    def act(self, actions: np.ndarray) -> np.ndarray:
        """The env's actions for the agent's ``(N, 1)`` actions in the current observations."""
        if self.action_map.passes_through:
            if self.torque_limits is not None:  # the direct design: the action is the torque / max_torque
                bound = (self.limit / self.max_torque).reshape(-1, 1)
                actions = np.clip(np.asarray(actions), -bound, bound).astype(np.float32)
            self._applied = np.asarray(actions)  # advance() clips it
            return actions
        estimator = self.estimator
        coeffs = None if estimator is None else estimator.coefficients(self.plant)
        env_actions, self._applied = self.action_map.env_action(
            actions,
            self._obs,
            self.params,
            self.max_torque,
            self.max_torque,
            prev=self.memory.prev_action,
            dt=self.dt,
            coeffs=coeffs,
            limit=None if self.torque_limits is None else self.limit,
        )
        if estimator is not None:  # the torque the env applies until the next observation
            self.plant = estimator.told_action(self.plant, self._obs[:, obs_layout.STATE], env_actions, self.max_torque)
        return env_actions

    def observe(
        self, after: np.ndarray, rewards: np.ndarray, dones: np.ndarray, next_obs: np.ndarray | None = None
    ) -> tuple[np.ndarray, Memory, Any]:
        """After a step: the rewards less the action map's penalties, and the memory and plant
        estimate each episode ended the step with (``finished``, ``finished_plant``; the latter None
        without identification), for the features of terminal observations.

        ``after`` are the raw observations the step ended at (terminal ones where ``dones``);
        ``next_obs`` those the agent acts on next (after an autoreset; ``after`` if omitted). The
        memory and estimate of the copies that are done start over for their next episode.
        """
        finished = advance(self.memory, after, self._applied, self.dt)
        rewards = self.action_map.penalized(rewards, finished.prev_action, self.memory.prev_action)
        self.memory = reset_where(finished, dones)
        estimator = self.estimator
        finished_plant = None
        if estimator is not None:
            after_state = np.asarray(after, dtype=np.float64).reshape(-1, obs_layout.SIZE)[:, obs_layout.STATE]
            finished_plant = estimator.update(self.plant, after_state)
            self.plant = estimator.reset_where(finished_plant, dones)
        if self.torque_limits is not None:
            self._draw_limits(np.flatnonzero(np.asarray(dones, dtype=bool).reshape(-1)))
        self._obs = np.asarray(after if next_obs is None else next_obs).reshape(-1, obs_layout.SIZE)
        return rewards, finished, finished_plant
