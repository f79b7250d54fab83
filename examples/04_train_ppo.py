"""04 · Train PPO in a few minutes and watch it improve.

What this teaches
-----------------
* The training pipeline, piece by piece: the batched plant (``SB3VecEnv``), the scaled
  error features an agent sees (``FeatureVecEnv``, see ``baselines/rl/features.py``), episode
  statistics (``VecMonitor``) and reward normalization (``VecNormalize``), then
  stable-baselines3's PPO.
* How to *watch* training honestly: every ``--eval-every`` steps the current policy is
  evaluated deterministically on fixed validation seeds (never the benchmark's) through the
  same rollout and metrics as the SMC (``baselines.benchmark.evaluation``), and the SMC's
  score on the same seeds is the line to beat. The training return (noisy, stochastic
  policy, normalized reward) is printed too, so you can compare the two curves.
* How a run is kept: the example trains through ``baselines.rl.train.train`` (the function
  behind ``flexjoint train``), with its learning curve as an extra SB3 callback, so the folder
  is a normal run folder: checkpoints, ``policy.npz`` (the actor's weights, no pickles) and a
  manifest that ``AgentPolicy.load`` (and example 05) read.

The hyperparameters start from ``baselines/hyperparams/ppo_direct.yml`` (the reward weights and
the PPO settings of an agent that commands the torque itself), with a smaller network so that a
few minutes of CPU go further. The shipped PPO (``ppo.yml``) is a linear feedback that commands
a correction to the model's feedforward instead, chosen on validation episodes:
``docs/rl_on_this_plant.md``.

Run::

    python examples/04_train_ppo.py                 # 4-7 min on 2 cores: 1.5M steps
    python examples/04_train_ppo.py --fast          # ~10 s, for the test suite
    python examples/04_train_ppo.py --timesteps 3e6 --out runs/my_ppo

Outputs in ``--out`` (a run folder, replaced on each run): ``learning_curve.csv``,
``learning_curve.png``, ``policy.npz``, ``model.zip``, ``checkpoint/`` and ``manifest.json``
(load with ``baselines.rl.agents.AgentPolicy.load(out)``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from example_cli import example_parser  # noqa: E402 - examples/example_cli.py, beside this script

import flexjoint_gym  # noqa: F401  (registers FlexibleJoint-v0)
from baselines.benchmark.evaluation import evaluate as evaluate_episodes
from baselines.benchmark.seeds import MANIFEST_VALIDATION_OFFSET, validation_seeds
from baselines.controllers.smc import TUNED_10MS_GAINS, SlidingModeController
from baselines.rl.agents import Algo
from baselines.rl.hyperparams import ENV_ID, HYPERPARAMS_DIR, load_hyperparams

SCENARIO = "tracking"  # random sine references, random band-limited disturbance (see flexjoint_gym/scenarios.py)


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
    """Median metrics of ``policy`` (or a builder env -> policy) over validation seeds, the same
    ones as the manifest's evaluation, through the one evaluation (failed episodes are left out
    of the medians and counted)."""
    seeds = validation_seeds(n_episodes, offset=MANIFEST_VALIDATION_OFFSET)
    episodes = evaluate_episodes(policy, SCENARIO, seeds)
    keys = ("e1_rmse", "e1_rmse_after", "torque_rms", "torque_tv_rate")
    return {**{k: episodes.median(k) for k in keys}, "failed": episodes.n_failed}


def learning_curve(eval_every: int, n_eval: int, started: float):
    """An SB3 callback that evaluates the deterministic policy every ``eval_every`` steps and at the end."""
    from stable_baselines3.common.callbacks import BaseCallback

    from baselines.rl.callbacks import agent_of

    class LearningCurve(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_eval, self.rows = 0, []

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                self.next_eval += eval_every
                self.record()
            return True

        def _on_training_end(self) -> None:
            self.record()

        def record(self) -> None:
            score = evaluate(agent_of(self.model, "ppo"), n_eval)
            returns = [ep["r"] for ep in self.model.ep_info_buffer]  # raw (unnormalized) episode returns
            row = {
                "steps": int(self.model.num_timesteps),
                "wall_seconds": time.time() - started,
                "train_return": float(np.mean(returns)) if returns else float("nan"),
                **score,
            }
            self.rows.append(row)
            print(
                f"{row['steps']:>9} {row['wall_seconds']:>8.1f} {row['train_return']:>12.1f} {row['e1_rmse']:>9.4f} "
                f"{row['e1_rmse_after']:>9.4f} {row['torque_rms']:>7.2f} {row['torque_tv_rate']:>8.1f}",
                flush=True,
            )

    return LearningCurve()


def main() -> None:
    import torch
    import yaml

    from baselines.rl.train import train

    args = parse_args()
    torch.set_num_threads(1)  # small networks: one thread is fastest, and leaves the other cores free
    timesteps = int(args.timesteps or (2e4 if args.fast else 1.5e6))
    eval_every = int(args.eval_every or (1e4 if args.fast else 1e5))
    n_eval = args.eval_episodes or (1 if args.fast else 5)

    # 1. Hyperparameters: the repository's PPO block, with a smaller network for a short budget,
    #    written as a zoo-format file beside the run folder.
    hp = load_hyperparams(Algo.PPO, HYPERPARAMS_DIR / "ppo_direct.yml")
    print(f"reward weights: {hp['env_kwargs'].get('reward_weights')}")
    hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "net_arch": [64, 64]}
    hp_file = args.out.parent / f"{args.out.name}.hyperparams.yml"
    hp_file.parent.mkdir(parents=True, exist_ok=True)
    hp_file.write_text(yaml.safe_dump({ENV_ID: hp}, sort_keys=False))

    # 2. The lines to beat: the SMC, with the paper's gains and with the gains tuned for 10 ms,
    #    on the same validation seeds (each built for the nominal env).
    smc_scores = {
        "SMC, paper gains": evaluate(lambda env: SlidingModeController.for_env(env), n_eval),
        "SMC, tuned for 10 ms": evaluate(lambda env: SlidingModeController.for_env(env, **TUNED_10MS_GAINS), n_eval),
    }
    for name, score in smc_scores.items():
        print(
            f"{name} on the held-out seeds: RMSE e1 {score['e1_rmse']:.4f} rad, "
            f"steady {score['e1_rmse_after']:.4f} rad, "
            f"RMS torque {score['torque_rms']:.2f} N·m, TV {score['torque_tv_rate']:.0f} N·m/s"
        )

    # 3. Train through the repository's one training function: the batched plants (SB3VecEnv),
    #    the features (FeatureVecEnv), episode statistics (VecMonitor), reward normalization
    #    (VecNormalize) and PPO, as flexjoint train does; the learning curve is an extra callback.
    started = time.time()
    curve = learning_curve(eval_every, n_eval, started)
    print(f"{'steps':>9} {'wall [s]':>8} {'train return':>12} {'RMSE e1':>9} {'steady':>9} {'RMS u':>7} {'TV u/s':>8}")
    manifest = train(
        "ppo",
        scenario=SCENARIO,
        seed=args.seed,
        timesteps=timesteps,
        out=args.out,
        force=True,  # replaces the previous run of this example (a folder with the run marker only)
        checkpoint_every=max(eval_every, 50_000),
        hyperparams=hp_file,
        progress_bar=False,
        evaluate_seeds=n_eval,
        command="python examples/04_train_ppo.py" + (" --fast" if args.fast else ""),
        callbacks=[curve],
    )
    wall = time.time() - started

    # 4. The curve beside the run's own files.
    keys = list(curve.rows[0])
    lines = [",".join(keys)] + [
        ",".join(str(row[k]) if isinstance(row[k], int) else f"{row[k]:.6g}" for k in keys) for row in curve.rows
    ]
    (args.out / "learning_curve.csv").write_text("\n".join(lines) + "\n")
    (args.out / "smc_scores.json").write_text(json.dumps(smc_scores, indent=2) + "\n")
    plot(curve.rows, smc_scores, args.out / "learning_curve.png")
    print(f"{manifest['timesteps']} steps in {wall:.0f} s ({manifest['env_steps_per_second']:.0f} steps/s)")
    print(f"wrote {args.out}/policy.npz, manifest.json, learning_curve.csv, smc_scores.json, learning_curve.png")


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
