"""06 · Robustness: parameter mismatch and measurement noise.

What this teaches
-----------------
* **Model mismatch.** Every model-based controller is computed from a *nominal* model. Here
  the plant's joint stiffness k is 0.6 to 1.4 times the nominal 100 N·m/rad while the
  controllers keep k = 100. The SMC's law divides by B = k/(I J) and cancels the drift with
  the nominal k; its reaching term Γ = βD + ρ was sized for the disturbance only, so a large
  mismatch can overwhelm it (at k × 0.6 the paper's gains run away).
* **Measurement noise.** The SMC differentiates the state through the model: e4 = ḟ1 contains
  (k/I) x4 and e3 contains (k/I)(x1 − x3), so noise on the angles is amplified by k/I = 100
  and by α. Noise on the observation shows up as torque chattering (total variation of u).
* How to run such a study: build each controller once from the nominal env, then run it on
  perturbed envs (``gym.make(..., params=...)`` or ``observation_noise=...``), through the
  same rollout and metrics.

The agent of example 04 joins the study if it exists (``--agent``).

Run::

    python examples/06_robustness.py          # ~25 s
    python examples/06_robustness.py --fast   # ~5 s

Output in ``--out``: ``robustness.png`` (steady RMSE against the stiffness factor, and
RMSE and torque variation against the noise level) and ``robustness.csv``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from _cli import example_parser  # noqa: E402 - examples/_cli.py, beside this script

import flexjoint_gym  # noqa: F401  (registers FlexibleJoint-v0)
from baselines.benchmark.compare import POLICIES
from baselines.benchmark.metrics import episode_metrics, rollout
from baselines.rl.agents import AgentPolicy
from flexjoint_gym import FlexibleJointParams

EXAMPLES = Path(__file__).resolve().parent
NOMINAL = FlexibleJointParams()  # Table 1 of the paper


def parse_args() -> argparse.Namespace:
    p = example_parser(__doc__, "06_robustness")
    p.add_argument(
        "--agent", type=Path, default=EXAMPLES / "out" / "04_train_ppo", help="folder with model.zip and manifest.json"
    )
    p.add_argument("--seeds", type=int, default=None, help="episodes per point (default 5, fast 1)")
    return p.parse_args()


def score(policy, env_kwargs: dict, seeds: range) -> dict[str, float]:
    """Median steady RMSE, RMSE and TV of u over ``seeds`` on the tracking scenario; NaN if any diverged."""
    env = gym.make("FlexibleJoint-v0", scenario="tracking", **env_kwargs)
    rows = [episode_metrics(rollout(env, policy, seed), transient_time=5.0) for seed in seeds]
    env.close()
    diverged = sum(r.terminated for r in rows)  # a run-away episode fails the whole point
    keys = ("e1_rmse_after", "e1_rmse", "torque_tv_rate")
    med = {k: math.nan if diverged else float(np.median([getattr(r, k) for r in rows])) for k in keys}
    return {**med, "diverged": diverged}


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = range(args.seeds or (1 if args.fast else 5))
    k_factors = (0.6, 1.4) if args.fast else (0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.4)
    noise_levels = (1e-3,) if args.fast else (0.0, 1e-4, 3e-4, 1e-3, 3e-3)

    nominal_env = gym.make("FlexibleJoint-v0", scenario="tracking")  # the controllers read it once
    policies = {name: POLICIES[name](nominal_env) for name in ("smc-paper", "smc-tuned", "lqr", "feedback-lin")}
    if (args.agent / "manifest.json").is_file():
        policies["ppo (example 04)"] = AgentPolicy.load(args.agent)
    print("policies:", ", ".join(policies))

    rows = []
    print("\nstiffness mismatch: plant k = factor × 100 N·m/rad, controllers keep k = 100")
    print(
        f"{'policy':>18} "
        + " ".join(f"{f:>9g}" for f in k_factors)
        + "   (steady RMSE e1 [rad], t > 5 s; 'div' = ran away)"
    )
    for name, policy in policies.items():
        cells = []
        for f in k_factors:
            s = score(policy, {"params": NOMINAL.scaled(k=f)}, seeds)
            rows.append({"policy": name, "study": "k_factor", "value": f, **s})
            cells.append(f"{'div':>9}" if s["diverged"] else f"{s['e1_rmse_after']:>9.2e}")
        print(f"{name:>18} " + " ".join(cells), flush=True)

    print("\nobservation noise: std σ_n on x1, x3 [rad] and 10 σ_n on x2, x4 [rad/s]")
    print(
        f"{'policy':>18} " + " ".join(f"{n:>17g}" for n in noise_levels) + "   (steady RMSE e1 [rad] / TV of u [N·m/s])"
    )
    for name, policy in policies.items():
        cells = []
        for n in noise_levels:
            s = score(policy, {"observation_noise": (n, 10 * n, n, 10 * n)}, seeds)
            rows.append({"policy": name, "study": "noise", "value": n, **s})
            cells.append(
                f"{'div':>17}" if s["diverged"] else f"{s['e1_rmse_after']:>8.1e} / {s['torque_tv_rate']:>6.0f}"
            )
        print(f"{name:>18} " + " ".join(cells), flush=True)

    keys = list(rows[0])
    lines = [",".join(keys)] + [",".join(str(r[k]) for k in keys) for r in rows]
    (args.out / "robustness.csv").write_text("\n".join(lines) + "\n")
    plot(rows, list(policies), args.out / "robustness.png")
    print(f"\nwrote {args.out}/robustness.png and robustness.csv")


def plot(rows: list[dict], names: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4), constrained_layout=True)
    panels = (
        ("k_factor", "e1_rmse_after", "steady RMSE e1 [rad]"),
        ("noise", "e1_rmse_after", "steady RMSE e1 [rad]"),
        ("noise", "torque_tv_rate", "total variation of u [N·m/s]"),
    )
    for ax, (study, key, label) in zip(axes, panels, strict=True):
        for i, name in enumerate(names):
            pts = [(r["value"], r[key]) for r in rows if r["policy"] == name and r["study"] == study]
            x, y = np.array(pts).T
            x_plot = x if study == "k_factor" else np.maximum(x, 3e-5)  # noise 0 drawn at the left edge
            ax.plot(x_plot, y, "o-", color=f"C{i}", label=name)
            bad = ~np.isfinite(y)
            if bad.any():
                ax.plot(
                    x_plot[bad],
                    np.full(bad.sum(), np.nanmax(y) * 3 if np.isfinite(y).any() else 1.0),
                    "x",
                    color=f"C{i}",
                    ms=10,
                )
        ax.set_yscale("log")
        ax.set_ylabel(label)
        if study == "k_factor":
            ax.set(xlabel="plant stiffness / nominal (controllers keep the nominal)", title="mismatch (× = ran away)")
        else:
            ax.set_xscale("log")
            ax.set(xlabel="noise std on the angles [rad] (0 drawn at 3e-5)", title="observation noise")
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
