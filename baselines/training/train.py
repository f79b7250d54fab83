"""Train PPO, SAC or TD3 on FlexibleJoint-v0 with stable-baselines3, resumably: ``flexjoint train``.

The hyperparameters are rl-zoo3 blocks (:mod:`baselines.training.hyperparams`), the env is the one
training pipeline (:func:`baselines.training.vec_env.make_training_env`), the files are a
:class:`~baselines.training.run_folder.RunFolder`, the model comes from
:func:`baselines.training.model.build_model`, and the periodic work is done by the callbacks of
:mod:`baselines.training.callbacks`. :func:`train` only puts them in order:

1. **Everything is checked before anything is written**: the request, the hyperparameter
   file, the block, the env keywords and the model (built in memory). A run in the way is
   refused; ``force`` empties it only if it carries the run marker.
2. The folder is locked (one writer at a time), then the marker and ``config.json`` are written.
3. Training: a checkpoint every ``checkpoint_every`` steps; Ctrl-C (SIGINT) or SIGTERM (what
   Slurm, Kubernetes, ``timeout`` and systemd send) stops at the next step, writes a checkpoint
   and raises :class:`TrainingInterrupted` (``flexjoint train`` exits 130, or 143 on SIGTERM).
   In a worker thread (a Ray Tune trial), where no signal handler can be set, the process's exit
   (Ray's SIGTERM handler) does the same before the process ends. The checkpoint is written
   before anything is printed, and a print that fails (a closed pipe) loses no step.
4. At the end: the final checkpoint, ``model.zip``, the actor's weights ``policy.npz`` (what
   :meth:`~baselines.inference.agents.AgentPolicy.load` reads, without unpickling) and the manifest,
   with its evaluation on validation seeds and the git commit.

Seeds (:mod:`baselines.benchmark.seeds`): copy i of a run with seed s starts at
``training_seed(s, i)`` ≥ 2,000,000; ``SelectBest`` scores on ``validation_seeds(n)``, the
manifest on ``validation_seeds(n, offset=MANIFEST_VALIDATION_OFFSET)``; no benchmark seed is used.

``resume`` continues an unfinished run of your own from its last checkpoint (its SB3 zip and
pickles are loaded only if their sha256 matches what the run recorded). Settings that would
change the run (algo, scenario, seed, hyperparameters) must agree with its config; a larger
``timesteps`` extends it; ``checkpoint_every`` and ``evaluate_seeds`` are honoured and saved.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import os
import shlex
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.benchmark.evaluation import STEADY_FROM, evaluate
from baselines.benchmark.seeds import MANIFEST_VALIDATION_OFFSET, training_seed, validation_seeds
from baselines.inference.actor import NumpyActor
from baselines.inference.agents import AgentPolicy, Algo
from baselines.provenance import git_commit, repo_path
from baselines.results import replace_atomic
from baselines.training.export import export_weights
from baselines.training.hyperparams import HyperParams, RunError, Trainer, load_hyperparams
from baselines.training.model import import_name, model_class
from baselines.training.run_folder import RunConfig, RunFolder
from flexjoint_gym import ENV_ID
from flexjoint_gym.scenarios import get_scenario
from flexjoint_gym.vector_env import Backend

__all__ = ["RunError", "TrainingInterrupted", "evaluation_record", "learn", "say", "train"]

DEFAULTS = {"scenario": "tracking", "seed": 0, "checkpoint_every": 50_000, "eval_seeds": 5}
#: the medians the manifest records
EVALUATION_KEYS = (
    "e1_rmse",
    "e1_rmse_after",
    "steady_amplitude",
    "torque_rms",
    "torque_tv_rate",
    "saturation_fraction",
)
#: settings a resumed run must share with its config (they define the run)
FIXED = ("algo", "scenario", "seed", "hyperparams")
#: the signals that stop a training run at the next step, with a checkpoint
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: how long [s] a worker thread's run may take to write its checkpoint when the process exits
EXIT_WAIT = 60.0


class TrainingInterrupted(Exception):
    """Training stopped by ``signum`` (Ctrl-C's SIGINT, SIGTERM) after writing a checkpoint at ``step``."""

    def __init__(self, step: int, folder: Path, signum: int = signal.SIGINT):
        super().__init__(step, folder, signum)
        self.step, self.folder, self.signal = int(step), Path(folder), signal.Signals(signum)

    @property
    def exit_code(self) -> int:
        """The shell's code for a process ended by the signal: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + int(self.signal)

    def __str__(self) -> str:
        how = "interrupted" if self.signal == signal.SIGINT else f"stopped by {self.signal.name}"
        return f"{how} at step {self.step}; continue with: flexjoint train --resume {shlex.quote(str(self.folder))}"


def say(text: str, file: Any = None) -> None:
    """Print ``text`` (to stdout by default); if the stream is gone (a closed pipe, as under
    ``| tee`` after Ctrl-C), the line is lost, the stream is pointed at ``/dev/null`` so that
    Python's exit does not fail on it, and nothing else is."""
    stream = sys.stdout if file is None else file
    try:
        print(text, file=stream, flush=True)
    except OSError:  # BrokenPipeError, or EIO of a closed terminal
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), stream.fileno())
        except (OSError, ValueError, AttributeError):  # not a file descriptor (e.g. captured)
            pass


