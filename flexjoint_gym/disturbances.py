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

:func:`from_spec` builds one from the plain form a YAML or JSON file can hold (rl-zoo3's
``env_kwargs``), ``{"random": {"bound": 0.8}}``, a list of such forms being their sum; the env's
``disturbance`` keyword accepts it.

Each disturbance is a frozen *spec* that validates its fields and never reads an
environment. Randomness is functional: :meth:`Disturbance.sample` draws one episode's
parameter vector ``theta`` from a generator, and :meth:`Disturbance.evaluate` is a pure,
vectorized function of ``(theta, t)``. :attr:`Disturbance.bound` is the promised D with
|d(t)| <= D for every realization and every t, as the sliding mode controller needs.
"""

from __future__ import annotations

import abc
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexjoint_gym import multisine as ms
from flexjoint_gym.enums import ChoiceEnum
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

    def grid(self, spacing: float, size: int) -> DisturbanceGrid:
        """d on the time grid ``t_j = j · spacing``, ``j = 0 .. size − 1`` (and beyond, computed on demand).

        The environments step on this grid (``spacing`` is h/2, so every RK4 stage falls on it).
        Its values are those of :meth:`evaluate` at the grid times, bit for bit, whatever the
        batch: each element of a batch is computed by the same operations in the same order.
        """
        return DisturbanceGrid(self, spacing)

    def __add__(self, other: Disturbance) -> SumDisturbance:
        if not isinstance(other, Disturbance):
            return NotImplemented
        return SumDisturbance(_terms(self) + _terms(other))

    def __radd__(self, other: int) -> Disturbance:
        # Lets the builtin sum() start from 0.
        if isinstance(other, int) and not isinstance(other, bool) and other == 0:
            return self
        return NotImplemented


class DisturbanceGrid:
    """A disturbance on the time grid ``t_j = j · spacing``: the form the environments evaluate.

    This generic grid evaluates :meth:`Disturbance.evaluate` at ``j · spacing``; the random
    multi-sine's grid tabulates its sines once (:class:`_MultiSineGrid`).

    Attributes:
        disturbance: the disturbance spec.
        spacing: the grid spacing [s].
    """

    def __init__(self, disturbance: Disturbance, spacing: float):
        self.disturbance = disturbance
        self.spacing = float(spacing)

    def rows(self, theta: np.ndarray, start: int, stop: int) -> np.ndarray:
        """d at ``j = start .. stop − 1`` for each episode of ``theta``: ``(stop − start,) + theta.shape[:-1]``."""
        j = np.arange(start, stop).reshape((-1,) + (1,) * (np.ndim(theta) - 1))
        return self.at(theta, j)

    def at(self, theta: np.ndarray, j: np.ndarray) -> np.ndarray:
        """d at the grid indices ``j`` (integers), broadcast with ``theta``'s batch shape."""
        return self.disturbance.evaluate(theta, np.asarray(j) * self.spacing)


class _SumGrid(DisturbanceGrid):
    """The grid of a :class:`SumDisturbance`: the sum of its components' grids, in order."""

    def __init__(self, disturbance: SumDisturbance, spacing: float, size: int):
        super().__init__(disturbance, spacing)
        self._grids = [c.grid(spacing, size) for c in disturbance.components]

    def rows(self, theta: np.ndarray, start: int, stop: int) -> np.ndarray:
        # rows come first, then the batch axes: (stop − start, 1, ...) broadcasts with theta's batch
        return self._sum(theta, lambda g, th: g.rows(th, start, stop), (stop - start,) + (1,) * (np.ndim(theta) - 1))

    def at(self, theta: np.ndarray, j: np.ndarray) -> np.ndarray:
        return self._sum(theta, lambda g, th: g.at(th, j), np.shape(j))

    def _sum(self, theta, values, shape) -> np.ndarray:
        theta = ms.as_theta(theta, self.disturbance.n_params, "SumDisturbance")
        total = np.zeros(np.broadcast_shapes(shape, theta.shape[:-1]))
        start = 0
        for c, g in zip(self.disturbance.components, self._grids, strict=True):
            total = total + values(g, theta[..., start : start + c.n_params])  # as SumDisturbance.evaluate adds
            start += c.n_params
        return total


#: Stage times whose sines a multi-sine grid keeps in its table (beyond them they are computed).
_MAX_TABLE = 2**18


@functools.lru_cache(maxsize=8)
def _sine_table(angular: tuple[float, ...], spacing: float, size: int) -> np.ndarray:
    """``(sin ω_i t_j ..., cos ω_i t_j ...)`` for ``t_j = j · spacing``: a read-only ``(2n, size)`` table.

    Shared by every environment built on the same grid (a SyncVectorEnv's copies)."""
    table = np.ascontiguousarray(_basis(np.asarray(angular), np.arange(size) * spacing).T)
    table.flags.writeable = False
    return table


