"""07 · Write your own controller against the ``predict`` interface.

What this teaches
-----------------
* The one interface every controller and agent in this package shares: stable-baselines3's
  ``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``.
  Anything with that method runs through ``baselines.benchmark.evaluation.evaluate`` (the one
  evaluation the benchmark uses), and SB3's own ``evaluate_policy``.
* Two ways to write one:

  1. subclass ``baselines.controllers.policy.ObservationPolicy`` and write only the control law
     ``control(x, reference) -> u`` in N·m; the base class scales and clips the action and
     handles batches of observations;
  2. write ``predict`` yourself, and use its ``state`` to carry memory between steps (here:
     the integral of the error), resetting it where ``episode_start`` is true.

* A classical design worth knowing: a PD loop on the *motor* (collocated) around the
  motor angle and torque that the reference requires (the flatness feedforward). A
  collocated PD is passive, hence stable for any positive gains, but it leaves the link's
  own mode lightly damped. Under a constant load (here a step in d at t = 3 s) a PD leaves
  a constant error; the integral term removes it.
* SB3's ``evaluate_policy`` runs your controller, the SMC and any SB3 agent alike.

Run::

    python examples/07_your_own_controller.py          # ~5 s
    python examples/07_your_own_controller.py --fast   # ~2 s

Output in ``--out``: ``your_own_controller.png`` (e1 of each controller on one episode).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from example_cli import example_parser  # noqa: E402 - examples/example_cli.py, beside this script

import flexjoint_gym  # noqa: F401  (registers FlexibleJoint-v0)
from baselines.benchmark.conditions import Condition
from baselines.benchmark.evaluation import evaluate
from baselines.controllers.policy import ObservationPolicy
from baselines.controllers.smc import SlidingModeController
from baselines.reporting import pyplot, save_figure
from flexjoint_gym import FlexibleJointParams, observation
from flexjoint_gym.disturbances import SineDisturbance, StepDisturbance


def parse_args() -> argparse.Namespace:
    p = example_parser(__doc__, "07_your_own_controller")
    return p.parse_args()


def motor_reference(params: FlexibleJointParams, reference: np.ndarray) -> tuple:
    """Motor angle x3_d, motor velocity x4_d and torque u_ff that make the link follow xd exactly.

    From x2' = f1 solved for x3, differentiated, then x4' = (k/J)(x1 − x3) + u/J solved for u
    (undamped model; baselines/controllers/lqr.py has the general version).
    """
    xd, xd1, xd2, xd3, xd4 = (reference[..., i] for i in range(5))
    a, k_i = params.gravity_coefficient, params.link_stiffness
    x3d = xd + (xd2 + a * np.sin(xd)) / k_i
    x4d = xd1 + (xd3 + a * np.cos(xd) * xd1) / k_i
    x4d_dot = xd2 + (xd4 - a * np.sin(xd) * xd1**2 + a * np.cos(xd) * xd2) / k_i
    u_ff = params.J * (x4d_dot - params.motor_stiffness * (xd - x3d))
    return x3d, x4d, u_ff


class MotorPD(ObservationPolicy):
    """Way 1: only the law. u = u_ff − kp (x3 − x3_d) − kd (x4 − x4_d)  [N·m]."""

    def __init__(self, params: FlexibleJointParams, kp: float = 200.0, kd: float = 20.0, max_torque: float = 100.0):
        super().__init__(max_torque)
        self.params, self.kp, self.kd = params, float(kp), float(kd)

    def control(self, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
        x, reference = np.asarray(x, dtype=float), np.asarray(reference, dtype=float)
        x3d, x4d, u_ff = motor_reference(self.params, reference)
        return u_ff - self.kp * (x[..., 2] - x3d) - self.kd * (x[..., 3] - x4d)


class MotorPID:
    """Way 2: ``predict`` by hand, with memory. Adds −ki ∫e1 dt to MotorPD; the integral is the ``state``."""

    def __init__(self, params: FlexibleJointParams, dt: float, ki: float = 100.0, max_torque: float = 100.0):
        self.pd = MotorPD(params, max_torque=max_torque)
        self.dt, self.ki, self.max_torque = float(dt), float(ki), float(max_torque)

    def predict(self, observation_: np.ndarray, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation_, dtype=float).reshape(-1, observation.SIZE)  # (N, 9)
        x, ref = observation.split(obs)
        integral = np.zeros(len(obs)) if state is None else np.asarray(state[0], dtype=float)
        if episode_start is not None:
            integral = np.where(np.asarray(episode_start, dtype=bool), 0.0, integral)  # a new episode forgets
        integral = integral + (x[:, 0] - ref[:, 0]) * self.dt
        u = self.pd.control(x, ref) - self.ki * integral
        action = np.clip(u / self.max_torque, -1.0, 1.0).astype(np.float32)[:, None]
        single = np.ndim(observation_) == 1
        return (action[0] if single else action), (integral,)


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    # The paper's 0.5 Hz tracking, plus a constant load from t = 3 s: d = 0.4 sin 3t + 2 [rad/s²] (J d = 2 N·m).
    load = SineDisturbance(amplitude=0.4, angular_frequency=3.0) + StepDisturbance(magnitude=2.0, time=3.0)
    loaded = Condition("paper-tracking-0.5hz with a load", "paper-tracking-0.5hz", (("disturbance", load),))
    env = loaded.make_env()
    params, dt, max_torque = env.unwrapped.params, env.unwrapped.dt, env.unwrapped.max_torque
    controllers = {
        "motor PD (way 1)": MotorPD(params, max_torque=max_torque),
        "motor PID (way 2)": MotorPID(params, dt, max_torque=max_torque),
    }

    # A quick check of the contract: one observation in, one action of shape (1,) in [-1, 1] out.
    obs, _ = env.reset(seed=0)
    for name, ctrl in controllers.items():
        action, _ = ctrl.predict(obs)
        assert action.shape == (1,) and -1.0 <= float(action[0]) <= 1.0, name

    # Run each through the one evaluation, the benchmark's: the same rollout and the same metrics.
    print(f"paper-tracking-0.5hz (xd = sin πt) with d = 0.4 sin 3t + 2·step(t − 3 s), dt = {dt * 1e3:g} ms")
    trajs = {}
    for name, ctrl in controllers.items():
        episode = evaluate(ctrl, loaded, [0], record=True)[0]
        trajs[name], m = episode.trajectory, episode.metrics
        print(
            f"  {name:>17}: RMSE e1 {m.e1_rmse:.4f} rad, steady amplitude {m.steady_amplitude:.4f} rad, "
            f"RMS u {m.torque_rms:.2f} N·m, TV of u {m.torque_tv_rate:.1f} N·m/s"
        )

    # SB3's evaluate_policy accepts any object with predict (it batches observations as (1, 9)).
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    # The SMC joins here, on the default scenario, whose disturbance respects its bound |d| <= 0.4.
    # (The load above does not: Γ = βD + ρ is sized for D = 0.4; see docs/sliding_mode_control.md.)
    track = Monitor(gym.make("FlexibleJoint-v0", scenario="tracking"))
    n = 2 if args.fast else 10
    for name, ctrl in {**controllers, "SMC, paper gains": SlidingModeController(params, max_torque=max_torque)}.items():
        mean, std = evaluate_policy(ctrl, track, n_eval_episodes=n, deterministic=True)
        print(f"  evaluate_policy on 'tracking', {n} episodes: {name:>17}: return {mean:8.1f} ± {std:.1f}")

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    for name, traj in trajs.items():
        ax.semilogy(traj.t, np.maximum(np.abs(traj.e1), 1e-6), lw=1, label=name)
    ax.set(
        xlabel="t [s]", ylabel="|e1| [rad]", title="your own controllers: 0.5 Hz tracking, a constant load from t = 3 s"
    )
    ax.axvline(3.0, color="k", lw=0.8, ls=":")
    ax.legend()
    save_figure(fig, args.out / "your_own_controller.png")
    print(f"wrote {args.out}/your_own_controller.png")


if __name__ == "__main__":
    main()