@dataclass(frozen=True)
class Request:
    """What the caller asked for; ``None`` is not given (a default for a new run, the config's for a resumed one)."""

    algo: str | None
    scenario: str | None
    seed: int | None
    timesteps: int | None
    checkpoint_every: int | None
    eval_seeds: int | None
    hyperparams: Path | None
    backend: str | None = None  # the training env's backend (default: the block's, else numpy)

    def check(self) -> None:
        if self.algo:
            Algo.parse(self.algo)
        if self.scenario is not None:
            get_scenario(self.scenario)
        if self.backend is not None:
            try:
                Backend.coerce(self.backend, "flexjoint train", "--backend")
            except ValueError as err:
                raise RunError(str(err)) from None
        flags = {"timesteps": 1, "checkpoint_every": 1, "eval_seeds": 0}
        for name, low in flags.items():
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < low):
                kind = "a positive integer" if low else "an integer >= 0"
                raise RunError(f"--{name.replace('_', '-')} must be {kind}, got {value!r}")
        s = self.seed
        if s is not None and (isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**32):
            raise RunError(f"--seed must be an integer in [0, 2**32), got {s!r}")


@dataclass
class Plan:
    """A checked request: the config to run, its parsed block, and for a resumed run where it stands."""

    cfg: RunConfig
    algo: Algo
    hp: HyperParams
    resume: bool
    done_before: int = 0
    changed: dict[str, Any] = dataclasses.field(default_factory=dict)


def _new_plan(folder: RunFolder, req: Request, command: str | None, force: bool) -> Plan:
    if not req.algo:
        raise RunError("--algo is required for a new run")
    a = Algo.parse(req.algo)
    raw = load_hyperparams(a, req.hyperparams)
    if req.backend is not None:
        raw = {**raw, "backend": req.backend}
    hp = HyperParams.parse(raw)
    if hp.trainer is Trainer.SKRL:
        from baselines.training.skrl_trainer import check_block

        if a is not Algo.PPO:
            raise RunError(f"the skrl trainer runs PPO; --algo {a.value} asks for another algorithm")
        check_block(hp)
    for name, _ in hp.callbacks:
        import_name(name)
    folder.check_new(force=force)
    get = {k: (getattr(req, k) if getattr(req, k) is not None else v) for k, v in DEFAULTS.items()}
    steps = int(req.timesteps if req.timesteps is not None else hp.n_timesteps)
    default = (
        f"flexjoint train --algo {a.value} --scenario {get['scenario']} --seed {get['seed']} --timesteps {steps} "
        f"--out {shlex.quote(repo_path(folder.path))}" + (f" --backend {req.backend}" if req.backend else "")
    )
    cfg = RunConfig(a.value, get["scenario"], int(get["seed"]), steps, int(get["checkpoint_every"]),
                    int(get["eval_seeds"]), raw, command or default)  # fmt: skip
    return Plan(cfg, a, hp, resume=False)


