r"""Online identification of the plant's coefficients from the observed states and torques.

The state equations (:mod:`flexjoint_gym.dynamics`) are linear in their coefficients::

    x2' = f1 = -a sin x1 - (k/I)(x1 - x3) - (c_l/I) x2
    x4' = f2 = (k/J)(x1 - x3) - (c_m/J) x4 + (1/J) u + d

so each is a linear regression ``y = φᵀθ + v`` in θ_link = (a, k/I) and θ_motor = (k/J, 1/J),
with the dampings held at the nominal model's values and the bounded disturbance d in the
residual v. Between two observations a control period ``dt`` apart, the torque held constant,
the trapezoidal rule gives::

    y   = (x2[n+1] - x2[n]) / dt,   φ = ½ (∂f1/∂θ at n + ∂f1/∂θ at n+1)      (link)
    y   = (x4[n+1] - x4[n]) / dt,   φ = ½ (∂f2/∂θ at n + ∂f2/∂θ at n+1)      (motor)

The regressors ∂f/∂θ are :func:`~flexjoint_gym.dynamics.accelerations` itself evaluated with a
unit coefficient, so the physics is written once. Each θ is estimated by a Kalman filter with
a constant state (recursive least squares with a Gaussian prior): the prior is the nominal
model, with a relative standard deviation ``prior``, and ``noise`` is the standard deviation
of v. Before any data the estimate is the nominal model; as the reference excites the plant
it moves to the plant's own coefficients. :meth:`CoefficientEstimator.coefficients` bounds
each coefficient to ``bounds`` times its nominal value, so that a poor excitation can never
hand a controller a model far outside the plant family.

All functions act on a batch of N copies at once (arrays with a leading axis N); the estimate
is a :class:`CoefficientEstimate`, a tuple of arrays, so that it can be SB3's ``state`` of a
policy with memory.

References
----------
K. J. Åström and B. Wittenmark, *Adaptive Control*, 2nd ed., Section 2.2 (recursive least
squares) and Chapter 5 (certainty-equivalence self-tuning control); J.-J. E. Slotine and W. Li,
*Applied Nonlinear Control*, Section 8.7 (parameter estimation for adaptive control).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from flexjoint_gym.dynamics import accelerations
from flexjoint_gym.params import FlexibleJointParams, PlantCoefficients
from flexjoint_gym.validation import check_instance, check_range, check_real

__all__ = ["ESTIMATED", "CoefficientEstimate", "CoefficientEstimator"]

#: The estimated coefficients, in the order of θ: the link equation's (a, k/I), then the motor
#: equation's (k/J, 1/J) (fields of :class:`~flexjoint_gym.params.PlantCoefficients`).
ESTIMATED = ("a", "k_i", "k_j", "b")
_UNIT = {name: PlantCoefficients(*(float(f == name) for f in PlantCoefficients._fields)) for name in ESTIMATED}


class CoefficientEstimate(NamedTuple):
    """The estimator's memory for N copies (a tuple of arrays: SB3's ``state``)."""

    theta: np.ndarray  #: (N, 4) estimates of (a, k/I, k/J, 1/J), unbounded
    cov: np.ndarray  #: (N, 2, 2, 2) their covariance: the link block, then the motor block
    last_state: np.ndarray  #: (N, 4) the last observed state; NaN before the first
    last_torque: np.ndarray  #: (N,) the torque applied since it [N·m]


@dataclass(frozen=True)
class CoefficientEstimator:
    """Recursive estimation of (a, k/I, k/J, 1/J) from observed states and applied torques.

    Parameters
    ----------
    params : FlexibleJointParams
        The nominal model: the prior mean, and the dampings held fixed. Scalar fields only.
    dt : float
        Control period [s]: the time between two observations.
    prior : float
        Relative standard deviation of the prior about each nominal coefficient, > 0.
    noise : float
        Standard deviation of the regression residual [rad/s²] (the disturbance, the
        observation noise differentiated, the trapezoidal rule's error), > 0.
    bounds : (low, high)
        The estimate handed to a controller is clipped to ``[low, high]`` times nominal,
        0 < low <= 1 <= high.

    Examples
    --------
    >>> est = CoefficientEstimator(FlexibleJointParams(), dt=0.01)
    >>> memory = est.initial(8)                      # 8 copies, each at the nominal model
    >>> memory = est.update(memory, states)          # doctest: +SKIP  (states: (8, 4))
    >>> memory = est.applied(memory, states, torques)  # doctest: +SKIP
    >>> est.coefficients(memory).k_i                 # doctest: +SKIP  (8,) estimates of k/I
    """

    params: FlexibleJointParams
    dt: float
    prior: float = 0.5
    noise: float = 1.0
    bounds: tuple[float, float] = (0.3, 3.0)

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_instance(owner, "params", self.params, FlexibleJointParams)
        if self.params.batch_size is not None:
            raise ValueError(
                f"{owner}.params must have scalar fields (one nominal model), got a batch of {self.params.batch_size}"
            )
        object.__setattr__(self, "dt", check_real(owner, "dt", self.dt, low=0.0, strict=True))
        object.__setattr__(self, "prior", check_real(owner, "prior", self.prior, low=0.0, strict=True))
        object.__setattr__(self, "noise", check_real(owner, "noise", self.noise, low=0.0, strict=True))
        lo, hi = check_range(owner, "bounds", self.bounds, low=0.0)
        if not 0.0 < lo <= 1.0 <= hi:
            raise ValueError(f"{owner}.bounds must satisfy 0 < low <= 1 <= high, got {self.bounds!r}")
        object.__setattr__(self, "bounds", (lo, hi))

    @property
    def nominal(self) -> np.ndarray:
        """(a, k/I, k/J, 1/J) of the nominal model, shape (4,)."""
        c = self.params.coefficients()
        return np.array([getattr(c, name) for name in ESTIMATED])

    def initial(self, n: int) -> CoefficientEstimate:
        """The memory of ``n`` copies before any observation: the prior."""
        nominal = self.nominal
        cov = np.zeros((n, 2, 2, 2))
        for j in range(2):
            for i in range(2):
                cov[:, j, i, i] = (self.prior * nominal[2 * j + i]) ** 2
        return CoefficientEstimate(np.tile(nominal, (n, 1)), cov, np.full((n, 4), np.nan), np.zeros(n))

    def reset_where(self, memory: CoefficientEstimate, done: np.ndarray) -> CoefficientEstimate:
        """``memory`` with the copies where ``done`` is true back at the prior (a new episode)."""
        done = np.asarray(done, dtype=bool)
        if not done.any():
            return memory
        fresh = self.initial(len(done))
        return CoefficientEstimate(*(np.where(_column(done, f.ndim), f, m) for m, f in zip(memory, fresh, strict=True)))

    def _regressors(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """∂f1/∂(a, k/I) and ∂f2/∂(k/J, 1/J) at states ``x`` (N, 4) and torque ``u``, each (N, 2),
        and the accelerations of the fixed (damping) terms, each (N,)."""
        x1, x2, x3, x4 = x.T
        g = {name: accelerations(x1, x2, x3, x4, u, 0.0, unit, np.sin) for name, unit in _UNIT.items()}
        c = self.params.coefficients()
        fixed = PlantCoefficients(0.0, 0.0, 0.0, 0.0, c.c_l, c.c_m)
        f1_fixed, f2_fixed = accelerations(x1, x2, x3, x4, u, 0.0, fixed, np.sin)
        link = np.stack([g["a"][0], g["k_i"][0]], axis=1)
        motor = np.stack([g["k_j"][1], g["b"][1]], axis=1)
        return link, motor, f1_fixed, f2_fixed

    def update(self, memory: CoefficientEstimate, x: np.ndarray) -> CoefficientEstimate:
        """The memory after observing states ``x`` (N, 4), one period after ``memory.last_state``.

        Copies without a previous state (NaN), or with a non-finite state, keep their estimate.
        The new state is not stored: :meth:`applied` does that with the torque applied next.
        """
        x = np.asarray(x, dtype=np.float64)
        prev, u = memory.last_state, memory.last_torque
        with np.errstate(invalid="ignore", over="ignore"):
            ok = np.isfinite(prev).all(axis=1) & np.isfinite(x).all(axis=1) & np.isfinite(u)
            if not ok.any():
                return memory
            link0, motor0, f1_0, f2_0 = self._regressors(np.where(ok[:, None], prev, 0.0), np.where(ok, u, 0.0))
            link1, motor1, f1_1, f2_1 = self._regressors(np.where(ok[:, None], x, 0.0), np.where(ok, u, 0.0))
            dx = (np.where(ok[:, None], x, 0.0) - np.where(ok[:, None], prev, 0.0)) / self.dt
        r = self.noise**2
        theta, cov = memory.theta.copy(), memory.cov.copy()
        blocks = (
            (slice(0, 2), 0, 0.5 * (link0 + link1), dx[:, 1] - 0.5 * (f1_0 + f1_1)),
            (slice(2, 4), 1, 0.5 * (motor0 + motor1), dx[:, 3] - 0.5 * (f2_0 + f2_1)),
        )
        for cols, j, phi, y in blocks:
            th, p = theta[:, cols], cov[:, j]
            p_phi = np.einsum("nij,nj->ni", p, phi)
            gain = p_phi / (np.einsum("ni,ni->n", phi, p_phi) + r)[:, None]
            innovation = y - np.einsum("ni,ni->n", phi, th)
            theta[:, cols] = np.where(ok[:, None], th + gain * innovation[:, None], th)
            cov[:, j] = np.where(ok[:, None, None], p - np.einsum("ni,nj->nij", gain, p_phi), p)
        return memory._replace(theta=theta, cov=cov)

    @staticmethod
    def applied(memory: CoefficientEstimate, x: np.ndarray, torque: np.ndarray) -> CoefficientEstimate:
        """The memory with the state just observed and the torque [N·m] applied until the next one."""
        return memory._replace(
            last_state=np.array(x, dtype=np.float64), last_torque=np.array(torque, dtype=np.float64).reshape(-1)
        )

    @classmethod
    def told_action(
        cls, memory: CoefficientEstimate, x: np.ndarray, env_action: np.ndarray, max_torque: float
    ) -> CoefficientEstimate:
        """:meth:`applied` with the torque the env applies for its normalized ``(N, 1)`` float32
        actions: ``float64(action) · max_torque``, as the env computes it."""
        return cls.applied(memory, x, np.asarray(env_action)[:, 0].astype(np.float64) * max_torque)

    def coefficients(self, memory: CoefficientEstimate) -> PlantCoefficients:
        """The estimated model's coefficients, (N,) arrays, each clipped to ``bounds`` × nominal;
        the dampings are the nominal model's."""
        nominal = self.nominal
        lo, hi = self.bounds
        est = np.clip(memory.theta, lo * nominal, hi * nominal)
        c = self.params.coefficients()
        n = est.shape[0]
        return PlantCoefficients(est[:, 0], est[:, 1], est[:, 2], est[:, 3], np.full(n, c.c_l), np.full(n, c.c_m))


def _column(mask: np.ndarray, ndim: int) -> np.ndarray:
    """``mask`` (N,) shaped to broadcast against an array of ``ndim`` dimensions."""
    return mask.reshape((-1,) + (1,) * (ndim - 1))
