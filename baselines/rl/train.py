"""Train PPO, SAC or TD3 on FlexibleJoint-v0 with stable-baselines3, resumably: ``flexjoint train``.

The hyperparameters are rl-zoo3 blocks (:mod:`baselines.rl.hyperparams`), the env is the one
training pipeline (:func:`baselines.rl.vec_env.make_training_env`), the files are a
:class:`~baselines.rl.run_folder.RunFolder`, the model comes from
:func:`baselines.rl.model.build_model`, and the periodic work is done by the callbacks of
:mod:`baselines.rl.callbacks`. :func:`train` only puts them in order.

``--resume DIR`` continues an interrupted run from its last checkpoint; a finished run is
never overwritten unless ``--force`` is given. The manifest's evaluation is
:func:`baselines.benchmark.evaluation.evaluate` on held-out seeds 10000 + i.
"""

from __future__ import annotations

import dataclasses
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from baselines.rl.agents import AgentPolicy, Algo
from baselines.rl.hyperparams import ENV_ID, HyperParams, RunError, load_hyperparams
from baselines.rl.run_folder import RunConfig, RunFolder
from flexjoint_gym.scenarios import get_scenario

__all__ = ["EVALUATION_SEED", "RunError", "evaluation_record", "learn", "train"]

#: first seed of the manifest's held-out evaluation episodes
EVALUATION_SEED = 10_000
#: the medians the manifest records
EVALUATION_KEYS = (
    "e1_rmse",
    "e1_rmse_after",
    "steady_amplitude",
    "torque_rms",
    "torque_tv_rate",
    "saturation_fraction",
)


def _check_request(algo: str, scenario: str, seed: int, timesteps: int | None, checkpoint_every: int) -> Algo:
    a = Algo.parse(algo)
    get_scenario(scenario)
    if timesteps is not None and (isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps <= 0):
        raise RunError(f"--timesteps must be a positive integer, got {timesteps!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise RunError(f"--seed must be an integer in [0, 2**32), got {seed!r}")
    if isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int) or checkpoint_every <= 0:
        raise RunError(f"--checkpoint-every must be a positive integer, got {checkpoint_every!r}")
    return a


def evaluation_record(agent: Any, scenario: str, n_seeds: int, first_seed: int = EVALUATION_SEED) -> dict[str, Any]:
    """The manifest's evaluation: medians over the episodes that did not fail, and the failures counted."""
    from baselines.benchmark.evaluation import STEADY_FROM, evaluate

    seeds = [first_seed + i for i in range(n_seeds)]
    episodes = evaluate(agent, scenario, seeds)
    medians = {k: episodes.median(k) for k in EVALUATION_KEYS}
    return {
        **{k: (v if v == v else None) for k, v in medians.items()},  # JSON has no NaN
        "steady_from": STEADY_FROM,
        "seeds": seeds,
        "diverged": episodes.n_diverged,
        "lost_track": episodes.n_lost_track,
    }


def learn(model: Any, steps: int, callbacks: list, *, resume: bool, progress_bar: bool, folder: RunFolder) -> None:
    """``model.learn`` for ``steps`` more steps; a NaN update becomes a :class:`RunError` naming the checkpoint."""
    if steps <= 0:
        return
    try:
        model.learn(
            steps,
            callback=callbacks,
            progress_bar=progress_bar,
            reset_num_timesteps=not resume,
            tb_log_name=model_name(model),
        )
    except ValueError as err:  # torch.distributions rejects NaN parameters: the update diverged
        if "nan" not in str(err).lower():
            raise
        raise RunError(
            f"training diverged at step {model.num_timesteps}: the policy's parameters became NaN. "
            f"The last checkpoint ({folder.checkpoint}) holds the run before it; try a lower "
            "learning_rate, or continue from it with --resume"
        ) from None


def model_name(model: Any) -> str:
    return type(model).__name__.lower()


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def _new_config(a: Algo, folder: RunFolder, scenario, seed, timesteps, checkpoint_every, hyperparams, command):
    raw = load_hyperparams(a, hyperparams)
    hp = HyperParams.parse(raw)  # a bad block fails before anything is written
    steps = int(timesteps if timesteps is not None else hp.n_timesteps)
    default = (
        f"flexjoint train --algo {a.value} --scenario {scenario} --seed {seed} --timesteps {steps} "
        f"--out {shlex.quote(str(folder.path))}"
    )
    return RunConfig(a.value, scenario, int(seed), steps, int(checkpoint_every), raw, command or default)


