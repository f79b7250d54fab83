"""The ``flexjoint`` command: ``compare`` every controller and agent, ``train`` an agent, ``sweep`` many.

flexjoint compare                      # the main job: SMC vs LQR vs FL vs RL, with tables and plots
flexjoint sweep --algos ppo sac --seeds 0:5 --out sweeps/s1   # many runs on Ray Tune
flexjoint train --algo sac --out runs/sac
flexjoint train --resume runs/sac      # continue an interrupted run of your own
python -m baselines.cli ...            # the same without the console script
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

TRAIN_HELP = """Train PPO, SAC or TD3 into a run folder (--out), resumably.

Nothing is written until every input (the flags, the hyperparameter file, its keys and
env_kwargs) has been checked. One writer at a time: a second train into the same folder is
refused. --force replaces only a folder that carries the run marker (.flexjoint-run).
Ctrl-C stops at the next step, writes a checkpoint and exits with code 130.

--resume DIR continues a run of your own: its checkpoint is SB3's zip and pickles, which can
run code when loaded, so they are loaded only if their sha256 matches what the run recorded
when it wrote them. Never resume a run folder from someone else; load their agent with
flexjoint compare --policies DIR, which reads only JSON and the weights (no pickles).
With --resume, --algo, --scenario, --seed and --hyperparams must agree with the run's;
--timesteps, --checkpoint-every and --eval-seeds are honoured and saved.
"""


def _positive_int(text: str) -> int:
    try:
        value = int(float(text))
    except (ValueError, OverflowError):  # OverflowError: "inf"
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0 or value != float(text):
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _train(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from baselines.rl.train import TrainingInterrupted, train

    if args.resume is None and (args.algo is None or args.out is None):
        raise SystemExit("flexjoint train: --algo and --out are required (or --resume DIR)")
    if args.resume is not None and args.out is not None and Path(args.out) != Path(args.resume):
        raise SystemExit("flexjoint train: --resume DIR continues the run in DIR; --out names another folder")
    if args.resume is not None and args.force:
        raise SystemExit("flexjoint train: --force replaces a run and --resume continues one; give one of them")
    try:
        manifest = _call_train(train, args, argv)
    except TrainingInterrupted as stop:
        print(f"flexjoint train: {stop}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:  # outside the training loop (building, evaluating): nothing half-written
        folder = shlex.quote(str(args.resume or args.out))
        print(f"flexjoint train: interrupted; continue with: flexjoint train --resume {folder}", file=sys.stderr)
        return 130
    ev = manifest.get("evaluation", {})
    print(
        f"{manifest['algo']}: {manifest['timesteps']} steps in {manifest['wall_seconds']:.0f} s "
        f"({manifest['env_steps_per_second'] or 0:.0f} steps/s); e1 RMSE {ev.get('e1_rmse')}, "
        f"steady RMSE {ev.get('e1_rmse_after')}, RMS torque {ev.get('torque_rms')}"
    )
    return 0


def _call_train(train, args: argparse.Namespace, argv: Sequence[str]) -> dict:
    return train(
        algo=args.algo,
        scenario=args.scenario,
        seed=args.seed,
        timesteps=args.timesteps,
        out=args.resume or args.out,
        resume=args.resume is not None,
        force=args.force,
        checkpoint_every=args.checkpoint_every,
        progress_bar=not args.no_progress,
        evaluate_seeds=args.eval_seeds,
        hyperparams=args.hyperparams,
        command="flexjoint " + " ".join(shlex.quote(a) for a in argv),
    )


def _compare(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from baselines.benchmark.compare import main as compare_main

    return compare_main(args, argv)


def _sweep(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from baselines.rl.sweep import main as sweep_main

    return sweep_main(args, list(argv))


def build_parser() -> argparse.ArgumentParser:
    from baselines.rl.agents import Algo
    from flexjoint_gym.scenarios import ScenarioName

    parser = argparse.ArgumentParser(
        prog="flexjoint", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)

    t = sub.add_parser(
        "train",
        help="train an RL agent with stable-baselines3",
        description=TRAIN_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    t.add_argument("--algo", choices=[a.value for a in Algo], help="the algorithm")
    t.add_argument("--scenario", default=None, choices=[s.value for s in ScenarioName], help="default: tracking")
    t.add_argument("--seed", type=int, default=None, help="the run's seed (default 0)")
    t.add_argument(
        "--timesteps",
        type=_positive_int,
        default=None,
        help="env steps (default: the YAML's n_timesteps); with --resume, a larger value extends the run",
    )
    t.add_argument("--out", help="the run folder")
    t.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the interrupted run in DIR from its last checkpoint (only your own runs: see above)",
    )
    t.add_argument(
        "--force", action="store_true", help="replace a run already in --out (only a folder with the run marker)"
    )
    t.add_argument(
        "--checkpoint-every", type=_positive_int, default=None, metavar="K", help="steps between checkpoints (50000)"
    )
    t.add_argument(
        "--hyperparams",
        type=Path,
        metavar="FILE",
        help="an rl-zoo3 hyperparameter file, as baselines/hyperparams/<algo>.yml (default: that file)",
    )
    t.add_argument(
        "--eval-seeds", type=int, default=None, help="validation episodes evaluated after training (default 5, 0: none)"
    )
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=_train)

    from baselines.benchmark.compare import add_arguments

    c = sub.add_parser("compare", help="benchmark every controller and agent on the scenario suite")
    add_arguments(c)
    c.set_defaults(func=_compare)

    from baselines.rl.sweep import add_arguments as sweep_arguments

    w = sub.add_parser("sweep", help="many training runs (algorithms x seeds, or an Optuna search) on Ray Tune")
    sweep_arguments(w)
    w.set_defaults(func=_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    from baselines.rl.hyperparams import RunError

    try:
        return args.func(args, argv)
    except (RunError, ValueError) as err:
        print(f"flexjoint {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
