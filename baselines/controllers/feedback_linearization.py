r"""Exact feedback linearization of the flexible-joint arm, with pole placement.

The link angle x1 is a flat output of relative degree 4 (Spong 1987): its error
e1 = x1 - xd and the derivatives e2, e3, e4 (the SMC's error coordinates,
:mod:`baselines.controllers.smc`) obey

    e1'''' = w(x, xd'''') + B u + C d,    B = k/(I J),   C = k/I,

with w the drift of f1'' - xd'''' along the model (damping included). The law

    u = -(w + c3 e4 + c2 e3 + c1 e2 + c0 e1) / B

cancels w and gives the linear error dynamics

    e1'''' + c3 e1''' + c2 e1'' + c1 e1' + c0 e1 = C d,

whose characteristic polynomial s⁴ + c3 s³ + c2 s² + c1 s + c0 = Π (s - p_i) has the
requested poles. If the poles split as the roots of s³ + α3 s² + α2 s + α1 and one
real pole -λ, this is the SMC's equivalent control plus a proportional term and no
switching term: u = u_e - λσ/B, σ' = -λσ + C d. The disturbance then passes to e1
through C / Π(s - p_i), without the reaching term's rejection: this controller is
the SMC with Γ = 0.

References
----------
M. W. Spong, "Modeling and Control of Elastic Joint Robots", J. Dyn. Sys., Meas.,
Control 109(4), 1987; docs/ERRATA.md ("The controller") for the error coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from baselines.controllers.policy import DEFAULT_MAX_TORQUE, ObservationPolicy, check_params
from flexjoint_gym.model import error_coordinates, input_gain, state_and_reference
from flexjoint_gym.params import FlexibleJointParams

__all__ = ["FeedbackLinearizationController", "check_poles"]


def check_poles(poles: Sequence[complex], owner: str = "FeedbackLinearizationController") -> np.ndarray:
    """The poles as a complex (4,) array, or ValueError naming the condition they break."""
    try:
        p = np.asarray(poles, dtype=complex).reshape(-1)
    except (TypeError, ValueError):
        p = np.zeros(0, dtype=complex)
    if p.shape != (4,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{owner}.poles must be 4 finite numbers (the error dynamics have order 4), got {poles!r}")
    if np.any(p.real >= 0.0):
        raise ValueError(f"{owner}.poles must have real parts < 0, for the error to decay, got {poles!r}")
    scale = max(1.0, float(np.max(np.abs(p))))
    if not np.allclose(np.sort_complex(p), np.sort_complex(p.conj()), rtol=0.0, atol=1e-12 * scale):
        raise ValueError(f"{owner}.poles must come in conjugate pairs when complex (the gains are real), got {poles!r}")
    return p


class FeedbackLinearizationController(ObservationPolicy):
    r"""Exact feedback linearization with pole placement of the tracking error.

    .. math:: u = -\frac{I J}{k}\left(w + c_3 e_4 + c_2 e_3 + c_1 e_2 + c_0 e_1\right)

    gives :math:`e_1^{(4)} + c_3 e_1^{(3)} + c_2 \ddot e_1 + c_1 \dot e_1 + c_0 e_1 = (k/I) d`
    with :math:`s^4 + c_3 s^3 + c_2 s^2 + c_1 s + c_0 = \prod_i (s - p_i)`; :math:`e_i`
    and :math:`w` are as in :mod:`baselines.controllers.smc` (module docstring of this module for
    the equations). With the default poles (-3, -3, -3, -3) it equals the SMC's
    :math:`u_e - 3σ/B` for α = (27, 27, 9), i.e. the SMC without its switching term.

    Gain conditions: four finite poles with negative real parts, complex ones in
    conjugate pairs. The cancellation is exact only for the nominal model.

    Parameters
    ----------
    params : FlexibleJointParams
        Nominal model (fields may be (N,) arrays for a batch of plants).
    poles : sequence of 4 numbers
        Closed-loop poles of the error dynamics [1/s].
    max_torque : float
        Torque [N·m] that the normalized action ±1 stands for.
    """

    def __init__(
        self,
        params: FlexibleJointParams = FlexibleJointParams(),  # noqa: B008 - frozen, immutable
        poles: Sequence[complex] = (-3.0, -3.0, -3.0, -3.0),
        max_torque: float = DEFAULT_MAX_TORQUE,
    ) -> None:
        super().__init__(max_torque)
        self._params = check_params(params, type(self).__name__)
        self._poles = check_poles(poles, type(self).__name__)
        # np.poly gives [1, c3, c2, c1, c0]; conjugate pairs make it real up to rounding.
        c = np.real(np.poly(self._poles))
        self._c = (float(c[4]), float(c[3]), float(c[2]), float(c[1]))  # (c0, c1, c2, c3)
        self._coeffs = params.coefficients()
        self._inv_B = 1.0 / input_gain(params)
        self._scalar_model = params.batch_size is None

    @property
    def params(self) -> FlexibleJointParams:
        """The nominal model."""
        return self._params

    @property
    def poles(self) -> np.ndarray:
        """The closed-loop poles of the error dynamics (complex, shape (4,))."""
        return self._poles.copy()

    @property
    def coefficients(self) -> tuple[float, float, float, float]:
        """(c0, c1, c2, c3) of s⁴ + c3 s³ + c2 s² + c1 s + c0."""
        return self._c

    def __repr__(self) -> str:
        return f"{type(self).__name__}(poles={self._poles.tolist()}, max_torque={self.max_torque})"

    def _law(self, x1, x2, x3, x4, xd, xd1, xd2, xd3, xd4, sin, cos):
        e1, e2, e3, e4, w = error_coordinates(x1, x2, x3, x4, xd, xd1, xd2, xd3, xd4, self._coeffs, sin, cos)
        c0, c1, c2, c3 = self._c
        return -(w + c3 * e4 + c2 * e3 + c1 * e2 + c0 * e1) * self._inv_B

    def control(self, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Motor torque [N·m] for x ((4,) or (N, 4)) and reference ((5,) or (N, 5)); scalar or (N,)."""
        return self._law(*state_and_reference(x, reference), np.sin, np.cos)

    def control_values(self, values: list[float]) -> float:
        if not self._scalar_model:
            return super().control_values(values)
        return self._law(*values, math.sin, math.cos)
