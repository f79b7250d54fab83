"""Reference trajectories x_d(t) for the link angle, with analytic derivatives up to order 4.

========================  ===============================================  ====================================
class                     signal                                           ``theta``
========================  ===============================================  ====================================
:class:`Constant`         regulation setpoint ``value``                    ``(value,)``
:class:`Sine`             ``A sin(2π f t + φ)``                            ``(A, f, φ)``
:class:`RandomSine`       a :class:`Sine` with A, f, φ drawn per episode   ``(A, f, φ)``
:class:`SmoothStep`       initial → final over [start, start + duration]   ``(initial, final, start, duration)``
:class:`RandomMultiSine`  a random band-limited sum of n sines             ``(a_1..a_n, f_1..f_n, φ_1..φ_n)``
========================  ===============================================  ====================================

Each reference is a frozen *spec* that validates its fields and never reads an
environment. Randomness is functional: :meth:`Reference.sample` draws one episode's
parameter vector ``theta`` from a generator, and :meth:`Reference.evaluate` is a pure,
vectorized function of ``(theta, t)`` returning ``(xd, xd', xd'', xd''', xd'''')`` in
rad, rad/s, rad/s², rad/s³, rad/s⁴ on a last axis of length :data:`N_DERIVATIVES`.
:meth:`Reference.bounds` bounds each derivative over every realization and time.
"""

from __future__ import annotations

import abc
import functools
from dataclasses import dataclass

import numpy as np

from flexjoint_gym import multisine as ms
from flexjoint_gym.validation import check_count, check_range, check_real

#: xd and its first four time derivatives: the length of :meth:`Reference.evaluate`'s last axis.
N_DERIVATIVES = 5

#: max over τ in [0, 1] of |s^(k)(τ)| for the degree-9 smooth step s, k = 0..4 (rounded up).
_SMOOTHSTEP_PEAKS = np.array([1.0, 2.4609375, 9.3719762184942, 78.75, 622.53273550543])


class Reference(abc.ABC):
    """Interface of a reference spec; subclasses are frozen dataclasses."""

    @property
    @abc.abstractmethod
    def n_params(self) -> int:
        """Length of the parameter vector ``theta``."""

    @abc.abstractmethod
    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One episode's ``theta``, a float64 array of shape ``(n_params,)``; deterministic per seed."""

    @abc.abstractmethod
    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """``(xd, xd', xd'', xd''', xd'''')`` at ``t`` [s], shape ``broadcast(shape(t), theta.shape[:-1]) + (5,)``."""

    @abc.abstractmethod
    def bounds(self) -> np.ndarray:
        """Shape ``(5,)``: an upper bound of ``|xd^(k)|`` over every realization and every ``t``."""

    def sample_many(self, rngs) -> np.ndarray:
        """``sample(g)`` for each generator of ``rngs``, stacked: ``(len(rngs), n_params)``."""
        return ms.sample_each(self, rngs)

    def prepare(self, theta: np.ndarray) -> np.ndarray:
        """``theta`` (``(..., n_params)``) in the form :meth:`evaluate_prepared` takes: by default itself.

        For evaluating the same episodes at many times (the vector env, at every step).
        """
        return ms.as_theta(theta, self.n_params, type(self).__name__)

    def evaluate_prepared(self, prepared: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """:meth:`evaluate` of the ``theta`` that :meth:`prepare` turned into ``prepared``, bit for bit."""
        return self.evaluate(prepared, t)


@dataclass(frozen=True)
class Constant(Reference):
    """A constant setpoint (regulation): xd = value, all derivatives 0.

    Attributes:
        value: the setpoint [rad].
    """

    value: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", check_real("Constant", "value", self.value))

    @property
    def n_params(self) -> int:
        return 1

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([self.value])

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, 1, "Constant")
        value = np.broadcast_to(theta[..., 0], np.broadcast_shapes(np.shape(t), theta.shape[:-1]))
        out = np.zeros(value.shape + (N_DERIVATIVES,))
        out[..., 0] = value
        return out

    def bounds(self) -> np.ndarray:
        return np.array([abs(self.value), 0.0, 0.0, 0.0, 0.0])


class _SingleSine(Reference):
    """The evaluation shared by :class:`Sine` and :class:`RandomSine`: ``theta = (A, f, φ)``."""

    @property
    def n_params(self) -> int:
        return 3

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        return ms.sine_derivatives(ms.as_theta(theta, 3, type(self).__name__), t)

    def prepare(self, theta: np.ndarray) -> np.ndarray:
        return ms.sine_prepared(ms.as_theta(theta, 3, type(self).__name__))

    def evaluate_prepared(self, prepared: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        return ms.sine_rows(prepared, t)


@dataclass(frozen=True)
class Sine(_SingleSine):
    """xd = A sin(2π f t + φ).

    Attributes:
        amplitude: A [rad] (any sign).
        frequency: f [Hz], >= 0.
        phase: φ [rad].
    """

    amplitude: float = 1.0
    frequency: float = 0.5
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_real("Sine", "amplitude", self.amplitude))
        object.__setattr__(self, "frequency", check_real("Sine", "frequency", self.frequency, low=0.0))
        object.__setattr__(self, "phase", check_real("Sine", "phase", self.phase))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([self.amplitude, self.frequency, self.phase])

    def bounds(self) -> np.ndarray:
        return ms.derivative_bounds(self.amplitude, self.frequency)


