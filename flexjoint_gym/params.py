"""Physical parameters of the single-link flexible-joint arm (Spong model).

The defaults are Table 1 ("model 1") of the paper. Derived quantities are
properties, so they can never go stale when a field is replaced.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from flexjoint_gym.validation import check_real_array

__all__ = ["FlexibleJointParams", "PlantCoefficients", "Scalar"]

#: A scalar, or one value per environment of a batch (shape ``(N,)``).
Scalar = float | np.ndarray

_POSITIVE_FIELDS = ("m", "k", "l", "g", "I", "J")
_NONNEGATIVE_FIELDS = ("link_damping", "motor_damping")


class PlantCoefficients(NamedTuple):
    """The coefficients of the state equations (:mod:`flexjoint_gym.dynamics`), one form.

    Each is a float, or an ``(N,)`` array for a batch of plants; the dampings are numbers
    (0.0 for the paper's undamped plant), never ``None``. Computed once per episode by
    :meth:`FlexibleJointParams.coefficients`, so that the integrator's inner loop does no
    division.
    """

    a: Scalar  #: m g l / I [1/s²], gravity
    k_i: Scalar  #: k / I [1/s²], the spring on the link
    k_j: Scalar  #: k / J [1/s²], the spring on the motor
    b: Scalar  #: 1 / J [1/(kg·m²)], the input gain
    c_l: Scalar  #: c_l / I [1/s], the link damping
    c_m: Scalar  #: c_m / J [1/s], the motor damping

    @property
    def damped(self) -> bool:
        """Whether either damping is nonzero (anywhere in a batch).

        The integrator skips the damping terms of an undamped plant (a sixth of the
        arithmetic of a step); the environments decide this once per episode.
        """
        return bool(np.any(self.c_l)) or bool(np.any(self.c_m))


@dataclass(frozen=True)
class FlexibleJointParams:
    """Parameters of the flexible-joint arm, in SI units.

    Every field is a scalar, or a ``(N,)`` array for a batch of plants (domain
    randomization in the vector environment). Values are validated on
    construction: a non-positive or non-finite physical constant, a negative
    damping, a bool, a string, a complex number or an empty array raises
    :class:`ValueError` naming the field and the value. Scalars are stored as floats,
    arrays (and lists) as read-only float64 ``(N,)`` arrays.

    Attributes:
        m: link mass [kg].
        k: joint (spring) stiffness [N·m/rad].
        l: distance from the joint axis to the link's centre of mass [m].
        g: gravitational acceleration [m/s²].
        I: link inertia about the joint axis [kg·m²].
        J: motor rotor inertia [kg·m²].
        link_damping: viscous friction on the link, c_l [N·m·s/rad] (0 in the paper).
        motor_damping: viscous friction on the motor, c_m [N·m·s/rad] (0 in the paper).
    """

    m: Scalar = 1.0
    k: Scalar = 100.0
    l: Scalar = 1.0  # noqa: E741 - the textbook symbol
    g: Scalar = 9.8
    I: Scalar = 1.0  # noqa: E741 - the textbook symbol
    J: Scalar = 1.0
    link_damping: Scalar = 0.0
    motor_damping: Scalar = 0.0

    def __post_init__(self) -> None:
        # Each field is validated and stored normalized: a float, or a read-only float64 (N,) array
        # (a list becomes an array, so that the derived properties never meet a list).
        for name in _POSITIVE_FIELDS + _NONNEGATIVE_FIELDS:
            strict = name in _POSITIVE_FIELDS
            arr = check_real_array("FlexibleJointParams", name, getattr(self, name), low=0.0, strict=strict, max_ndim=1)
            if arr.ndim == 0:
                value = float(arr)
            else:
                value = arr.copy()
                value.flags.writeable = False
            object.__setattr__(self, name, value)
        lengths = {f.name: np.size(getattr(self, f.name)) for f in dataclasses.fields(self)}
        arrays = {name: n for name, n in lengths.items() if n != 1}
        if len(set(arrays.values())) > 1:
            first, *others = arrays
            odd = next(name for name in others if arrays[name] != arrays[first])
            raise ValueError(
                f"FlexibleJointParams.{odd} must have the length of the other array fields "
                f"({first}: {arrays[first]}), got {arrays[odd]}"
            )

    # -- derived coefficients of the state equations -------------------------------------
    @property
    def gravity_coefficient(self) -> Scalar:
        """m g l / I [1/s²]: gravity torque per unit sin(x1), divided by the link inertia."""
        return self.m * self.g * self.l / self.I

    @property
    def link_stiffness(self) -> Scalar:
        """k / I [1/s²]."""
        return self.k / self.I

    @property
    def motor_stiffness(self) -> Scalar:
        """k / J [1/s²]."""
        return self.k / self.J

    @property
    def input_gain(self) -> Scalar:
        """b = 1 / J [1/(kg·m²)]: motor acceleration per unit torque."""
        return 1.0 / self.J

    @property
    def batch_size(self) -> int | None:
        """``N`` if any field is an array, else ``None``."""
        sizes = {np.size(getattr(self, f.name)) for f in dataclasses.fields(self) if np.ndim(getattr(self, f.name))}
        return sizes.pop() if sizes else None

    def coefficients(self) -> PlantCoefficients:
        """The coefficients used by :func:`flexjoint_gym.dynamics.derivatives`.

        ``PlantCoefficients(m g l / I, k / I, k / J, 1 / J, c_l / I, c_m / J)``, floats, or
        ``(N,)`` arrays when a field is an array.
        """
        if self.batch_size is None:
            return PlantCoefficients(
                float(self.gravity_coefficient),
                float(self.link_stiffness),
                float(self.motor_stiffness),
                float(self.input_gain),
                float(self.link_damping) / float(self.I),
                float(self.motor_damping) / float(self.J),
            )
        n = self.batch_size
        as_arr = lambda v: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()  # noqa: E731
        return PlantCoefficients(
            as_arr(self.gravity_coefficient),
            as_arr(self.link_stiffness),
            as_arr(self.motor_stiffness),
            as_arr(self.input_gain),
            as_arr(np.asarray(self.link_damping) / np.asarray(self.I)),
            as_arr(np.asarray(self.motor_damping) / np.asarray(self.J)),
        )

    @property
    def natural_frequencies(self) -> tuple[float, float]:
        """Undamped natural frequencies of the linearization at x = 0 [rad/s], low then high.

        Roots of ω⁴ − (a + kI + kJ) ω² + a kJ = 0 with a = m g l / I, kI = k / I, kJ = k / J.
        For the Table 1 values: 2.186 and 14.319 rad/s.
        """
        a, ki, kj = (float(np.mean(v)) for v in (self.gravity_coefficient, self.link_stiffness, self.motor_stiffness))
        s = a + ki + kj
        disc = math.sqrt(s * s - 4.0 * a * kj)
        return math.sqrt((s - disc) / 2.0), math.sqrt((s + disc) / 2.0)

    def replace(self, **changes: Scalar) -> FlexibleJointParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def scaled(self, **factors: float) -> FlexibleJointParams:
        """A copy with fields multiplied by the given factors, e.g. ``scaled(k=0.8)``."""
        return dataclasses.replace(self, **{name: getattr(self, name) * f for name, f in factors.items()})
