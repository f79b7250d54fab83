r"""The model-based quantities that controllers and features compute from the nominal model.

Built on :mod:`flexjoint_gym.dynamics`: the spring, gravity and damping terms f1 and f2 come
from :func:`~flexjoint_gym.dynamics.accelerations` and are not written out again. With
a = m g l / I::

    x1' = x2
    x2' = f1 = -a sin x1 - (k/I)(x1 - x3) - (c_l/I) x2
    x3' = x4
    x4' = f2 + b u + d,   f2 = (k/J)(x1 - x3) - (c_m/J) x4,   b = 1/J

Error coordinates (docs/ERRATA.md, "The controller"; items 5 and 8): e1 = x1 - xd and its first
three time derivatives along the model::

    e2 = x2 - xd'
    e3 = f1 - xd''
    e4 = f1' - xd''',   f1' = (∂f1/∂x1) x2 + (∂f1/∂x2) f1 + (∂f1/∂x3) x4
                            = -(a cos x1 + k/I) x2 - (c_l/I) f1 + (k/I) x4

and e1'''' = w + B u + C d with the :func:`input_gain` B = k/(I J) and C = k/I::

    w = a sin(x1) x2² + (∂f1/∂x1) f1 - (c_l/I) f1' + (k/I) f2 - xd''''

The link angle is a flat output: :func:`flat_inverse` gives the motor state and the torque
that hold the model's link on a reference (the feedforward of LQR and of the RL action
designs).

Every function works on Python floats (``sin=math.sin, cos=math.cos``) and on arrays of one
broadcastable shape (``numpy.sin, numpy.cos``); ``coeffs`` is
:meth:`FlexibleJointParams.coefficients`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from flexjoint_gym.dynamics import accelerations
from flexjoint_gym.params import FlexibleJointParams

__all__ = ["error_coordinates", "flat_inverse", "input_gain", "state_and_reference"]


def error_coordinates(
    x1, x2, x3, x4, xd, xd1, xd2, xd3, xd4, coeffs: tuple, sin: Callable = np.sin, cos: Callable = np.cos
) -> tuple:
    """The errors e1..e4 and the drift w of e1'''' along the model (module docstring).

    Returns ``(e1, e2, e3, e4, w)`` with e2, e3, e4 the first three derivatives of
    e1 = x1 - xd and ``e1'''' = w + B u + C d``, B = (k/I)(1/J), C = k/I, i.e.
    ``w = f1'' - xd''''`` without its u and d terms.
    """
    a, k_i, _, _, c_l, _ = coeffs
    f1, f2 = accelerations(x1, x2, x3, x4, 0.0, 0.0, coeffs, sin)  # f2: sign of eq. (6.2) (docs/ERRATA.md item 2)
    df1_dx1 = -a * cos(x1) - k_i  # ∂f1/∂x1; ∂f1/∂x3 = k/I is constant (docs/ERRATA.md item 5)
    f1_dot = df1_dx1 * x2 - c_l * f1 + k_i * x4
    # f1'' = d/dt(∂f1/∂x1) x2 + ∂f1/∂x1 f1 - (c_l/I) f1' + (k/I) x4', with d/dt(∂f1/∂x1) = a sin(x1) x2
    # and d/dt(∂f1/∂x3) = 0 (docs/ERRATA.md item 5); x4' = f2 + b u + d gives the u and d terms.
    w = a * sin(x1) * x2 * x2 + df1_dx1 * f1 - c_l * f1_dot + k_i * f2 - xd4
    # e4 subtracts xd''' (docs/ERRATA.md item 8); the reference terms stay inside w (items 9 and 10).
    return x1 - xd, x2 - xd1, f1 - xd2, f1_dot - xd3, w


def input_gain(params: FlexibleJointParams) -> float | np.ndarray:
    """B = (k/I)(1/J) = ∂e1''''/∂u, as a float or an (N,) array."""
    coeffs = params.coefficients()
    return coeffs[1] * coeffs[3]


def flat_inverse(xd, xd1, xd2, xd3, xd4, coeffs: tuple, sin: Callable = np.sin, cos: Callable = np.cos) -> tuple:
    """The motor state and torque that keep the model's link on a reference: ``(x3, x4, u)``.

    From ``x1 = xd`` and its first four derivatives, f1 gives
    ``x3 = xd + (xd'' + a sin xd + (c_l/I) xd') / (k/I)``, its derivative gives ``x4``, and the
    motor equation gives ``u = (x4' − f2) / (1/J)`` with ``d = 0``.

    Args:
        xd, xd1, xd2, xd3, xd4: the reference and its derivatives (floats or arrays).
        coeffs: :meth:`FlexibleJointParams.coefficients`.
        sin, cos: ``math`` functions for floats, ``numpy`` ones for arrays.
    """
    a, k_i, _, b, c_l, _ = coeffs
    s, c = sin(xd), cos(xd)
    x3d = xd + (xd2 + a * s + c_l * xd1) / k_i
    x4d = xd1 + (xd3 + a * c * xd1 + c_l * xd2) / k_i
    x4d_dot = xd2 + (xd4 - a * s * xd1 * xd1 + a * c * xd2 + c_l * xd3) / k_i
    _, f2 = accelerations(xd, xd1, x3d, x4d, 0.0, 0.0, coeffs, sin)  # x4' = f2 + b u
    return x3d, x4d, (x4d_dot - f2) / b


def state_and_reference(x: np.ndarray, reference: np.ndarray) -> tuple:
    """The 9 components of (x, reference) as float64 arrays, after checking the last axes."""
    x = np.asarray(x, dtype=np.float64)
    reference = np.asarray(reference, dtype=np.float64)
    if x.ndim == 0 or x.shape[-1] != 4:
        raise ValueError(f"state_and_reference: x must have shape (4,) or (N, 4), got shape {x.shape}")
    if reference.ndim == 0 or reference.shape[-1] != 5:
        raise ValueError(
            "state_and_reference: reference must have shape (5,) or (N, 5) = (xd, xd', xd'', xd''', xd''''), "
            f"got shape {reference.shape}"
        )
    return tuple(x[..., i] for i in range(4)) + tuple(reference[..., i] for i in range(5))