@dataclass(frozen=True)
class RandomSine(_SingleSine):
    """A :class:`Sine` whose A, f, φ are drawn uniformly from ``(low, high)`` ranges each episode.

    A range with ``low == high`` fixes that parameter. ``theta = (A, f, φ)`` as for :class:`Sine`.

    Attributes:
        amplitude: range of A [rad].
        frequency: range of f [Hz], low >= 0.
        phase: range of φ [rad].
    """

    amplitude: tuple[float, float] = (0.1, 1.0)
    frequency: tuple[float, float] = (0.1, 1.0)
    phase: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_range("RandomSine", "amplitude", self.amplitude))
        object.__setattr__(self, "frequency", check_range("RandomSine", "frequency", self.frequency, low=0.0))
        object.__setattr__(self, "phase", check_range("RandomSine", "phase", self.phase))

    @functools.cached_property
    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = np.array([self.amplitude, self.frequency, self.phase]).T
        return low, high - low

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return ms.uniform_between(rng, *self._bounds)

    def sample_many(self, rngs) -> np.ndarray:
        return ms.uniform_between(rngs, *self._bounds)

    def bounds(self) -> np.ndarray:
        return ms.derivative_bounds(max(abs(a) for a in self.amplitude), self.frequency[1])


@dataclass(frozen=True)
class SmoothStep(Reference):
    """A C⁴ step from ``initial`` to ``final`` over ``[start, start + duration]``.

    xd = initial + (final − initial) s(τ), τ = clip((t − start) / duration, 0, 1), with
    s(τ) = τ⁵ (126 − 420 τ + 540 τ² − 315 τ³ + 70 τ⁴), whose derivatives of order 1-4
    vanish at τ = 0 and τ = 1, so xd .. xd'''' are continuous. In factored form, with
    u = τ and v = 1 − τ: s' = 630 u⁴v⁴, s'' = 2520 u³v³(v − u), s''' = 2520 u²v²(3 − 14uv),
    s'''' = 15120 uv(v − u)(1 − 7uv); and xd^(k) = (final − initial) s^(k)(τ) / duration^k.

    Attributes:
        initial: value before the step [rad].
        final: value after the step [rad].
        start: time the step begins [s].
        duration: time the step takes [s], > 0.
    """

    initial: float = 0.0
    final: float = 1.0
    start: float = 1.0
    duration: float = 1.0

    def __post_init__(self) -> None:
        for name in ("initial", "final", "start"):
            object.__setattr__(self, name, check_real("SmoothStep", name, getattr(self, name)))
        duration = check_real("SmoothStep", "duration", self.duration, low=0.0, strict=True)
        object.__setattr__(self, "duration", duration)

    @property
    def n_params(self) -> int:
        return 4

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([self.initial, self.final, self.start, self.duration])

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, 4, "SmoothStep")
        x0, x1, start, duration = theta[..., 0], theta[..., 1], theta[..., 2], theta[..., 3]
        u = np.clip((np.asarray(t, dtype=float) - start) / duration, 0.0, 1.0)
        v = 1.0 - u
        uv = u * v
        s = u**5 * (126.0 + u * (-420.0 + u * (540.0 + u * (-315.0 + 70.0 * u))))
        out = np.empty(u.shape + (N_DERIVATIVES,))
        step = x1 - x0
        out[..., 0] = np.where(s < 0.5, x0 + step * s, x1 - step * (1.0 - s))  # exact at both ends
        gain = step / duration
        out[..., 1] = gain * 630.0 * uv**4
        gain = gain / duration
        out[..., 2] = gain * 2520.0 * uv**3 * (v - u)
        gain = gain / duration
        out[..., 3] = gain * 2520.0 * uv**2 * (3.0 - 14.0 * uv)
        gain = gain / duration
        out[..., 4] = gain * 15120.0 * uv * (v - u) * (1.0 - 7.0 * uv)
        return out

    def bounds(self) -> np.ndarray:
        out = abs(self.final - self.initial) * _SMOOTHSTEP_PEAKS / self.duration ** np.arange(N_DERIVATIVES)
        out[0] = max(abs(self.initial), abs(self.final))
        return out


@dataclass(frozen=True)
class RandomMultiSine(Reference):
    """A random sum of ``n_components`` sines, band-limited to ``bandwidth``.

    Each episode draws frequencies uniformly in ``[bandwidth/20, bandwidth]`` [Hz], phases
    uniformly in ``[0, 2π)`` and positive weights rescaled to sum to ``amplitude``, so
    ``|xd| <= amplitude`` and ``|xd^(k)| <= amplitude (2π bandwidth)^k``.
    ``theta = (a_1..a_n, f_1..f_n, φ_1..φ_n)`` (weights [rad], frequencies [Hz], phases [rad]).

    Attributes:
        amplitude: sum of the component amplitudes [rad], >= 0.
        bandwidth: highest frequency [Hz], > 0.
        n_components: number of sines n, >= 1.
    """

    amplitude: float = 0.5
    bandwidth: float = 1.0
    n_components: int = 5

    def __post_init__(self) -> None:
        name = "RandomMultiSine"
        object.__setattr__(self, "amplitude", check_real(name, "amplitude", self.amplitude, low=0.0))
        object.__setattr__(self, "bandwidth", check_real(name, "bandwidth", self.bandwidth, low=0.0, strict=True))
        object.__setattr__(self, "n_components", check_count(name, "n_components", self.n_components))

    @property
    def n_params(self) -> int:
        return 3 * self.n_components

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return ms.sample(rng, self.amplitude, self.bandwidth, self.n_components)

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        return ms.derivatives(ms.as_theta(theta, self.n_params, "RandomMultiSine"), t, self.n_components)

    def bounds(self) -> np.ndarray:
        return ms.derivative_bounds(self.amplitude, self.bandwidth)
