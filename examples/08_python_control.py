"""08 · Linearize, then design LQR and pole placement with python-control.

What this teaches
-----------------
* ``flexjoint_gym.linearization``: the equilibrium that holds the link at any angle, the
  A and B matrices there, and the export of the plant to python-control, both linear
  (``control.StateSpace``) and nonlinear (``control.NonlinearIOSystem`` with inputs u, d).
* What the linear model says about the plant: x1/u has four poles and *no zeros* (relative
  degree 4: the torque reaches the link through two integrators and a spring), the two
  modes at 2.19 and 14.32 rad/s, and the motor's antiresonance at √(mgl/I + k/I) = 10.5 rad/s.
* Designing with the tools of a control course: ``control.lqr``, ``control.acker`` /
  ``control.place`` (pole placement), ``control.c2d`` and ``control.dlqr`` for the 10 ms
  control period. Then checking the design where it matters: on the *nonlinear* plant
  (``control.interconnect`` + ``input_output_response``) and in the environment itself.

Run::

    python examples/08_python_control.py          # ~5 s
    python examples/08_python_control.py --fast   # ~3 s

Outputs in ``--out``: ``bode.png`` (x1/u and x3/u) and ``lqr_nonlinear.png`` (the LQR held
at a tilted equilibrium, on the nonlinear model and in the env).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from example_cli import example_parser  # noqa: E402 - examples/example_cli.py, beside this script

import flexjoint_gym  # noqa: F401  (registers FlexibleJoint-v0)
from baselines.benchmark.metrics import rollout
from baselines.controllers.lqr import LQRController
from baselines.controllers.policy import ObservationPolicy
from flexjoint_gym import FlexibleJointParams
from flexjoint_gym.linearization import equilibrium, to_control_linear, to_control_nonlinear
from flexjoint_gym.references import Constant

Q = np.diag([100.0, 1.0, 1.0, 0.1])  # the same weights as baselines.controllers.lqr.DEFAULT_Q, DEFAULT_R
R = 0.01
STATES = ["x1", "x2", "x3", "x4"]


def parse_args() -> argparse.Namespace:
    p = example_parser(__doc__, "08_python_control")
    return p.parse_args()


class StateFeedback(ObservationPolicy):
    """u = u_op − K (x − x_op): a gain designed with python-control, behind the predict interface."""

    def __init__(self, K: np.ndarray, x_op: np.ndarray, u_op: float, max_torque: float):
        super().__init__(max_torque)
        self.K, self.x_op, self.u_op = (
            np.asarray(K, dtype=float).reshape(1, 4),
            np.asarray(x_op, dtype=float),
            float(u_op),
        )

    def control(self, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
        return self.u_op - (np.asarray(x, dtype=float) - self.x_op) @ self.K[0]


def main() -> None:
    import control

    from baselines.reporting import pyplot, save_figure

    plt = pyplot()

    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    p = FlexibleJointParams()

    # 1. The linear model at the hanging equilibrium.
    link = to_control_linear(p)  # output x1
    motor = control.ss(link.A, link.B, [[0.0, 0.0, 1.0, 0.0]], 0.0, inputs=["u"], outputs=["x3"], name="motor")
    print("poles of x1/u:", np.round(control.poles(link), 3) + 0.0)
    print("zeros of x1/u:", control.zeros(link), "(none: relative degree 4)")
    print("zeros of x3/u:", np.round(control.zeros(motor), 3) + 0.0, "(the motor's antiresonance)")
    # For the Bode plot, a little friction (0.05 N·m·s/rad on each side) makes the phase well defined
    # at the undamped resonances; away from the peaks the magnitudes are those of the undamped plant.
    damped = FlexibleJointParams(link_damping=0.05, motor_damping=0.05)
    link_d = to_control_linear(damped)
    motor_d = control.ss(link_d.A, link_d.B, [[0.0, 0.0, 1.0, 0.0]], 0.0, inputs=["u"], outputs=["x3"])
    omega = np.logspace(-0.5, 2.5, 600)
    plt.figure(figsize=(8, 6))
    control.bode_plot(
        [link_d, motor_d],
        omega,
        label=["x1/u (link)", "x3/u (motor)"],
        title="linearization at x = 0, damping 0.05 N·m·s/rad",
    )
    save_figure(plt.gcf(), args.out / "bode.png")

    # 2. LQR and pole placement on the linear model.
    K, _, poles = control.lqr(link, Q, R)
    print("LQR gain K =", np.round(K, 3), " closed-loop poles", np.round(poles, 2))
    print("  baselines.controllers.lqr.LQRController gives the same K:", np.allclose(K, LQRController(p).K))
    K_acker = control.acker(link.A, link.B, [-3.0] * 4)  # (s + 3)⁴, as the feedback linearization's default
    print("pole placement at (s + 3)⁴: K =", np.round(K_acker, 3))
    Kd, _, _ = control.dlqr(control.c2d(link, 0.01), Q, R)  # the env's 10 ms, zero-order hold
    print(
        "discrete LQR at 10 ms: K =",
        np.round(Kd, 3),
        " same as LQRController(dt=0.01):",
        np.allclose(Kd, LQRController(p, dt=0.01).K),
    )

    # 3. Hold the link at 1 rad: design at that equilibrium, check on the nonlinear model.
    x_op, u_op = equilibrium(p, 1.0)
    K1, _, _ = control.lqr(to_control_linear(p, x_op), Q, R)
    plant = to_control_nonlinear(p, output="state")
    lqr = control.nlsys(None, lambda t, x, y, q: u_op - K1 @ (y - x_op), inputs=STATES, outputs=["u"], name="lqr")
    loop = control.interconnect([plant, lqr], inputs=["d"], outputs=STATES)
    seconds = 3.0 if args.fast else 6.0
    T = np.linspace(0.0, seconds, int(100 * seconds) + 1)
    x0 = np.zeros(4)  # start hanging down, 1 rad away
    resp = control.input_output_response(loop, T, 0.4 * np.sin(3.0 * T), x0)
    print(
        f"equilibrium at x1 = 1 rad: x3 = {x_op[2]:.4f} rad, u = {u_op:.3f} N·m; "
        f"nonlinear model, from rest at 0: x1({seconds:g} s) = {resp.states[0, -1]:.4f} rad"
    )

    # 4. The same gain in the environment, behind predict (10 ms hold, the env's integrator).
    env = gym.make(
        "FlexibleJoint-v0",
        scenario="paper-regulation",
        reference=Constant(1.0),
        initial_state=x0,
        episode_seconds=seconds,
    )
    traj = rollout(env, StateFeedback(K1, x_op, u_op, env.unwrapped.max_torque), seed=0)
    print(
        f"in the env at 10 ms: x1({seconds:g} s) = {traj.state[-1, 0]:.4f} rad, "
        f"peak |u| = {np.max(np.abs(traj.torque)):.1f} N·m"
    )

    fig, ax = plt.subplots(figsize=(8, 3.4), constrained_layout=True)
    ax.plot(T, resp.states[0], label="nonlinear model (python-control, continuous time)")
    ax.plot(traj.t, traj.state[:, 0], "--", label="FlexibleJoint-v0 at 10 ms")
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set(xlabel="t [s]", ylabel="x1 [rad]", title="LQR designed at the equilibrium x1 = 1 rad, from rest at x1 = 0")
    ax.legend()
    save_figure(fig, args.out / "lqr_nonlinear.png")
    print(f"wrote {args.out}/bode.png and lqr_nonlinear.png")


if __name__ == "__main__":
    main()