def _resume_plan(folder: RunFolder, req: Request) -> Plan:
    cfg = folder.read_config()
    folder.clean()  # a kill may have left checkpoint.new/ or temporary files
    done = folder.checkpoint_state()["num_timesteps"] if folder.has_checkpoint else 0
    asked = {"algo": req.algo or None, "scenario": req.scenario, "seed": req.seed}
    if req.hyperparams is not None:
        asked["hyperparams"] = load_hyperparams(cfg.algo, req.hyperparams)
    for key in FIXED:
        if asked.get(key) is not None and asked[key] != getattr(cfg, key):
            shown = req.hyperparams if key == "hyperparams" else asked[key]
            raise RunError(
                f"--resume: the run in {folder.path} has {key} {getattr(cfg, key)!r}; --{key} {shown} "
                "contradicts it (start a new run in another --out)"
            )
    trained_on = cfg.hyperparams.get("backend", Backend.NUMPY.value)
    if req.backend is not None and req.backend != trained_on:
        raise RunError(
            f"--resume: the run in {folder.path} trains on the {trained_on} backend; --backend {req.backend} "
            "contradicts it (start a new run in another --out)"
        )
    if req.timesteps is not None and req.timesteps < done:
        raise RunError(f"--resume: --timesteps {req.timesteps} is fewer than the {done} steps the checkpoint holds")
    changes = {k: getattr(req, k) for k in ("timesteps", "checkpoint_every", "eval_seeds")}
    changed = {k: v for k, v in changes.items() if v is not None and v != getattr(cfg, k)}
    plan = Plan(dataclasses.replace(cfg, **changed), Algo.parse(cfg.algo), HyperParams.parse(cfg.hyperparams), True)
    plan.done_before, plan.changed = done, changed
    return plan


def evaluation_record(agent: Any, scenario: str, seeds: Sequence[int]) -> dict[str, Any]:
    """The manifest's evaluation: medians over the episodes that did not fail, and the failures counted."""
    episodes = evaluate(agent, scenario, [int(s) for s in seeds])
    medians = {k: episodes.median(k) for k in EVALUATION_KEYS}
    return {
        **{k: (v if v == v else None) for k, v in medians.items()},  # JSON has no NaN
        "steady_from": STEADY_FROM,
        "seeds": [int(s) for s in seeds],
        "seed_set": "validation",
        "diverged": episodes.n_diverged,
        "lost_track": episodes.n_lost_track,
    }


@contextlib.contextmanager
def _signals_stop(stop: Any) -> Iterator[None]:
    """While training: a first SIGINT or SIGTERM calls ``stop.request`` (training stops at the next
    step), a second one raises ``KeyboardInterrupt``. In a worker thread, the process's exit does
    the first (:func:`_exit_stops`)."""
    if threading.current_thread() is not threading.main_thread():  # e.g. a Ray Tune trial
        with _exit_stops(stop):
            yield
        return

    def handler(signum, frame):
        if stop.requested:
            raise KeyboardInterrupt
        stop.request(signum)

    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def _exit_stops(stop: Any, wait: float = EXIT_WAIT) -> Iterator[None]:
    """Signal handlers can only be set in the main thread. A Ray worker's main thread turns SIGTERM
    into ``SystemExit``; the process's exit handlers then run while this thread trains: the one
    registered here asks for a stop, and waits up to ``wait`` s for the checkpoint."""
    finished = threading.Event()

    def at_exit() -> None:
        stop.request(signal.SIGTERM)
        finished.wait(wait)

    atexit.register(at_exit)
    try:
        yield
    finally:
        atexit.unregister(at_exit)
        finished.set()


