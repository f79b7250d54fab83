"""Sampled-data closed-loop simulation for the controller tests, written once.

The torque is computed every ``dt`` from the exact state and held over the period,
as an environment does; the plant is advanced with :func:`flexjoint_gym.dynamics.integrate`
(RK4, ``substeps`` steps per period) and the disturbance is evaluated at the stage
times of :func:`flexjoint_gym.dynamics.stage_times`. No environment is involved.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flexjoint_gym.dynamics import integrate, stage_times
from flexjoint_gym.params import FlexibleJointParams

#: The paper's initial state (Section 4).
PAPER_X0 = (0.3, 0.5, 0.3, 0.5)


@dataclass(frozen=True)
class Trajectory:
    """A simulated run: ``t`` (n+1,), ``x`` (n+1, 4), ``reference`` (n+1, 5), ``u`` (n,) held on [t_i, t_i+1)."""

    t: np.ndarray
    x: np.ndarray
    reference: np.ndarray
    u: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """e1 = x1 - xd, shape (n+1,)."""
        return self.x[:, 0] - self.reference[:, 0]

    def after(self, t0: float) -> np.ndarray:
        """Boolean mask of the samples with t >= t0 (shape (n+1,))."""
        return self.t >= t0 - 1e-12


def sine_reference(amplitude: float, frequency: float) -> Callable[[np.ndarray], np.ndarray]:
    """xd = amplitude · sin(2π f t) and its first four derivatives, as a function of t (n,) -> (n, 5)."""
    w = 2.0 * math.pi * frequency

    def reference(t: np.ndarray) -> np.ndarray:
        s, c = np.sin(w * t), np.cos(w * t)
        return amplitude * np.stack([s, w * c, -(w**2) * s, -(w**3) * c, w**4 * s], axis=-1)

    return reference


def paper_disturbance(t: np.ndarray) -> np.ndarray:
    """d = 0.4 sin(3 t) [rad/s²], the paper's disturbance (|d| <= D = 0.4)."""
    return 0.4 * np.sin(3.0 * t)


def steady_response(t: np.ndarray, gain: complex, amplitude: float = 0.4, omega: float = 3.0) -> np.ndarray:
    """The steady-state output of a linear system with frequency response ``gain`` at ``omega``
    to the input ``amplitude · sin(omega t)``: ``amplitude |gain| sin(omega t + arg gain)``."""
    return amplitude * abs(gain) * np.sin(omega * t + np.angle(gain))


def simulate(
    law: Callable[[np.ndarray, np.ndarray], float],
    x0: Sequence[float],
    t_final: float,
    *,
    dt: float = 1e-3,
    substeps: int = 2,
    params: FlexibleJointParams = FlexibleJointParams(),  # noqa: B008 - frozen
    reference: Callable[[np.ndarray], np.ndarray] | None = None,
    disturbance: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Trajectory:
    """Run ``u_i = law(x(t_i), reference(t_i))`` held over [t_i, t_i + dt) from ``x0`` to ``t_final``.

    ``law`` gets the state as a (4,) float64 array and the reference as a (5,) array, and
    returns the torque [N·m]. ``reference`` and ``disturbance`` are vectorized functions of
    time; ``None`` means zero (regulation, no disturbance).
    """
    n = int(round(t_final / dt))
    t = np.arange(n + 1) * dt
    ref = np.zeros((n + 1, 5)) if reference is None else np.asarray(reference(t), dtype=float)
    if disturbance is None:
        d = np.zeros((n, 2 * substeps + 1))
    else:
        d = np.asarray(disturbance(stage_times(t[:-1], dt, substeps)), dtype=float).T  # (n, 2S + 1)
    coeffs = params.coefficients()
    x = np.empty((n + 1, 4))
    u = np.empty(n)
    x[0] = x0
    state = tuple(float(v) for v in x0)
    for i in range(n):
        u_i = float(law(np.array(state), ref[i]))
        state = integrate(state, u_i, d[i].tolist(), dt, substeps, coeffs, sin=math.sin)
        u[i] = u_i
        x[i + 1] = state
    return Trajectory(t=t, x=x, reference=ref, u=u)
