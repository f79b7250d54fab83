"""02 · The sliding mode controller by hand, checked against baselines.controllers.smc.

What this teaches
-----------------
* The law of the paper, as corrected in ERRATA.md, written out in a dozen lines of numpy:
  the error coordinates e1..e4 (e1 and its first three derivatives along the model), the
  sliding variable σ = α1 e1 + α2 e2 + α3 e3 + e4, the drift A of σ' = A + B u + C d, and
  u = −(A + Γ sat(σ/ε) + δσ)/B.
* That this hand-written law gives the same torque as ``baselines.controllers.smc.SlidingModeController``.
* The two phases of sliding mode control, seen on the paper's regulation: *reaching* (σ is
  driven into the boundary layer |σ| < ε) and *sliding* (σ stays there, and e1 obeys the
  reduced dynamics (s + 3)³ e1 = σ), and the steady error that the boundary layer leaves:
  |e1| ≈ |σ| / |(3j + 3)³| ≈ 0.0063 rad with the paper's gains.

Run::

    python examples/02_smc_by_hand.py           # ~2 s (1 ms control period)
    python examples/02_smc_by_hand.py --fast    # < 1 s (10 ms)

Output in ``--out``: ``smc_by_hand.png`` (x1, σ with the layer ±ε, and u).
"""

from __future__ import annotations

import argparse
import math

import gymnasium as gym
import numpy as np
from example_cli import example_parser  # noqa: E402 - examples/example_cli.py, beside this script

import flexjoint_gym  # noqa: F401  (registers FlexibleJoint-v0)
from baselines.benchmark.conditions import get_condition
from baselines.benchmark.evaluation import evaluate
from baselines.controllers.smc import SlidingModeController
from baselines.reporting import pyplot, save_figure
from flexjoint_gym import FlexibleJointParams


def parse_args() -> argparse.Namespace:
    p = example_parser(__doc__, "02_smc_by_hand")
    return p.parse_args()


# The paper's gains (Section 4; ERRATA.md "The paper's settings").
ALPHA = (27.0, 27.0, 9.0)  # (s + 3)³ = s³ + 9 s² + 27 s + 27
EPSILON, DELTA, RHO, D = 0.5, 1.0, 1.0, 0.4