def learn(model: Any, steps: int, callbacks: list, *, resume: bool, folder: RunFolder, stop: Any) -> None:
    """``model.learn`` for ``steps`` more steps, ``stop`` (a StopOnRequest) ending it early; a NaN
    update becomes a :class:`RunError` naming the last checkpoint, if there is one."""
    if steps <= 0:
        return
    try:
        model.learn(steps, callback=[*callbacks, stop], reset_num_timesteps=not resume, tb_log_name=model_name(model))
    except ValueError as err:  # torch.distributions rejects NaN parameters: the update diverged
        if "nan" not in str(err).lower():
            raise
        if folder.has_checkpoint:
            last = folder.checkpoint_state()["num_timesteps"]
            hint = f"The checkpoint at step {last} ({folder.checkpoint}) holds the run before it; continue from it "
            hint += f"with flexjoint train --resume {shlex.quote(str(folder.path))}, or try a lower learning_rate"
        else:
            hint = "No checkpoint was written yet; start again with a lower learning_rate (--force replaces the run)"
        raise RunError(
            f"training diverged at step {model.num_timesteps}: the policy's parameters became NaN. {hint}"
        ) from None
    finally:
        for cb in callbacks:
            getattr(cb, "close", lambda: None)()


def model_name(model: Any) -> str:
    return type(model).__name__.lower()


def _has_progress_bar() -> bool:
    try:
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def _manifest(plan: Plan, model: Any, agent: AgentPolicy, folder: RunFolder, wall: float) -> dict[str, Any]:
    import torch

    cfg = plan.cfg
    return {
        "name": cfg.algo,
        "algo": cfg.algo,
        "env_id": ENV_ID,
        "scenario": cfg.scenario,
        "seed": cfg.seed,
        "training_seeds": [training_seed(cfg.seed, i) for i in range(plan.hp.n_envs)],
        "timesteps": int(model.num_timesteps),
        "command": cfg.command,
        "resumed": folder.resumed(),
        "wall_seconds": round(wall, 1),
        "env_steps_per_second": round(model.num_timesteps / wall, 1) if wall > 0 else None,
        "dt": agent.dt,
        "max_torque": agent.max_torque,
        "action": plan.hp.action_map.to_config(),
        "features": plan.hp.feature_set.to_config(),
        "params": {k: float(v) for k, v in dataclasses.asdict(agent.params).items()},
        "hyperparams": cfg.hyperparams,
        "git_commit": git_commit(),
        "torch_threads": torch.get_num_threads(),
        "python": sys.version.split()[0],
    }


def _model(plan: Plan, folder: RunFolder) -> tuple[Any, Any, float]:
    """The model (built, or loaded from the run's checkpoint), its env and the wall time so far;
    a bad env keyword or model keyword is a :class:`RunError`."""
    if plan.hp.trainer is Trainer.SKRL:
        return _skrl_model(plan, folder)
    from baselines.training.model import build_model
    from baselines.training.vec_env import make_training_env

    try:
        venv = make_training_env(plan.hp, plan.cfg.scenario, plan.cfg.seed)
    except (TypeError, ValueError) as err:
        raise RunError(f"env_kwargs {plan.hp.env_kwargs}: {err}") from None
    try:
        if plan.resume and folder.has_checkpoint:
            return folder.load_checkpoint(model_class(plan.algo), venv)
        try:
            return build_model(plan.algo, plan.hp, venv, plan.cfg.seed, folder.tensorboard), venv, 0.0
        except TypeError as err:  # an unknown keyword of the algorithm
            raise RunError(f"the hyperparameter block of {plan.algo.value}: {err}") from None
    except BaseException:
        venv.close()
        raise


