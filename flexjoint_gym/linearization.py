"""Equilibria and linearization of the flexible-joint arm, and their export to python-control.

The plant (:mod:`flexjoint_gym.dynamics`), with a = m g l / I::

    x1' = x2
    x2' = -a sin x1 - (k/I)(x1 - x3) - (c_l/I) x2
    x3' = x4
    x4' =  (k/J)(x1 - x3) + u/J - (c_m/J) x4 + d

**Equilibria.** For every link angle x1 there is exactly one equilibrium: the spring must
carry the link's weight, (k/I)(x3 - x1) = a sin x1, and the motor torque must hold the
spring, u = k (x3 - x1). So (:func:`equilibrium`)::

    x_op = (x1, 0, x1 + (m g l / k) sin x1, 0),    u_op = m g l sin x1.

**Linearization.** Near (x_op, u_op), x' ≈ A (x - x_op) + B (u - u_op) with::

        [        0            1       0     0    ]        [  0  ]
    A = [ -a cos x1 - k/I   -c_l/I   k/I    0    ],   B = [  0  ]
        [        0            0       0     1    ]        [  0  ]
        [       k/J           0     -k/J  -c_m/J ]        [ 1/J ]

The gravity term a cos x1 is the only place where the operating point enters: the link
hanging down (x1 = 0) adds stiffness, the link upright (x1 = π) removes it. The disturbance
enters as B: d acts on x4' exactly as u/J does.

**python-control.** :func:`to_control_linear` returns the linearization as a
``control.StateSpace`` (for ``control.lqr``, ``control.place``, ``control.bode_plot``, ...),
and :func:`to_control_nonlinear` returns the full nonlinear plant as a
``control.NonlinearIOSystem`` with inputs ``u`` [N·m] and ``d`` [rad/s²], whose update
function is :func:`flexjoint_gym.dynamics.state_derivative` (or, with ``dt``, one
control period of :func:`flexjoint_gym.dynamics.integrate`, as the environment steps).
python-control is an optional dependency (``pip install control``), imported only when an
export is called; :func:`equilibrium` and :func:`linearize` need numpy alone.

Example: LQR at a tilted equilibrium, designed on the linear model and checked on the
nonlinear one (``examples/08_python_control.py`` does this and more)::

    import control, numpy as np
    from flexjoint_gym import FlexibleJointParams
    from flexjoint_gym.linearization import equilibrium, to_control_linear, to_control_nonlinear

    p = FlexibleJointParams()
    x_op, u_op = equilibrium(p, 0.5)                    # hold the link at 0.5 rad
    K, _, poles = control.lqr(to_control_linear(p, x_op), np.diag([100, 1, 1, 0.1]), 0.01)
    plant = to_control_nonlinear(p, output="state")
    lqr = control.nlsys(None, lambda t, x, y, q: u_op - K @ (y - x_op),
                        inputs=["x1", "x2", "x3", "x4"], outputs=["u"], name="lqr")
    loop = control.interconnect([plant, lqr], inputs=["d"], outputs=["x1", "x2", "x3", "x4"])
    T = np.linspace(0.0, 5.0, 501)
    resp = control.input_output_response(loop, T, 0.0, x_op + [0.3, 0.0, 0.0, 0.0])
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from flexjoint_gym import dynamics
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.validation import check_count, check_instance, check_real, check_state

__all__ = [
    "INPUT_NAMES",
    "STATE_NAMES",
    "Output",
    "equilibrium",
    "equilibrium_torque",
    "linearize",
    "to_control_linear",
    "to_control_nonlinear",
]

#: Names of the states, as python-control systems label them.
STATE_NAMES = ("x1", "x2", "x3", "x4")
#: Names of the inputs of :func:`to_control_nonlinear`: torque [N·m] and disturbance [rad/s²].
INPUT_NAMES = ("u", "d")

#: |x'| below this (relative to the size of the terms) counts as an equilibrium.
_EQUILIBRIUM_TOLERANCE = 1e-9


class Output(ChoiceEnum):
    """What an exported system outputs."""

    #: The link angle x1 [rad] alone: the controlled output (relative degree 4).
    LINK_ANGLE = "x1"
    #: The full state (x1, x2, x3, x4): for state feedback (LQR, pole placement).
    STATE = "state"


def check_scalar_params(owner: str, params: FlexibleJointParams) -> FlexibleJointParams:
    """``params`` if it is one plant (a :class:`FlexibleJointParams` of scalars), else TypeError or ValueError."""
    check_instance(owner, "params", params, FlexibleJointParams)
    if params.batch_size is not None:
        raise ValueError(f"{owner}.params must hold scalars (one plant), got array fields (a batch)")
    return params


def equilibrium(params: FlexibleJointParams, x1: float) -> tuple[np.ndarray, float]:
    """The equilibrium that holds the link at angle ``x1``, and the torque that holds it.

    Returns ``(x_op, u_op)`` with ``x_op = (x1, 0, x1 + (m g l / k) sin x1, 0)`` [rad, rad/s,
    rad, rad/s] and ``u_op = m g l sin x1`` [N·m]: the spring twist carries the link's weight
    and the motor holds the spring. Damping does not enter (both velocities are 0).
    """
    p = check_scalar_params("equilibrium", params)
    x1 = check_real("equilibrium", "x1", x1)
    mgl = float(p.m * p.g * p.l)
    x_op = np.array([x1, 0.0, x1 + mgl / float(p.k) * math.sin(x1), 0.0])
    return x_op, mgl * math.sin(x1)


def equilibrium_torque(params: FlexibleJointParams, x_op: Sequence[float]) -> float:
    """The torque u_op that makes ``x_op`` an equilibrium, or ValueError if no torque does.

    ``x_op`` is an equilibrium only if both velocities are 0 and the spring carries the link's
    weight, k (x3 - x1) = m g l sin x1 (see :func:`equilibrium`); then u_op = k (x3 - x1).
    """
    p = check_scalar_params("equilibrium_torque", params)
    x = check_state("equilibrium_torque", "x_op", x_op)
    u_op = float(p.k) * (x[2] - x[0])
    residual = dynamics.state_derivative(x, u_op, 0.0, p)
    scale = float(p.k) * (abs(x[2] - x[0]) + 1.0) / min(float(p.I), float(p.J))
    if np.max(np.abs(residual)) > _EQUILIBRIUM_TOLERANCE * scale:
        x_eq, u_eq = equilibrium(p, x[0])
        raise ValueError(
            f"x_op = {x.tolist()} is not an equilibrium (x' = {residual.tolist()} for every torque); "
            f"the equilibrium with x1 = {x[0]:g} is x_op = {x_eq.tolist()} with u_op = {u_eq:g} N·m "
            "(flexjoint_gym.linearization.equilibrium)"
        )
    return u_op


def linearize(
    params: FlexibleJointParams,
    x_op: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    u_op: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``A = ∂f/∂x`` (4×4) and ``B = ∂f/∂u`` (4×1) of x' = f(x, u, d) at (x_op, u_op, d = 0).

    x' ≈ f(x_op, u_op) + A (x − x_op) + B (u − u_op); the first term is 0 at an equilibrium
    (:func:`equilibrium`). The plant is affine in u, so A and B do not depend on ``u_op``; it
    is accepted, and checked to be finite, so that the call reads like the textbook's. This is
    :func:`flexjoint_gym.dynamics.linearize`; the formulas are in the module docstring.
    """
    p = check_scalar_params("linearize", params)
    x = check_state("linearize", "x_op", x_op)
    check_real("linearize", "u_op", u_op)
    return dynamics.linearize(p, x)


