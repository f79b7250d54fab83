"""The ``flexjoint`` command: ``compare`` every controller and agent, ``train`` an agent, ``sweep`` many,
``tune-smc`` the SMC's gains, ``reproduce-paper`` the paper's simulations.

flexjoint compare                      # the main job: SMC vs LQR vs FL vs RL, with tables and plots
flexjoint sweep --algos ppo sac --seeds 0:5 --out sweeps/s1   # many runs on Ray Tune
flexjoint train --algo sac --out runs/sac
flexjoint train --resume runs/sac      # continue an interrupted run of your own
flexjoint import-sb3 model.zip --algo ppo --hyperparams FILE --out agents/mine   # an SB3 zip as an agent
flexjoint tune-smc --out docs/results  # the SMC's gain search on validation episodes (~5 min)
flexjoint reproduce-paper --out runs/paper --quick   # the paper's simulations, fewer of them
python -m baselines.cli ...            # the same without the console script
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from baselines.provenance import command_line

TRAIN_HELP = """Train PPO, SAC or TD3 into a run folder (--out), resumably.

Nothing is written until every input (the flags, the hyperparameter file, its keys and
env_kwargs) has been checked. One writer at a time: a second train into the same folder is
refused. --force replaces only a folder that carries the run marker (.flexjoint-run).
Ctrl-C stops at the next step, writes a checkpoint and exits with code 130; SIGTERM (as Slurm,
Kubernetes, timeout and systemd send) does the same and exits with code 143. Either prints the
command that continues the run.