def _skrl_model(plan: Plan, folder: RunFolder) -> tuple[Any, Any, float]:
    """The skrl run (built, and loaded from the run's checkpoint on resume), twice (it is its own
    env to close), and the wall time so far."""
    from baselines.training.skrl_trainer import CHECKPOINT_FILE, SkrlRun

    try:
        run = SkrlRun(plan.hp, plan.cfg.scenario, plan.cfg.seed)
    except (TypeError, ValueError) as err:
        raise RunError(f"env_kwargs {plan.hp.env_kwargs}: {err}") from None
    if not (plan.resume and folder.has_checkpoint):
        return run, run, 0.0
    try:
        state = folder.checkpoint_state()
        path = folder.checkpoint / CHECKPOINT_FILE
        if CHECKPOINT_FILE not in state["files"]:
            raise RunError(f"{folder.checkpoint}: holds no {CHECKPOINT_FILE}; not a checkpoint of the skrl trainer")
        try:
            run.load(path, state["num_timesteps"])
        except RunError:
            raise
        except (OSError, RuntimeError, KeyError, ValueError) as err:  # a state dict of another shape, say
            raise RunError(f"{path}: cannot be loaded ({type(err).__name__}: {err})") from None
    except BaseException:
        run.close()
        raise
    return run, run, state["wall_seconds"]


def train(
    algo: str | None = None,
    scenario: str | None = None,
    seed: int | None = None,
    timesteps: int | None = None,
    out: str | Path = "runs/run",
    *,
    resume: bool = False,
    force: bool = False,
    checkpoint_every: int | None = None,
    hyperparams: Path | None = None,
    backend: str | None = None,
    progress_bar: bool = True,
    evaluate_seeds: int | None = None,
    command: str | None = None,
    on_checkpoint: Callable[[int, Path], None] | None = None,
    callbacks: Sequence[Any] = (),
) -> dict[str, Any]:
    """Train (or ``resume``) one agent into the run folder ``out``; returns the manifest.

    Args:
        algo, scenario, seed, timesteps, checkpoint_every, evaluate_seeds, hyperparams: as the
            command's flags (``None``: the default for a new run, the run's own for a resumed one).
        backend: the training env's backend, ``"numpy"`` or ``"torch"`` (``None``: the block's
            ``backend`` key, else numpy); it is written into the run's block.
        force: replace a run of this project in ``out`` (never a folder without the run marker).
        on_checkpoint: called with (steps done, checkpoint folder) after each checkpoint is written
            (e.g. to report to Ray Tune; after a worker restart, ``resume=True`` continues from it).
        callbacks: more SB3 callbacks (e.g. a learning curve), after the run's own; under the skrl
            trainer (a block with ``trainer: skrl``), callables ``hook(run) -> bool`` called at each
            rollout's start with the :class:`~baselines.training.skrl_trainer.SkrlRun` (True ends the training).

    Raises:
        RunError: a bad input or a run in the way (nothing written), or unreadable run files.
        TrainingInterrupted: Ctrl-C or SIGTERM (or a closed output pipe); the checkpoint it names
            was written.
    """
    import torch

    torch.set_num_threads(1)
    req = Request(algo or None, scenario, seed, timesteps, checkpoint_every, evaluate_seeds, hyperparams, backend)
    req.check()
    folder = RunFolder(out)
    if resume:
        folder.lock(create=False)
    try:
        plan = _resume_plan(folder, req) if resume else _new_plan(folder, req, command, force)
        model, venv, wall_before = _model(plan, folder)
        try:
            if resume:
                folder.write_config(plan.cfg)
                again = command or f"flexjoint train --resume {shlex.quote(repo_path(folder.path))}"
                folder.note_resumed(again, plan.done_before, plan.changed)
            else:
                folder.lock(create=True)
                folder.start(plan.cfg, force=force)
            return _run(plan, folder, model, wall_before, progress_bar, on_checkpoint, list(callbacks))
        finally:
            venv.close()
    finally:
        folder.unlock()


