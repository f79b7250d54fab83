"""Matched disturbances d(t) [rad/s²] on the motor acceleration (paper eq. (7)), with their bounds.

==========================  ============================================  ====================================
class                       signal                                        ``theta``
==========================  ============================================  ====================================
:class:`ZeroDisturbance`    d = 0                                         ``()``
:class:`SineDisturbance`    d = A sin(ω t + φ); the paper's 0.4 sin(3 t)  ``(A, ω, φ)``
:class:`RandomDisturbance`  random-phase multi-sine, fixed frequencies    ``(a_1..a_n, b_1..b_n)``
:class:`StepDisturbance`    d = magnitude for t >= time, else 0           ``(magnitude, time)``
:class:`SumDisturbance`     the sum of its components (also ``a + b``)    the components' thetas, concatenated
==========================  ============================================  ====================================

Each disturbance is a frozen *spec* that validates its fields and never reads an
environment. Randomness is functional: :meth:`Disturbance.sample` draws one episode's
parameter vector ``theta`` from a generator, and :meth:`Disturbance.evaluate` is a pure,
vectorized function of ``(theta, t)``. :attr:`Disturbance.bound` is the promised D with
|d(t)| <= D for every realization and every t, as the sliding mode controller needs.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from flexjoint_gym import multisine as ms
from flexjoint_gym.validation import check_count, check_real


class Disturbance(abc.ABC):
    """Interface of a disturbance spec; subclasses are frozen dataclasses. ``a + b`` sums them."""

    @property
    @abc.abstractmethod
    def n_params(self) -> int:
        """Length of the parameter vector ``theta``."""

    @property
    @abc.abstractmethod
    def bound(self) -> float:
        """D [rad/s²]: |d(t)| <= D for every realization and every t."""

    @abc.abstractmethod
    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One episode's ``theta``, a float64 array of shape ``(n_params,)``; deterministic per seed."""

    @abc.abstractmethod
    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """d [rad/s²] at ``t`` [s], of shape ``np.broadcast_shapes(np.shape(t), theta.shape[:-1])``."""

    def sample_many(self, rngs) -> np.ndarray:
        """``sample(g)`` for each generator of ``rngs``, stacked: ``(len(rngs), n_params)``."""
        return ms.sample_each(self, rngs)

    def __add__(self, other: Disturbance) -> SumDisturbance:
        if not isinstance(other, Disturbance):
            return NotImplemented
        return SumDisturbance(_terms(self) + _terms(other))

    def __radd__(self, other: int) -> Disturbance:
        # Lets the builtin sum() start from 0.
        if isinstance(other, int) and not isinstance(other, bool) and other == 0:
            return self
        return NotImplemented


def _terms(disturbance: Disturbance) -> tuple[Disturbance, ...]:
    return disturbance.components if isinstance(disturbance, SumDisturbance) else (disturbance,)


@dataclass(frozen=True)
class ZeroDisturbance(Disturbance):
    """No disturbance: d = 0, bound 0, ``theta`` empty."""

    @property
    def n_params(self) -> int:
        return 0

    @property
    def bound(self) -> float:
        return 0.0

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.zeros(0)

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, 0, "ZeroDisturbance")
        return np.zeros(np.broadcast_shapes(np.shape(t), theta.shape[:-1]))


@dataclass(frozen=True)
class SineDisturbance(Disturbance):
    """d = A sin(ω t + φ); the defaults are the paper's d = 0.4 sin(3 t).

    Attributes:
        amplitude: A [rad/s²] (any sign).
        angular_frequency: ω [rad/s], >= 0.
        phase: φ [rad].
    """

    amplitude: float = 0.4
    angular_frequency: float = 3.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        name = "SineDisturbance"
        object.__setattr__(self, "amplitude", check_real(name, "amplitude", self.amplitude))
        omega = check_real(name, "angular_frequency", self.angular_frequency, low=0.0)
        object.__setattr__(self, "angular_frequency", omega)
        object.__setattr__(self, "phase", check_real(name, "phase", self.phase))

    @property
    def n_params(self) -> int:
        return 3

    @property
    def bound(self) -> float:
        return abs(self.amplitude)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([self.amplitude, self.angular_frequency, self.phase])

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, 3, "SineDisturbance")
        return theta[..., 0] * np.sin(theta[..., 1] * np.asarray(t, dtype=float) + theta[..., 2])