def _manifest(cfg: RunConfig, hp: HyperParams, model: Any, agent: AgentPolicy, folder: RunFolder, wall: float):
    import torch

    return {
        "name": cfg.algo,
        "algo": cfg.algo,
        "env_id": ENV_ID,
        "scenario": cfg.scenario,
        "seed": cfg.seed,
        "timesteps": int(model.num_timesteps),
        "command": cfg.command,
        "resumed": folder.resumed(),
        "wall_seconds": round(wall, 1),
        "env_steps_per_second": round(model.num_timesteps / wall, 1) if wall > 0 else None,
        "dt": agent.dt,
        "max_torque": agent.max_torque,
        "action": hp.action_map.to_config(),
        "features": hp.feature_set.to_config(),
        "params": {k: float(v) for k, v in dataclasses.asdict(agent.params).items()},
        "hyperparams": cfg.hyperparams,
        "torch_threads": torch.get_num_threads(),
        "python": sys.version.split()[0],
    }


def train(
    algo: str,
    scenario: str = "tracking",
    seed: int = 0,
    timesteps: int | None = None,
    out: str | Path = "runs/run",
    *,
    resume: bool = False,
    force: bool = False,
    checkpoint_every: int = 50_000,
    hyperparams: Path | None = None,
    progress_bar: bool = True,
    evaluate_seeds: int = 5,
    command: str | None = None,
) -> dict[str, Any]:
    """Train (or resume) one agent into the run folder ``out``; returns the manifest."""
    import torch

    from baselines.rl.callbacks import Checkpoint, SelectBest, agent_of
    from baselines.rl.model import build_model, import_name
    from baselines.rl.vec_env import make_training_env

    torch.set_num_threads(1)
    folder = RunFolder(out)
    if resume:
        cfg = folder.resume()
    else:
        a = _check_request(algo, scenario, seed, timesteps, checkpoint_every)
        cfg = _new_config(a, folder, scenario, seed, timesteps, checkpoint_every, hyperparams, command)
        folder.start(cfg, force=force)
    a, hp = Algo.parse(cfg.algo), HyperParams.parse(cfg.hyperparams)
    venv = make_training_env(hp, cfg.scenario, cfg.seed)
    if resume and folder.has_checkpoint:
        model, venv, wall_before = folder.load_checkpoint(a.model_class, venv)
    else:
        model, wall_before = build_model(a, hp, venv, cfg.seed, folder.tensorboard), 0.0
    done_before, started = int(model.num_timesteps), time.time()

    def wall() -> float:
        return wall_before + time.time() - started

    callbacks = [Checkpoint(cfg.checkpoint_every, lambda m: folder.save_checkpoint(m, wall()))]
    callbacks += [import_name(name)(**kwargs) for name, kwargs in hp.callbacks]
    select = None
    if hp.selection is not None:
        s = hp.selection
        select = SelectBest(s.every, s.episodes, s.metric, save_path=folder.path, condition=cfg.scenario)
        callbacks.append(select)
    learn(
        model,
        cfg.timesteps - done_before,
        callbacks,
        resume=resume,
        progress_bar=progress_bar and _has_progress_bar(),
        folder=folder,
    )
    folder.save_checkpoint(model, wall())
    agent = agent_of(model, cfg.algo)
    if select is None:
        folder.save_model(model)
    else:
        selection = select.finish(model, folder.path)
    if resume:
        folder.note_resumed(command or f"flexjoint train --resume {shlex.quote(str(folder.path))}", done_before)
    manifest = _manifest(cfg, hp, model, agent, folder, wall())
    if select is not None:
        manifest["selection"] = selection
    venv.close()
    if evaluate_seeds > 0:  # the manifest's figures are those of the shipped (selected) model
        shipped = AgentPolicy(
            a.model_class.load(folder.path / "model.zip", device="cpu"),
            agent.params,
            agent.dt,
            agent.max_torque,
            cfg.algo,
            action_map=agent.action_map,
            feature_set=agent.feature_set,
        )
        manifest["evaluation"] = evaluation_record(shipped, cfg.scenario, evaluate_seeds)
    folder.write_manifest(manifest)
    return manifest