def _run(plan: Plan, folder: RunFolder, model: Any, wall_before: float, progress_bar: bool,
         on_checkpoint: Callable[[int, Path], None] | None, extra: list) -> dict[str, Any]:  # fmt: skip
    """Train to the config's timesteps, checkpointing; then the final files and the manifest."""
    if plan.hp.trainer is Trainer.SKRL:
        return _run_skrl(plan, folder, model, wall_before, progress_bar, on_checkpoint, extra)
    from baselines.training.callbacks import Checkpoint, ProgressBar, SelectBest, StopAt, StopOnRequest

    cfg, hp, started = plan.cfg, plan.hp, time.time()

    def wall() -> float:
        return wall_before + time.time() - started

    def checkpoint(m: Any, report: bool = True) -> None:
        folder.save_checkpoint(m, wall())
        if on_checkpoint is not None and report:
            on_checkpoint(int(m.num_timesteps), folder.checkpoint)

    if plan.resume and not folder.has_checkpoint:
        say(f"--resume: {folder.path} has no checkpoint yet: the run starts again from step 0", sys.stderr)
    callbacks = [Checkpoint(cfg.checkpoint_every, checkpoint)]
    callbacks += [import_name(name)(**kwargs) for name, kwargs in hp.callbacks] + extra
    select = None
    if hp.selection is not None:
        s = hp.selection
        select = SelectBest(
            s.every, s.episodes, s.metric, save_path=folder.path, condition=s.condition or cfg.scenario, limits=s.limits
        )
        callbacks.append(select)
    remaining = cfg.timesteps - int(model.num_timesteps)
    expected = remaining
    if hp.stop_at is not None and hp.stop_at < cfg.timesteps:  # not when --timesteps asks for fewer
        callbacks.append(StopAt(hp.stop_at))
        expected = min(remaining, hp.stop_at - int(model.num_timesteps))
    if progress_bar and _has_progress_bar() and expected > 0:
        callbacks.append(ProgressBar(expected))
    stop = StopOnRequest()
    with _signals_stop(stop):
        try:
            learn(model, remaining, callbacks, resume=plan.resume, folder=folder, stop=stop)
        except BrokenPipeError:  # a print to a closed pipe: the steps so far are kept, as on a signal
            stop.request(stop.signal or signal.SIGPIPE)
        checkpoint(model, report=not stop.requested)  # an interrupted trial is resumed from its folder
    if stop.requested:
        raise TrainingInterrupted(model.num_timesteps, folder.path, stop.signal)
    return _finish(plan, folder, model, select, wall())


def _finish(plan: Plan, folder: RunFolder, model: Any, select: Any, wall: float) -> dict[str, Any]:
    """``model.zip`` and ``policy.npz`` (the selected ones with SelectBest), then the manifest."""
    from baselines.training.callbacks import agent_of

    trained = agent_of(model, plan.cfg.algo)
    if select is None:
        replace_atomic(folder.path / "model.zip", model.save)
        weights = export_weights(model, folder.path)
    else:
        selection = select.finish(model, folder.path)
        weights = export_weights(model, folder.path, write=False)
    manifest = _manifest(plan, model, trained, folder, wall) | weights
    if select is not None:
        manifest["selection"] = selection
    if plan.cfg.eval_seeds > 0:  # the manifest's figures are those of the shipped (selected) actor
        actor = NumpyActor.load(weights["actor"], folder.path / weights["actor"]["file"])
        shipped = AgentPolicy(actor, trained.params, trained.dt, trained.max_torque, plan.cfg.algo,
                              action_map=trained.action_map, feature_set=trained.feature_set)  # fmt: skip
        seeds = validation_seeds(plan.cfg.eval_seeds, offset=MANIFEST_VALIDATION_OFFSET)
        manifest["evaluation"] = evaluation_record(shipped, plan.cfg.scenario, seeds)
    folder.write_manifest(manifest)
    return manifest


