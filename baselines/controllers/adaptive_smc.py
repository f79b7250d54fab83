r"""The tuned SMC on an identified model: certainty-equivalence adaptive sliding mode control.

The SMC of :mod:`baselines.controllers.smc` computes its equivalent control and its
feedforward from a model (the coefficients a, k/I, k/J and 1/J). On a plant whose k, I, J and m
are off by up to 40 % (the benchmark's ``mismatch-40%``), the nominal model's feedforward is
off by the most at the fastest references, and the tuned SMC loses a quarter of the episodes.
Here the same law, with the same gains, runs on the model that
:class:`~baselines.controllers.identification.CoefficientEstimator` identifies online from the
observed states and the applied torques: at each step ::

    θ̂ ← Kalman update of θ̂ with (x[n-1], u[n-1], x[n])      (identification.py)
    u[n] = SMC law at (x[n], reference[n]) on the model θ̂       (smc.py, ``control_on``)

Before the reference has excited the plant the estimate is the nominal model, so the controller
starts as the tuned SMC. It is a policy with memory: the estimate travels in SB3's ``state``,
and ``episode_start`` puts a copy back at the prior, as for a recurrent policy.

References
----------
K. J. Åström and B. Wittenmark, *Adaptive Control*, 2nd ed., Chapter 5 (indirect self-tuning
control, certainty equivalence); J.-J. E. Slotine and W. Li, *Applied Nonlinear Control*,
Chapter 8 (adaptive control, with Section 8.7 on parameter estimation).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.controllers.identification import CoefficientEstimate, CoefficientEstimator
from baselines.controllers.smc import TUNED_10MS_GAINS, SlidingModeController
from flexjoint_gym import observation as layout
from flexjoint_gym.validation import check_instance

__all__ = ["AdaptiveSlidingModeController"]


class AdaptiveSlidingModeController:
    """An SMC whose model is identified online (certainty equivalence).

    Parameters
    ----------
    smc : SlidingModeController
        The law and its gains; its nominal model must be the estimator's, with scalar fields.
    estimator : CoefficientEstimator
        The online identification of (a, k/I, k/J, 1/J), at the env's control period.

    Notes
    -----
    ``predict`` follows SB3's ``PolicyPredictor`` protocol with memory: pass the returned
    ``state`` back at the next step, and ``episode_start`` (True where an episode begins).
    ``state=None`` starts every copy at the prior. The torque applied is ``clip(u, ±max_torque)``,
    and the estimator is told that torque.

    Examples
    --------
    >>> env = gym.make("FlexibleJoint-v0")                          # doctest: +SKIP
    >>> ctrl = AdaptiveSlidingModeController.for_env(env)           # doctest: +SKIP
    >>> obs, _ = env.reset(seed=0); state = None; start = np.ones(1, bool)   # doctest: +SKIP
    >>> action, state = ctrl.predict(obs, state=state, episode_start=start)  # doctest: +SKIP
    """

    def __init__(self, smc: SlidingModeController, estimator: CoefficientEstimator) -> None:
        owner = type(self).__name__
        self._smc = check_instance(owner, "smc", smc, SlidingModeController)
        self._estimator = check_instance(owner, "estimator", estimator, CoefficientEstimator)
        if smc.params != estimator.params:
            raise ValueError(
                f"{owner}: smc.params and estimator.params must be the same nominal model, got "
                f"{smc.params!r} and {estimator.params!r}"
            )

    @classmethod
    def for_env(cls, env: Any, **estimator_kwargs: Any) -> AdaptiveSlidingModeController:
        """The tuned SMC (:data:`~baselines.controllers.smc.TUNED_10MS_GAINS`) with an estimator at
        the env's control period, reading ``env.unwrapped.params``, ``max_torque`` and ``dt`` once;
        ``estimator_kwargs`` go to :class:`CoefficientEstimator` (``prior``, ``noise``, ``bounds``)."""
        base = env.unwrapped
        smc = SlidingModeController.for_env(env, **TUNED_10MS_GAINS)
        return cls(smc, CoefficientEstimator(base.params, float(base.dt), **estimator_kwargs))

    @property
    def smc(self) -> SlidingModeController:
        """The law and its gains."""
        return self._smc

    @property
    def estimator(self) -> CoefficientEstimator:
        """The online identification."""
        return self._estimator

    @property
    def params(self):
        """The nominal model (the estimator's prior)."""
        return self._smc.params

    @property
    def max_torque(self) -> float:
        """Torque [N·m] that the normalized action ±1 stands for."""
        return self._smc.max_torque

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._smc!r}, {self._estimator!r})"

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """SB3's ``PolicyPredictor``: the action ``u / max_torque`` (float32, shape (1,) or (N, 1)),
        and the memory to pass back as ``state``. ``deterministic`` is ignored."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        if obs.shape[-1] != layout.SIZE or obs.ndim > 2:
            raise ValueError(
                f"{type(self).__name__}.predict: observation must have shape ({layout.SIZE},) or "
                f"(N, {layout.SIZE}), got shape {obs.shape}"
            )
        obs2 = obs.reshape(-1, layout.SIZE)
        n = obs2.shape[0]
        if state is None:
            memory = self._estimator.initial(n)
        else:
            memory = CoefficientEstimate(*state)
            if episode_start is not None:
                memory = self._estimator.reset_where(memory, np.asarray(episode_start, dtype=bool).reshape(n))
        x, reference = layout.split(obs2)
        memory = self._estimator.update(memory, x)
        u = self._smc.control_on(x, reference, self._estimator.coefficients(memory))
        action = (np.clip(u, -self.max_torque, self.max_torque) / self.max_torque).astype(np.float32)[:, None]
        memory = self._estimator.told_action(memory, x, action, self.max_torque)
        return (action[0] if single else action), tuple(memory)