def _output_matrices(output: Output, n_inputs: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    if output is Output.LINK_ANGLE:
        return np.array([[1.0, 0.0, 0.0, 0.0]]), np.zeros((1, n_inputs)), ["x1"]
    return np.eye(4), np.zeros((4, n_inputs)), list(STATE_NAMES)


def _import_control():
    try:
        import control
    except ImportError as err:
        raise ImportError("flexjoint_gym.linearization's export needs python-control: pip install control") from err
    return control


def to_control_linear(
    params: FlexibleJointParams,
    x_op: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    *,
    output: Output | str = Output.LINK_ANGLE,
    disturbance: bool = False,
    name: str = "flexjoint_linear",
) -> Any:
    """The linearization at the equilibrium ``x_op`` as a continuous-time ``control.StateSpace``.

    The states, inputs and outputs are *deviations* from the operating point: x − x_op and
    u − u_op, with u_op = :func:`equilibrium_torque` (0 at the hanging equilibrium x_op = 0).

    Parameters
    ----------
    params : FlexibleJointParams
        One plant (scalar fields).
    x_op : 4 numbers
        An equilibrium (:func:`equilibrium` gives the one for a link angle); anything else
        raises ValueError, because the linearization elsewhere has an affine term.
    output : Output or {"x1", "state"}
        ``"x1"`` for the link angle (e.g. ``control.bode_plot``), ``"state"`` for state feedback
        (``control.lqr``, ``control.place`` need only A and B, either works).
    disturbance : bool
        Add ``d`` [rad/s²] as a second input (column [0, 0, 0, 1] of B).
    name : str
        The system's name in python-control.
    """
    control = _import_control()
    p = check_scalar_params("to_control_linear", params)
    out = Output.coerce(output, "to_control_linear", "output")
    u_op = equilibrium_torque(p, x_op)
    A, B = linearize(p, x_op, u_op)
    inputs = ["u"]
    if disturbance:
        B = np.hstack([B, [[0.0], [0.0], [0.0], [1.0]]])
        inputs.append("d")
    C, D, outputs = _output_matrices(out, B.shape[1])
    return control.ss(A, B, C, D, states=list(STATE_NAMES), inputs=inputs, outputs=outputs, name=name)


def to_control_nonlinear(
    params: FlexibleJointParams,
    dt: float | None = None,
    *,
    output: Output | str = Output.LINK_ANGLE,
    substeps: int = 2,
    name: str = "flexjoint",
) -> Any:
    """The nonlinear plant as a ``control.NonlinearIOSystem`` with inputs ``u``, ``d``.

    States ``x1..x4`` [rad, rad/s, rad, rad/s]; inputs ``u`` (motor torque [N·m]) and ``d``
    (disturbance on the motor acceleration [rad/s²]); output ``x1`` or the full state.

    * ``dt=None``: continuous time, x' = :func:`flexjoint_gym.dynamics.state_derivative`.
    * ``dt`` given: discrete time with period ``dt`` [s], as the environment steps: u and d
      are held over the period and the state is advanced by ``substeps`` RK4 steps
      (:func:`flexjoint_gym.dynamics.integrate`).

    The physical parameters are also python-control *parameters*: the system's default
    ``params`` dict holds every field of ``params`` (``m, k, l, g, I, J, link_damping,
    motor_damping``), and ``control.input_output_response(sys, T, U, X0, params={"k": 60.0})``
    simulates a plant with another stiffness, e.g. for a robustness study.
    """
    control = _import_control()
    base = check_scalar_params("to_control_nonlinear", params)
    out = Output.coerce(output, "to_control_nonlinear", "output")
    defaults = {f.name: float(getattr(base, f.name)) for f in dataclasses.fields(base)}
    cache: dict[tuple, FlexibleJointParams] = {}

    def plant(p: dict | None) -> FlexibleJointParams:
        key = tuple(sorted((p or {}).items()))
        if key not in cache:
            cache[key] = base.replace(**{k: v for k, v in key if k in defaults}) if key else base
            unknown = [k for k, _ in key if k not in defaults]
            if unknown:
                valid = sorted(defaults)
                raise ValueError(f"to_control_nonlinear: unknown parameter(s) {unknown}; the parameters are {valid}")
        return cache[key]

    if out is Output.LINK_ANGLE:
        outputs: list[str] = ["x1"]

        def outfcn(t, x, u, p):
            return x[:1]
    else:
        outputs = list(STATE_NAMES)

        def outfcn(t, x, u, p):
            return x

    if dt is None:

        def updfcn(t, x, u, p):
            return dynamics.state_derivative(x, u[0], u[1], plant(p))

        time_base: Any = 0
    else:
        dt = check_real("to_control_nonlinear", "dt", dt, low=0.0, strict=True)
        substeps = check_count("to_control_nonlinear", "substeps", substeps)
        n_stages = 2 * substeps + 1

        def updfcn(t, x, u, p):
            coeffs = plant(p).coefficients()
            d = float(u[1])
            nxt = dynamics.integrate(
                tuple(float(v) for v in x), float(u[0]), [d] * n_stages, dt, substeps, coeffs, math.sin
            )
            return np.array(nxt)

        time_base = dt

    return control.nlsys(
        updfcn,
        outfcn,
        inputs=list(INPUT_NAMES),
        outputs=outputs,
        states=list(STATE_NAMES),
        params=defaults,
        dt=time_base,
        name=name,
    )