def _run_skrl(plan: Plan, folder: RunFolder, run: Any, wall_before: float, progress_bar: bool,
              on_checkpoint: Callable[[int, Path], None] | None, extra: list) -> dict[str, Any]:  # fmt: skip
    """:func:`_run` for the skrl trainer (:mod:`baselines.training.skrl_trainer`): the same
    checkpoints, selection, stop on a signal and files. ``extra`` are callables ``hook(run) -> bool``
    run at each rollout's start (True ends the training)."""
    from baselines.training.callbacks import StopOnRequest
    from baselines.training.skrl_trainer import CHECKPOINT_FILE, SkrlSelection

    cfg, hp, started = plan.cfg, plan.hp, time.time()

    def wall() -> float:
        return wall_before + time.time() - started

    def checkpoint(report: bool = True) -> None:
        folder.write_checkpoint(lambda new: run.save(new / CHECKPOINT_FILE), run.num_timesteps, wall())
        if on_checkpoint is not None and report:
            on_checkpoint(run.num_timesteps, folder.checkpoint)

    if plan.resume and not folder.has_checkpoint:
        say(f"--resume: {folder.path} has no checkpoint yet: the run starts again from step 0", sys.stderr)
    select = None
    if hp.selection is not None:
        select = SkrlSelection(hp.selection, folder.path, hp.selection.condition or cfg.scenario)
    last_checkpoint = run.num_timesteps
    bar = None
    if progress_bar and _has_progress_bar() and cfg.timesteps > run.num_timesteps:
        from tqdm import tqdm

        bar = tqdm(total=cfg.timesteps, initial=run.num_timesteps, unit="step", dynamic_ncols=True)

    def on_rollout(r: Any) -> bool:
        nonlocal last_checkpoint
        steps = r.num_timesteps
        if steps - last_checkpoint >= cfg.checkpoint_every:
            last_checkpoint = steps
            checkpoint()
        if select is not None and select.due(steps):
            select.consider(r)
        if bar is not None:
            bar.update(steps - bar.n)
        return any([hook(r) for hook in extra])

    stop = StopOnRequest()
    with _signals_stop(stop):
        try:
            run.learn(cfg.timesteps - run.num_timesteps, on_rollout, stop)
        except BrokenPipeError:  # a print to a closed pipe: the steps so far are kept, as on a signal
            stop.request(stop.signal or signal.SIGPIPE)
        finally:
            if bar is not None:
                with contextlib.suppress(OSError):
                    bar.close()
        checkpoint(report=not stop.requested)
    if stop.requested:
        raise TrainingInterrupted(run.num_timesteps, folder.path, stop.signal)
    return _finish_skrl(plan, folder, run, select, wall())


def _finish_skrl(plan: Plan, folder: RunFolder, run: Any, select: Any, wall: float) -> dict[str, Any]:
    """``policy.npz`` (the selected actor with SelectBest, else the final one), then the manifest."""
    from baselines.training.skrl_trainer import versions, write_weights

    actor, selection = (run.actor(), None) if select is None else select.finish(run)
    weights = write_weights(actor, folder.path)
    shipped = run.agent_policy(actor, plan.cfg.algo)
    manifest = _manifest(plan, run, shipped, folder, wall) | weights
    manifest["trainer"] = {"name": Trainer.SKRL.value, **versions()}
    if selection is not None:
        manifest["selection"] = selection
    if plan.cfg.eval_seeds > 0:
        seeds = validation_seeds(plan.cfg.eval_seeds, offset=MANIFEST_VALIDATION_OFFSET)
        manifest["evaluation"] = evaluation_record(shipped, plan.cfg.scenario, seeds)
    folder.write_manifest(manifest)
    return manifest