def _basis(angular: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(sin ω t, cos ω t)`` on a last axis of length 2n: the multi-sine's basis at the times ``t``."""
    arg = np.asarray(t, dtype=float)[..., None] * angular
    return np.concatenate([np.sin(arg), np.cos(arg)], axis=-1)  # pairs with theta = (a, b)


def _contract(basis_of, theta: np.ndarray, n: int) -> np.ndarray:
    """``Σ_i basis_of(i) · theta[..., i]`` over ``i = 0 .. n − 1``, summed left to right.

    Every element is ``((b_0 θ_0 + b_1 θ_1) + b_2 θ_2) + ...`` whatever the shapes: no matrix
    product or ``einsum``, whose order of summation depends on the batch and its strides. This is
    what makes one environment and a batch of them bit-identical.
    """
    acc = basis_of(0) * theta[..., 0]
    for i in range(1, n):
        acc += basis_of(i) * theta[..., i]
    return acc


class _MultiSineGrid(DisturbanceGrid):
    """The grid of a :class:`RandomDisturbance`: its sines tabulated once, contracted per episode."""

    def __init__(self, disturbance: RandomDisturbance, spacing: float, size: int):
        super().__init__(disturbance, spacing)
        self._angular = ms.TWO_PI * disturbance.frequencies
        self._table = _sine_table(tuple(self._angular.tolist()), self.spacing, int(min(size, _MAX_TABLE)))

    def _basis_rows(self, start: int, stop: int) -> np.ndarray:
        if stop <= self._table.shape[1]:
            return self._table[:, start:stop]
        return np.ascontiguousarray(_basis(self._angular, np.arange(start, stop) * self.spacing).T)

    def rows(self, theta: np.ndarray, start: int, stop: int) -> np.ndarray:
        theta = ms.as_theta(theta, self.disturbance.n_params, "RandomDisturbance")
        basis = self._basis_rows(start, stop)
        shape = (-1,) + (1,) * (theta.ndim - 1)
        return _contract(lambda i: basis[i].reshape(shape), theta, theta.shape[-1])

    def at(self, theta: np.ndarray, j: np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, self.disturbance.n_params, "RandomDisturbance")
        j = np.asarray(j)
        if j.size and int(j.max()) < self._table.shape[1]:
            table = self._table
            return _contract(lambda i: table[i].take(j), theta, theta.shape[-1])
        basis = np.moveaxis(_basis(self._angular, j * self.spacing), -1, 0)
        return _contract(lambda i: basis[i], theta, theta.shape[-1])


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

    Because the frequencies are shared by every realization, the sines at the environments'
    stage times are tabulated once (:meth:`grid`) and contracted with each episode's
    amplitudes. The contraction is a sum from left to right, never a matrix product, so that a
    batch of environments computes each value exactly as one environment does.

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
        basis = _basis(ms.TWO_PI * self.frequencies, t)
        if basis.shape[:-1] != np.broadcast_shapes(basis.shape[:-1], theta.shape[:-1]):
            basis = np.broadcast_to(basis, np.broadcast_shapes(basis.shape[:-1], theta.shape[:-1]) + basis.shape[-1:])
        return _contract(lambda i: basis[..., i], theta, self.n_params)

    def grid(self, spacing: float, size: int) -> DisturbanceGrid:
        return _MultiSineGrid(self, spacing, size)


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

    def grid(self, spacing: float, size: int) -> DisturbanceGrid:
        return _SumGrid(self, spacing, size)

    def evaluate(self, theta: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        theta = ms.as_theta(theta, self.n_params, "SumDisturbance")
        total = np.zeros(np.broadcast_shapes(np.shape(t), theta.shape[:-1]))
        start = 0
        for c in self.components:
            total = total + c.evaluate(theta[..., start : start + c.n_params], t)
            start += c.n_params
        return total


class DisturbanceKind(ChoiceEnum):
    """The names of the disturbances in the plain form of :func:`from_spec`."""

    ZERO = "zero"
    SINE = "sine"
    RANDOM = "random"
    STEP = "step"


_KINDS = {
    DisturbanceKind.ZERO: ZeroDisturbance,
    DisturbanceKind.SINE: SineDisturbance,
    DisturbanceKind.RANDOM: RandomDisturbance,
    DisturbanceKind.STEP: StepDisturbance,
}


def from_spec(spec: Any) -> Disturbance:
    """A disturbance from its plain form: a :class:`Disturbance` as it is; ``{kind: {field: value}}``
    with one kind of :class:`DisturbanceKind` (``{"random": {"bound": 0.8}}`` is
    ``RandomDisturbance(bound=0.8)``, ``{"zero": {}}`` no disturbance); a list of forms, their sum.

    Raises:
        ValueError: for any other form or an unknown kind; a field's own check names a bad field.
    """
    if all(hasattr(spec, n) for n in ("sample", "evaluate")):
        return spec  # a disturbance, or an object of the same protocol (Scenario checks it)
    if isinstance(spec, (list, tuple)) and spec:
        return SumDisturbance(tuple(from_spec(s) for s in spec))
    kinds = [k.value for k in DisturbanceKind]
    if not (isinstance(spec, Mapping) and len(spec) == 1):
        forms = f"a Disturbance, {{kind: {{field: value}}}} with kind in {kinds}, or a list of them"
        raise ValueError(f"Scenario.disturbance must be {forms}, got {spec!r}")
    ((kind, fields),) = spec.items()
    cls = _KINDS[DisturbanceKind.coerce(kind, "Scenario", "disturbance kind")]
    if not isinstance(fields, Mapping):
        raise ValueError(f"Scenario.disturbance {kind!r} must map field names to values, got {fields!r}")
    try:
        return cls(**fields)
    except TypeError:
        names = list(cls.__dataclass_fields__)
        message = f"Scenario.disturbance {kind!r}: unknown field in {sorted(fields)}; the fields are {names}"
        raise ValueError(message) from None