def smc_by_hand(obs: np.ndarray, p: FlexibleJointParams) -> tuple[float, float]:
    """The corrected SMC law (ERRATA.md, "The controller"), for the undamped plant. Returns (u, σ)."""
    x1, x2, x3, x4, xd, xd1, xd2, xd3, xd4 = (float(v) for v in obs)
    a, k_i, k_j = p.m * p.g * p.l / p.I, p.k / p.I, p.k / p.J
    f1 = -a * math.sin(x1) - k_i * (x1 - x3)  # link acceleration, eq. (6.1)
    f2 = k_j * (x1 - x3)  # motor acceleration without u, d: sign of (6.2), not (8.2)
    df1_dx1 = -a * math.cos(x1) - k_i
    f1_dot = df1_dx1 * x2 + k_i * x4  # d/dt f1 along the model
    e1, e2, e3, e4 = x1 - xd, x2 - xd1, f1 - xd2, f1_dot - xd3  # e1 and its derivatives
    a1, a2, a3 = ALPHA
    sigma = a1 * e1 + a2 * e2 + a3 * e3 + e4
    # σ' = A + B u + C d, where A collects everything but u and d (ERRATA.md items 5, 6, 9, 10):
    A = a1 * e2 + a2 * e3 + a3 * e4 + a * math.sin(x1) * x2**2 + df1_dx1 * f1 + k_i * f2 - xd4
    B = k_i / p.J  # k / (I J)
    gamma = (k_i + 0.1) * D + RHO  # Γ = β D + ρ with β = k/I + 0.1 (the paper's choice)
    sat = max(-1.0, min(1.0, sigma / EPSILON))
    return -(A + gamma * sat + DELTA * sigma) / B, sigma


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    dt = 0.01 if args.fast else 0.001
    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation", dt=dt)
    params, max_torque = env.unwrapped.params, env.unwrapped.max_torque
    smc = SlidingModeController(params, max_torque=max_torque)  # the paper's gains are the defaults
    print(smc)

    # 1. The hand-written law and the library agree, on the first observation and on random ones.
    obs, _ = env.reset(seed=0)
    u_hand, sigma0 = smc_by_hand(obs, params)
    u_lib = float(smc.control(obs[:4].astype(float), obs[4:].astype(float)))
    print(f"at x0: σ = {sigma0:.3f}, u by hand = {u_hand:.6f} N·m, baselines.controllers.smc = {u_lib:.6f} N·m")
    rng = np.random.default_rng(0)
    for _ in range(100):
        o = rng.normal(scale=[0.5, 2, 0.5, 2, 0.5, 1, 2, 5, 10])
        assert math.isclose(smc_by_hand(o, params)[0], float(smc.control(o[:4], o[4:])), rel_tol=1e-9, abs_tol=1e-9)
    print("hand-written law == SlidingModeController.control on 100 random observations")

    # 2. Run the hand-written law through the env, step by step, recording σ and u.
    t, x1, sig, u = [0.0], [float(obs[0])], [sigma0], []
    done = False
    while not done:
        torque, _ = smc_by_hand(obs, params)
        action = np.array([np.clip(torque / max_torque, -1.0, 1.0)], dtype=np.float32)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        t.append(info["time"])
        x1.append(info["state"][0])
        sig.append(smc_by_hand(obs, params)[1])
        u.append(info["torque"])
    t, x1, sig = np.array(t), np.array(x1), np.array(sig)

    # 3. The same episode through the library's one evaluation (the rollout and the metrics, σ included).
    episode = evaluate(smc, get_condition("paper-regulation").with_env(dt=dt), [0], record=True)[0]
    traj, m = episode.trajectory, episode.metrics
    print(f"max |x1(hand) − x1(library)| = {np.max(np.abs(x1 - traj.state[:, 0])):.1e} rad")
    k_layer = smc.gamma / smc.epsilon + smc.delta  # σ' = −K σ + C d inside the layer
    sigma_pred = (params.k / params.I) * D / abs(complex(k_layer, 3.0))  # d = 0.4 sin 3t
    e1_pred = sigma_pred / abs(complex(3.0, 3.0)) ** 3  # (s + 3)³ at s = 3j
    print(f"σ enters the layer at {m.sigma_entry_time:.2f} s and stays: {m.sigma_stays}")
    print(
        f"steady |σ| = {m.sigma_steady_amplitude:.3f} (predicted C·D/|K + 3j| = {sigma_pred:.3f}, K = {k_layer:.1f} /s)"
    )
    print(f"steady |e1| = {m.steady_amplitude:.4f} rad (predicted |σ|/|(3j + 3)³| = {e1_pred:.4f} rad)")
    print(f"settling time (|e1| < 0.01 rad) {m.settling_time:.2f} s, peak |u| {m.torque_peak:.2f} N·m")

    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    axes[0].plot(t, x1)
    axes[0].set(ylabel="x1 [rad]", title=f"SMC by hand, paper regulation, dt = {dt * 1e3:g} ms")
    axes[1].plot(t, sig, label="σ")
    axes[1].axhspan(-EPSILON, EPSILON, color="C2", alpha=0.2, label="boundary layer |σ| < ε")
    axes[1].set(ylabel="σ [rad/s³]", ylim=(min(-1.0, sig.min() * 1.1), 1.0))
    axes[1].legend(loc="lower right")
    axes[2].step(t[:-1], u, where="post")
    axes[2].set(ylabel="u [N·m]", xlabel="t [s]")
    save_figure(fig, args.out / "smc_by_hand.png")
    print(f"wrote {args.out}/smc_by_hand.png")


if __name__ == "__main__":
    main()