How long a run takes on one core (the wall times of the shipped agents' manifests):
  --algo ppo   baselines/hyperparams/ppo.yml, 1.28M steps      6-9 min
  --algo sac   baselines/hyperparams/sac.yml, 400k steps       9-10 min
  --algo td3   baselines/hyperparams/td3.yml, 400k steps       6-8 min
For a first try, the fast recipe (the shipped ppo-fast agent) takes about 1.5 min:
  flexjoint train --algo ppo --hyperparams baselines/hyperparams/ppo-fast.yml --out runs/ppo-fast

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


class _Terminated(KeyboardInterrupt):
    """SIGTERM outside the training loop (building the model, evaluating it): nothing is half-written."""


def _raise_terminated(signum, frame) -> None:
    raise _Terminated


def _train(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from baselines.training.train import TrainingInterrupted, say, train

    if args.resume is None and (args.algo is None or args.out is None):
        raise SystemExit("flexjoint train: --algo and --out are required (or --resume DIR)")
    if args.resume is not None and args.out is not None and Path(args.out) != Path(args.resume):
        raise SystemExit("flexjoint train: --resume DIR continues the run in DIR; --out names another folder")
    if args.resume is not None and args.force:
        raise SystemExit("flexjoint train: --force replaces a run and --resume continues one; give one of them")
    main_thread = threading.current_thread() is threading.main_thread()  # only there can a handler be set
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if main_thread else None
    try:
        manifest = _call_train(train, args, argv)
    except TrainingInterrupted as stop:  # the checkpoint is written: now say so
        say(f"flexjoint train: {stop}", sys.stderr)
        return stop.exit_code
    except KeyboardInterrupt as stop:  # outside the training loop: nothing half-written
        folder = shlex.quote(str(args.resume or args.out))
        how = "stopped by SIGTERM" if isinstance(stop, _Terminated) else "interrupted"
        say(f"flexjoint train: {how}; continue with: flexjoint train --resume {folder}", sys.stderr)
        return 128 + (signal.SIGTERM if isinstance(stop, _Terminated) else signal.SIGINT)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    say(summary_line(manifest))
    return 0


def summary_line(manifest: dict) -> str:
    """The last line of ``flexjoint train``: the run, and its evaluation in the report's number
    format, naming the episodes it scored (their seed set, count, scenario and seeds)."""
    from baselines.reporting import format_number as num

    rate = manifest["env_steps_per_second"] or 0
    head = f"{manifest['algo']}: {manifest['timesteps']} steps in {num(round(manifest['wall_seconds']))} s "
    head += f"({num(round(rate))} steps/s)"
    ev = manifest.get("evaluation")
    if not ev:
        return f"{head}; not evaluated (--eval-seeds 0)"
    seeds, failed = ev["seeds"], ev["diverged"] + ev["lost_track"]
    consecutive = seeds == list(range(seeds[0], seeds[0] + len(seeds)))
    shown = f"{seeds[0]}-{seeds[-1]}" if consecutive and len(seeds) > 1 else ", ".join(map(str, seeds))
    episodes = f"{len(seeds)} {ev['seed_set']} episode{'s' if len(seeds) != 1 else ''}"
    return (
        f"{head}; medians over {episodes} of {manifest['scenario']} (seeds {shown}; {failed} failed, left out): "
        f"e1 RMSE {num(ev['e1_rmse'])} rad, steady RMSE (t >= {num(ev['steady_from'])} s) "
        f"{num(ev['e1_rmse_after'])} rad, RMS torque {num(ev['torque_rms'])} N·m"
    )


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
        backend=args.backend,
        command=command_line(argv),
    )


def _compare(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from baselines.benchmark.compare import main as compare_main

    return compare_main(args, argv)


def _sweep(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from baselines.training.sweep import main as sweep_main

    return sweep_main(args, list(argv))


def _import_sb3(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from baselines.training.import_sb3 import import_sb3

    manifest = import_sb3(args.model, args.algo, args.out, hyperparams=args.hyperparams, action=args.action,
                          features=args.features, activation=args.activation)  # fmt: skip
    out = shlex.quote(str(args.out))
    print(f"{out}: {manifest['algo']}, action design {manifest['action']['design']}, from {manifest['source']['file']}")
    print(f"benchmark it with: flexjoint compare --policies mine={out}")
    return 0


def _import_arguments(parser: argparse.ArgumentParser) -> None:
    from baselines.inference.agents import Algo

    parser.add_argument("model", metavar="MODEL.zip", help="an SB3 model zip (model.save, or rl_zoo3.train's)")
    parser.add_argument("--algo", choices=[a.value for a in Algo], help="its algorithm (default: from its weights)")
    parser.add_argument("--out", required=True, help="the agent folder to write (new or empty)")
    parser.add_argument("--hyperparams", metavar="FILE", help="the rl-zoo3 recipe it was trained with")
    parser.add_argument("--action", metavar="DESIGN", help="without a recipe: its action design or ActionMap")
    parser.add_argument("--features", metavar="MAPPING", help="with --action: its FeatureSet, e.g. '{integral: false}'")
    parser.add_argument("--activation", help="the actor's activation, where the zip does not name it (SB3's default)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexjoint", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)

    _add_train(sub)

    from baselines.benchmark.compare import add_arguments

    c = sub.add_parser("compare", help="benchmark every controller and agent on the scenario suite")
    add_arguments(c)
    c.set_defaults(func=_compare)

    from baselines.training.sweep import add_arguments as sweep_arguments

    w = sub.add_parser("sweep", help="many training runs (algorithms x seeds, or an Optuna search) on Ray Tune")
    sweep_arguments(w)
    w.set_defaults(func=_sweep)
    _add_reproduction(sub)
    _add_import(sub)
    return parser


def _add_import(sub) -> None:
    """``import-sb3``: an SB3 zip trained elsewhere as an agent folder."""
    i = sub.add_parser(
        "import-sb3",
        help="an SB3 model zip trained elsewhere as an agent folder (no code run)",
        description="Write the agent folder (policy.npz, manifest.json) of an SB3 zip for flexjoint compare. Only its "
        "parameters (policy.pth, as tensors: torch.load with weights_only) and the plain JSON of its settings are "
        "read, so nothing in the zip can run code. What the zip cannot say comes from --hyperparams (the recipe it "
        "was trained with) or --action. See docs/your_own_controller.md.",
    )
    _import_arguments(i)
    i.set_defaults(func=_import_sb3)


def _add_train(sub) -> None:
    """``train``: one training run of a recipe."""
    from baselines.inference.agents import Algo
    from flexjoint_gym.scenarios import ScenarioName
    from flexjoint_gym.vector_env import Backend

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
        help="a recipe: an rl-zoo3 hyperparameter file, as baselines/hyperparams/<recipe>.yml "
        "(default: baselines/hyperparams/<algo>.yml)",
    )
    t.add_argument(
        "--eval-seeds", type=int, default=None, help="validation episodes evaluated after training (default 5, 0: none)"
    )
    t.add_argument(
        "--backend",
        choices=[b.value for b in Backend],
        default=None,
        help="the training env's backend: numpy (default) or torch (the compiled kernel, docs/speed.md)",
    )
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=_train)


def _add_reproduction(sub) -> None:
    """``tune-smc`` and ``reproduce-paper``: the SMC's gain search and the paper's simulations."""
    from baselines import paper
    from baselines.benchmark import tuning

    commands = (
        ("tune-smc", "tune the SMC's gains for the 10 ms control period on validation episodes", tuning),
        ("reproduce-paper", "the paper's simulations through the env, at 1 ms and 10 ms, with its figures", paper),
    )
    for name, help_text, module in commands:
        p = sub.add_parser(
            name, help=help_text, description=module.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
        )
        module.build_parser(p)
        p.set_defaults(func=lambda args, argv, module=module: module.run(args, command_line(argv)))


#: The optional packages and the extra that brings each.
EXTRAS = {
    "scipy": "control",
    "control": "control",
    "stable_baselines3": "rl",
    "torch": "rl",
    "yaml": "rl",
    "tqdm": "rl",
    "matplotlib": "plot",
    "pygame": "render",
    "ray": "sweep",
    "optuna": "sweep",
}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), "")
    try:
        args = build_parser().parse_args(argv)
        from baselines.training.hyperparams import RunError

        try:
            return args.func(args, argv)
        except (RunError, ValueError) as err:
            print(f"flexjoint {args.command}: error: {err}", file=sys.stderr)
            return 2
    except ModuleNotFoundError as err:
        extra = EXTRAS.get((err.name or "").split(".")[0])
        if extra is None:
            raise
        print(
            f'flexjoint {command}: error: {err.name} is missing: pip install "flexjoint-gym[{extra}]"', file=sys.stderr
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
