"""The actuator and the sensors of a real arm: the torque the motor delivers, what the encoders read.

Each effect is a field of :class:`~flexjoint_gym.scenarios.Scenario` and a keyword of
``gym.make("FlexibleJoint-v0", ...)``, off by default (docs/model.md, "Non-idealities of a real
arm"). Coulomb friction is part of the equations of motion (:mod:`flexjoint_gym.dynamics`); the
rest is here, as pure functions of numpy arrays (the vector env) or numpy scalars (the single
env), which both environments call with the same operations, so that they stay bit-identical:

* the actuator, between the commanded torque and the torque on the rotor. The command reaches it
  ``input_delay`` control periods late (zero before that), and the torque follows it through
  ``u' = clip((u_c − u) / τ, −R, R)``: a first-order lag of time constant τ = ``torque_lag``
  whose rate is limited to R = ``torque_slew_rate``. The command is held over a period, so the
  torque has a closed form, which :func:`actuator_torque` evaluates at each RK4 stage time: the
  integration of the lag and of the slew limit is exact.
* the sensors: incremental encoders on the link and the motor with ``encoder_counts`` counts per
  revolution, zeroed with the arm hanging at rest, read ``q · floor(x / q)``, q = 2π / counts
  (:func:`quantize`); with ``velocity_measurement="backward-difference"`` the observed velocities are
  the backward differences of the read angles, ``(θ̂_k − θ̂_{k−1}) / dt``, 0 at a reset
  (:func:`measure`).
"""

from __future__ import annotations

import math

import numpy as np

from flexjoint_gym.enums import ChoiceEnum

__all__ = ["VelocityMeasurement", "actuator_torque", "actuator_torque_per_lag", "measure", "quantize"]

TWO_PI = 2.0 * math.pi


class VelocityMeasurement(ChoiceEnum):
    """Where the observed velocities x2, x4 come from."""

    EXACT = "exact"  #: the true velocities (plus ``observation_noise``)
    BACKWARD_DIFFERENCE = "backward-difference"  #: (θ̂_k − θ̂_{k−1}) / dt of the read angles


def actuator_torque(u0, command, s: float, lag: float, slew_rate: float):
    """The torque ``u(s)`` [N·m] a time ``s`` [s] after ``u(0) = u0``, the command held at ``command``.

    The solution of ``u' = clip((command − u) / lag, −slew_rate, slew_rate)``: with ``lag = 0`` a
    ramp at ``slew_rate`` that stops at the command; with ``slew_rate = inf`` the exponential
    ``command − (command − u0) e^(−s/lag)``; with both, a ramp while the error exceeds
    ``slew_rate · lag``, then the exponential from there. ``u0`` and ``command`` are numpy arrays or
    scalars of one shape; ``s >= 0``, ``lag >= 0`` and ``slew_rate > 0`` are floats.
    """
    if s == 0.0:
        return u0
    error = command - u0
    if math.isinf(slew_rate):  # the first-order lag alone (lag > 0: the caller skips the ideal actuator)
        return command - error * math.exp(-s / lag)
    size, sign = np.abs(error), np.sign(error)
    if lag == 0.0:  # the slew limit alone
        return command - sign * np.maximum(size - slew_rate * s, 0.0)
    band = slew_rate * lag  # below this error the lag's rate is within the limit
    ramp_time = np.maximum(size - band, 0.0) / slew_rate
    ramp = size - slew_rate * s
    decay = np.minimum(size, band) * np.exp(-np.maximum(s - ramp_time, 0.0) / lag)
    return command - sign * np.where(s <= ramp_time, ramp, decay)


def actuator_torque_per_lag(u0, command, s: float, lag, slew_rate: float):
    """:func:`actuator_torque` with a lag per copy (``lag`` a numpy array, or a numpy scalar, >= 0).

    Where ``lag`` is 0 and the rate unlimited, the torque is the command at once, at every stage
    time (``s = 0`` included), as the held torque of an ideal actuator. Both environments call it
    when the lag is drawn per episode (:class:`~flexjoint_gym.scenarios.EffectRandomization`).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if math.isinf(slew_rate):
            if s == 0.0:
                return np.where(lag > 0.0, u0, command)
            return np.where(lag > 0.0, command - (command - u0) * np.exp(-s / lag), command)
        if s == 0.0:
            return u0
        error = command - u0
        size, sign = np.abs(error), np.sign(error)
        band = slew_rate * lag  # below this error the lag's rate is within the limit (0: a ramp to the command)
        ramp_time = np.maximum(size - band, 0.0) / slew_rate
        ramp = size - slew_rate * s
        decay = np.where(lag > 0.0, np.minimum(size, band) * np.exp(-np.maximum(s - ramp_time, 0.0) / lag), 0.0)
        return command - sign * np.where(s <= ramp_time, ramp, decay)


def quantize(angle, counts):
    """What an encoder of ``counts`` counts per revolution, zeroed at 0, reads of ``angle`` [rad].

    ``q floor(angle / q)``, q = 2π / counts: the edges passed, from the reading 0 at angle 0.
    ``counts`` may be an array, one resolution per copy, where 0 reads the angle exactly.
    """
    if np.ndim(counts):
        with np.errstate(divide="ignore", invalid="ignore"):
            q = TWO_PI / counts
            return np.where(counts > 0, np.floor(angle / q) * q, angle)
    q = TWO_PI / counts
    return np.floor(angle / q) * q


def measure(angles: tuple, velocities: tuple, previous: tuple | None, counts: int, dt: float, backward: bool):
    """The measured ``(x1, x2, x3, x4)`` from the (noisy) angles and velocities, and the read angles.

    Args:
        angles: ``(x1, x3)`` [rad], the true angles plus their observation noise.
        velocities: ``(x2, x4)`` [rad/s], the true velocities plus their observation noise.
        previous: the read angles of the previous step ``(θ̂1, θ̂3)``, or None at a reset (where an
            entry is NaN, that copy was reset: its velocity estimate is 0).
        counts: encoder counts per revolution (0: the angles are read exactly), or an array of
            them, one per copy.
        dt: control period [s].
        backward: whether the velocities are the backward differences of the read angles.

    Returns:
        ``((x̂1, x̂2, x̂3, x̂4), (θ̂1, θ̂3))``.
    """
    read = tuple(quantize(a, counts) for a in angles) if np.ndim(counts) or counts else tuple(angles)
    if not backward:
        return (read[0], velocities[0], read[1], velocities[1]), read
    if previous is None:
        previous = read
    else:
        previous = tuple(np.where(np.isnan(p), r, p) for p, r in zip(previous, read, strict=True))
    rate = tuple((r - p) / dt for r, p in zip(read, previous, strict=True))
    return (read[0], rate[0], read[1], rate[1]), read
