"""How an agent's action becomes the env's torque: :class:`ActionMap` (numpy only).

With ``direct`` (the default) the agent commands the torque itself, ``u = max_torque · a``.
With ``feedforward`` it commands a correction to the nominal model's flatness feedforward,
``u = u_ff + residual_torque · c(a)``, where u_ff is the torque that holds the model on the
reference (:func:`flexjoint_gym.model.flat_inverse`, the feedforward of the LQR baseline):
the model supplies what the reference needs, and the agent learns the feedback. The curve
``c(a) = (1 − expo) a + expo a³`` (``expo`` as on a radio-control transmitter) gives fine
resolution near zero correction, where the steady state lives, and the full range for the
transient. Under either design ``smoothing`` low-passes what the agent commands, and the env
clips u at its torque limit.

The *applied* action (:meth:`ActionMap.applied`, the inverse of :meth:`ActionMap.torque` after
the env's clip) is what the features remember as the previous action (feature 11).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexjoint_gym import observation as obs_layout
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.model import flat_inverse
from flexjoint_gym.validation import check_real

__all__ = ["ActionDesign", "ActionMap"]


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
        expo: the cubic share of the correction curve ``c(a) = (1 − expo) a + expo a³`` under
            ``feedforward``, in [0, 1): 0 is linear; near 1, small actions command very small torques.
        smoothing: a first-order low-pass on what the agent commands, in [0, 1): the commanded
            correction (``feedforward``) or torque (``direct``) is ``smoothing · c(a⁻) +
            (1 − smoothing) · c(a)``, a⁻ the previous applied action (0 at an episode's start).
            0 is no filter; ``1 − β`` is the filter ``ā_k = ā_{k−1} + β (a_k − ā_{k−1})``.
        change_weight: training only: the feature wrappers subtract ``change_weight · (a − a⁻)²``
            from each reward, a penalty on the change of what the agent commands. (The env's own
            ``action_change`` term sees the whole torque, whose feedforward part the agent cannot
            and should not smooth.)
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
    def from_config(cls, raw: dict[str, Any] | ActionMap | None) -> ActionMap:
        """From the ``action`` keywords of a hyperparameter file or manifest (absent: direct)."""
        if isinstance(raw, ActionMap):
            return raw
        if raw is not None and not isinstance(raw, dict):
            raise ValueError(f"ActionMap: the action settings must be a mapping, got {raw!r}")
        return cls(**(raw or {}))

    def to_config(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "design": self.design.value}

    @property
    def passes_through(self) -> bool:
        """The env's action is the agent's (``direct`` without smoothing): nothing to compute."""
        return self.design is ActionDesign.DIRECT and not self.smoothing

    def torque(
        self, action: np.ndarray, obs: np.ndarray, coeffs: tuple, max_torque: float, prev: np.ndarray | None = None
    ) -> np.ndarray:
        """The ``(N,)`` torque [N·m] that actions ``(N, 1)`` command in raw observations ``(N, 9)``.

        ``max_torque`` is the torque scale the agent was trained with; ``prev`` the previous
        applied actions (the memory's ``prev_action``), which ``smoothing`` needs.
        """
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)
        c = self._curve(a)
        if self.smoothing:
            before = self._curve(np.zeros_like(c) if prev is None else np.asarray(prev, dtype=np.float64).reshape(-1))
            c = self.smoothing * before + (1.0 - self.smoothing) * c
        if self.design is ActionDesign.DIRECT:
            return max_torque * c
        return self.feedforward(obs, coeffs) + self.residual_torque * c

    def _curve(self, a: np.ndarray) -> np.ndarray:
        if self.design is ActionDesign.DIRECT or not self.expo:
            return a
        return (1.0 - self.expo) * a + self.expo * a**3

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