@dataclass(frozen=True)
class RandomDisturbance(Disturbance):
    """Smooth band-limited noise: a random-phase multi-sine on a fixed frequency grid.

    d(t) = Σᵢ cᵢ sin(2π fᵢ t + φᵢ), the random-phase multi-sine of system identification.
    The frequencies fᵢ are fixed by the spec (:attr:`frequencies`: ``n_components`` points
    spaced geometrically from bandwidth/20 to ``bandwidth`` [Hz], so the signal does not
    repeat within an episode); each episode draws the phases uniformly in [0, 2π) and
    positive weights cᵢ rescaled to sum to ``bound``, so |d| ≤ bound and
    |d'| ≤ 2π bandwidth · bound. ``theta = (a_1..a_n, b_1..b_n)`` with aᵢ = cᵢ cos φᵢ and
    bᵢ = cᵢ sin φᵢ [rad/s²], so that d(t) = Σᵢ aᵢ sin ωᵢt + bᵢ cos ωᵢt.

    Because the frequencies are shared by every realization, a batch of environments at
    one common time needs the sines only once: :meth:`evaluate` then contracts them with
    the batch's amplitudes in one matrix product, which keeps the vector environment fast.

    Attributes:
        bound: the sum of the component amplitudes, which is the promised bound D [rad/s²], >= 0.
        bandwidth: highest frequency [Hz], > 0.
        n_components: number of sines n, >= 1.
    """

    bound: float = 0.4
    bandwidth: float = 2.0
    n_components: int = 8

    def __post_init__(self) -> None:
        name = "RandomDisturbance"
        object.__setattr__(self, "bound", check_real(name, "bound", self.bound, low=0.0))
        object.__setattr__(self, "bandwidth", check_real(name, "bandwidth", self.bandwidth, low=0.0, strict=True))
        object.__setattr__(self, "n_components", check_count(name, "n_components", self.n_components))

    @property
    def n_params(self) -> int:
        return 2 * self.n_components

    @property
    def frequencies(self) -> np.ndarray:
        """The component frequencies fᵢ [Hz], geometric from ``bandwidth / 20`` to ``bandwidth``."""
        n = self.n_components
        if n == 1:
            return np.array([self.bandwidth])
        return self.bandwidth * ms.LOW_EDGE ** (1.0 - np.arange(n) / (n - 1))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return self._from_uniforms(rng.random(2 * self.n_components))

    def sample_many(self, rngs) -> np.ndarray:
        return self._from_uniforms(ms.uniforms(rngs, 2 * self.n_components))

    def _from_uniforms(self, draws: np.ndarray) -> np.ndarray:
        """``theta`` from ``2n`` standard uniforms on the last axis: n weights, then n phases.

        The weights are ``rng.uniform(*WEIGHT_RANGE, n)`` and the phases ``rng.uniform(0, 2π, n)``
        written out (bit for bit: uniform is ``low + (high − low) · U``), then rescaled so that
        they sum to ``bound``.
        """
        n = self.n_components
        low, high = ms.WEIGHT_RANGE
        weights = low + (high - low) * draws[..., :n]
        weights *= self.bound / weights.sum(axis=-1, keepdims=True)
        phases = ms.TWO_PI * draws[..., n:]
        theta = np.empty(draws.shape)
        np.cos(phases, out=theta[..., :n])
        np.sin(phases, out=theta[..., n:])
        theta[..., :n] *= weights
        theta[..., n:] *= weights
        return theta

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, self.n_params, "RandomDisturbance")
        t = np.asarray(t, dtype=float)
        arg = t[..., None] * (ms.TWO_PI * self.frequencies)
        basis = np.concatenate([np.sin(arg), np.cos(arg)], axis=-1)  # pairs with theta = (a, b)
        if theta.ndim == 2 and t.ndim >= 1 and t.shape[-1] == 1:
            # One time (per leading index) shared by the whole batch: a single matrix product.
            return basis[..., 0, :] @ theta.T
        return np.einsum("...i,...i->...", basis, theta)


@dataclass(frozen=True)
class StepDisturbance(Disturbance):
    """d = magnitude for t >= time, else 0.

    Attributes:
        magnitude: the step's height [rad/s²] (any sign).
        time: when the step occurs [s].
    """

    magnitude: float = 0.4
    time: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "magnitude", check_real("StepDisturbance", "magnitude", self.magnitude))
        object.__setattr__(self, "time", check_real("StepDisturbance", "time", self.time))

    @property
    def n_params(self) -> int:
        return 2

    @property
    def bound(self) -> float:
        return abs(self.magnitude)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([self.magnitude, self.time])

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, 2, "StepDisturbance")
        return np.where(np.asarray(t, dtype=float) >= theta[..., 1], theta[..., 0], 0.0)


@dataclass(frozen=True)
class SumDisturbance(Disturbance):
    """The sum of several disturbances; ``a + b`` builds one (flattening nested sums).

    ``theta`` is the concatenation of the components' thetas, in order. :meth:`sample`
    draws the components one after another from the same generator.

    Attributes:
        components: the summands, a non-empty tuple of :class:`Disturbance`.
    """

    components: tuple[Disturbance, ...]

    def __post_init__(self) -> None:
        components = tuple(self.components) if isinstance(self.components, (list, tuple)) else None
        if not components or not all(isinstance(c, Disturbance) for c in components):
            message = "SumDisturbance.components must be a non-empty tuple of Disturbance instances"
            raise ValueError(f"{message}, got {self.components!r}")
        object.__setattr__(self, "components", components)

    @property
    def n_params(self) -> int:
        return sum(c.n_params for c in self.components)

    @property
    def bound(self) -> float:
        return float(sum(c.bound for c in self.components))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.concatenate([np.asarray(c.sample(rng), dtype=float) for c in self.components])

    def sample_many(self, rngs) -> np.ndarray:
        # each copy's generator serves the components in order, as in sample
        return np.concatenate([c.sample_many(rngs) for c in self.components], axis=1)

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, self.n_params, "SumDisturbance")
        total = np.zeros(np.broadcast_shapes(np.shape(t), theta.shape[:-1]))
        start = 0
        for c in self.components:
            total = total + c.evaluate(theta[..., start : start + c.n_params], t)
            start += c.n_params
        return total
