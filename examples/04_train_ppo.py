"""04 · Train PPO in a few minutes and watch it improve.

What this teaches
-----------------
* The training pipeline, piece by piece: the batched plant (``SB3VecEnv``), the scaled
  error features an agent sees (``FeatureVecEnv``, see ``baselines/rl/features.py``), episode
  statistics (``VecMonitor``) and reward normalization (``VecNormalize``), then
  stable-baselines3's PPO.
* How to *watch* training honestly: every ``--eval-every`` steps the current policy is
  evaluated deterministically on fixed held-out seeds through the same rollout and metrics
  as the SMC (``baselines.benchmark.metrics``), and the SMC's score on the same seeds is the line to
  beat. The training return (noisy, stochastic policy, normalized reward) is printed too,
  so you can compare the two curves.
* How to save an agent so that ``AgentPolicy.load`` (and example 05) can load it.

The hyperparameters start from ``baselines/hyperparams/ppo_direct.yml`` (the reward weights and
the PPO settings of an agent that commands the torque itself), with a smaller network so that a
few minutes of CPU go further. The shipped PPO (``ppo.yml``) is a linear feedback that commands
a correction to the model's feedforward instead, chosen on validation episodes:
``docs/rl_on_this_plant.md``.

Run::

    python examples/04_train_ppo.py                 # 4-7 min on 2 cores: 1.5M steps
    python examples/04_train_ppo.py --fast          # ~10 s, for the test suite
    python examples/04_train_ppo.py --timesteps 3e6 --out runs/my_ppo

Outputs in ``--out``: ``learning_curve.csv``, ``learning_curve.png``, ``model.zip`` and
``manifest.json`` (load with ``baselines.rl.agents.AgentPolicy.load(out)``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from _cli import example_parser  # noqa: E402 - examples/_cli.py, beside this script

import flexjoint_gym  # noqa: F401  (registers FlexibleJoint-v0)
from baselines.benchmark.evaluation import evaluate as evaluate_episodes
from baselines.controllers.smc import TUNED_10MS_GAINS, SlidingModeController
from baselines.rl.agents import AgentPolicy, Algo
from baselines.rl.hyperparams import HYPERPARAMS_DIR, HyperParams, load_hyperparams

SCENARIO = "tracking"  # random sine references, random band-limited disturbance (see flexjoint_gym/scenarios.py)
EVAL_SEEDS_FIRST = 10_000  # held-out seeds, the same ones baselines.rl.train.evaluate_agent uses


def parse_args() -> argparse.Namespace:
    p = example_parser(__doc__, "04_train_ppo")
    p.add_argument("--timesteps", type=float, default=None, help="environment steps (default 1.5e6, fast 2e4)")
    p.add_argument(
        "--eval-every", type=float, default=None, help="evaluate every this many steps (default 1e5, fast 1e4)"
    )
    p.add_argument(
        "--eval-episodes", type=int, default=None, help="held-out episodes per evaluation (default 5, fast 1)"
    )
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args()


def evaluate(policy, n_episodes: int) -> dict[str, float]:
    """Median metrics of ``policy`` over the held-out seeds, through the one evaluation
    (failed episodes are left out of the medians and counted)."""
    episodes = evaluate_episodes(policy, SCENARIO, [EVAL_SEEDS_FIRST + i for i in range(n_episodes)])
    keys = ("e1_rmse", "e1_rmse_after", "torque_rms", "torque_tv_rate")
    return {**{k: episodes.median(k) for k in keys}, "failed": episodes.n_failed}


def main() -> None:
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    from baselines.rl.model import build_model
    from baselines.rl.vec_env import make_training_env

    args = parse_args()
    torch.set_num_threads(1)  # small networks: one thread is fastest, and leaves the other cores free
    timesteps = int(args.timesteps or (2e4 if args.fast else 1.5e6))
    eval_every = int(args.eval_every or (1e4 if args.fast else 1e5))
    n_eval = args.eval_episodes or (1 if args.fast else 5)
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. Hyperparameters: the repository's PPO block, with a smaller network for a short budget.
    hp = load_hyperparams(Algo.PPO, HYPERPARAMS_DIR / "ppo_direct.yml")
    env_kwargs = hp["env_kwargs"]  # the reward weights the agent is trained with
    print(f"reward weights: {env_kwargs.get('reward_weights')}")

    # 2. The training environment, the repository's one pipeline: 16 plants stepped as one
    #    batch (SB3VecEnv), seen through the features (FeatureVecEnv), episode statistics
    #    (VecMonitor) and reward normalization (VecNormalize); then the model the block describes.
    hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "net_arch": [64, 64]}
    block = HyperParams.parse(hp)
    venv = make_training_env(block, SCENARIO, args.seed)
    params, dt = venv.get_attr("params")[0], float(venv.get_attr("dt")[0])
    max_torque = float(venv.get_attr("max_torque")[0])
    model = build_model(Algo.PPO, block, venv, seed=args.seed)

    # 3. The lines to beat: the SMC, with the paper's gains and with the gains tuned for 10 ms,
    #    on the same held-out seeds.
    smc_scores = {
        "SMC, paper gains": evaluate(SlidingModeController(params, max_torque=max_torque), n_eval),
        "SMC, tuned for 10 ms": evaluate(
            SlidingModeController(params, max_torque=max_torque, **TUNED_10MS_GAINS), n_eval
        ),
    }
    for name, score in smc_scores.items():
        print(
            f"{name} on the held-out seeds: RMSE e1 {score['e1_rmse']:.4f} rad, "
            f"steady {score['e1_rmse_after']:.4f} rad, "
            f"RMS torque {score['torque_rms']:.2f} N·m, TV {score['torque_tv_rate']:.0f} N·m/s"
        )

    # 4. Watch it improve: evaluate the deterministic policy every eval_every steps.
    curve: list[dict[str, float]] = []
    started = time.time()
    header = (
        f"{'steps':>9} {'wall [s]':>8} {'train return':>12} {'RMSE e1':>9} {'steady':>9} {'RMS u':>7} {'TV u/s':>8}"
    )

    class Progress(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_eval = 0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                self.next_eval += eval_every
                record()
            return True

    def record() -> None:
        score = evaluate(AgentPolicy(model, params, dt, max_torque, "ppo"), n_eval)
        returns = [ep["r"] for ep in model.ep_info_buffer]  # raw (unnormalized) episode returns
        row = {
            "steps": int(model.num_timesteps),
            "wall_seconds": time.time() - started,
            "train_return": float(np.mean(returns)) if returns else float("nan"),
            **score,
        }
        curve.append(row)
        print(
            f"{row['steps']:>9} {row['wall_seconds']:>8.1f} {row['train_return']:>12.1f} {row['e1_rmse']:>9.4f} "
            f"{row['e1_rmse_after']:>9.4f} {row['torque_rms']:>7.2f} {row['torque_tv_rate']:>8.1f}",
            flush=True,
        )

    print(header)
    model.learn(timesteps, callback=Progress())
    record()
    wall = time.time() - started

    # 5. Save the agent so that AgentPolicy.load(out) can load it, and the curve.
    model.save(args.out / "model.zip")
    manifest = {
        "name": "ppo",
        "algo": "ppo",
        "env_id": "FlexibleJoint-v0",
        "scenario": SCENARIO,
        "seed": args.seed,
        "timesteps": int(model.num_timesteps),
        "dt": dt,
        "max_torque": max_torque,
        "params": {
            k: float(getattr(params, k)) for k in ("m", "k", "l", "g", "I", "J", "link_damping", "motor_damping")
        },
        "wall_seconds": round(wall, 1),
        "evaluation": curve[-1],
        "smc_evaluation": smc_scores,
        "command": "python examples/04_train_ppo.py" + (" --fast" if args.fast else ""),
    }
    (args.out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    keys = list(curve[0])
    lines = [",".join(keys)] + [
        ",".join(str(row[k]) if isinstance(row[k], int) else f"{row[k]:.6g}" for k in keys) for row in curve
    ]
    (args.out / "learning_curve.csv").write_text("\n".join(lines) + "\n")
    plot(curve, smc_scores, args.out / "learning_curve.png")
    venv.close()
    print(f"{timesteps} steps in {wall:.0f} s ({model.num_timesteps / wall:.0f} steps/s)")
    print(f"wrote {args.out}/model.zip, manifest.json, learning_curve.csv, learning_curve.png")


def plot(curve: list[dict[str, float]], smc: dict[str, dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([row["steps"] for row in curve])
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8), constrained_layout=True)
    axes[0].plot(steps, [row["train_return"] for row in curve], "o-")
    axes[0].set(title="training return (stochastic policy)", xlabel="environment steps", ylabel="mean episode return")
    panels = (
        ("e1_rmse", "RMSE e1, whole episode [rad]"),
        ("e1_rmse_after", "RMSE e1, t ≥ 5 s [rad]"),
        ("torque_tv_rate", "total variation of u [N·m/s]"),
    )
    for ax, (key, label) in zip(axes[1:], panels, strict=True):
        ax.semilogy(steps, [row[key] for row in curve], "o-", label="PPO (deterministic, held-out seeds)")
        for (name, score), style in zip(smc.items(), ("--", ":"), strict=False):
            ax.axhline(score[key], color="k", ls=style, label=name)
        ax.set(title=label, xlabel="environment steps")
    axes[1].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
