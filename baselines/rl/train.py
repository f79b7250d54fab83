"""Train PPO, SAC or TD3 on FlexibleJoint-v0 with stable-baselines3, resumably.

Hyperparameters live in ``baselines/hyperparams/<algo>.yml``, one block per env id, in the
style of rl-baselines3-zoo. A run folder holds::

    config.json        the run's arguments and hyperparameters (written first)
    checkpoint/        the last checkpoint: model.zip, replay_buffer.pkl (off-policy),
                       state.json (steps done, wall time); every file replaced atomically
    tb/                TensorBoard logs, if tensorboard is installed
    model.zip          the final model, or with ``select_best`` the selected one
    best/, selection.json, final_model.zip
                       with ``select_best``: the best checkpoint so far, the validation
                       history, and the final model
    manifest.json      written last: algorithm, seed, timesteps, command, wall time,
                       throughput and evaluation figures; its presence marks a finished run

``select_best: {every: N, episodes: M, metric: NAME}`` in a hyperparameter block evaluates the
deterministic policy every N steps on M validation episodes (seeds 20000 + i, apart from the
manifest's held-out 10000 + i and the benchmark's 0-4) and ships the checkpoint with the lowest
median ``NAME`` (see :data:`SELECT_METRICS`): early stopping on a validation set, as the zoo's
``EvalCallback`` keeps a best model. Evaluating does not change the training: the same seed
gives the same run with or without it. The history is a log: a resumed run appends to it (the
evaluations between the last checkpoint and an interruption stay, and their steps come again).

``--resume DIR`` continues an interrupted run from its last checkpoint; a finished run is
never overwritten unless ``--force`` is given.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shlex
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.results import replace_atomic, write_atomic
from baselines.rl.agents import AgentPolicy, Algo
from baselines.rl.features import ActionMap, FeatureSet, FeatureVecEnv, OddMlpPolicy
from flexjoint_gym.scenarios import get_scenario

ENV_ID = "FlexibleJoint-v0"
HYPERPARAMS_DIR = Path(__file__).resolve().parents[1] / "hyperparams"
_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")


class RunError(RuntimeError):
    """A training request that cannot be carried out (bad input, or a run in the way)."""


def _save_atomic(save: Any, path: Path) -> None:
    """Call ``save(tmp_path)`` (an SB3 saver), then move the file into place."""
    replace_atomic(path, save)


def load_hyperparams(algo: Algo, path: Path | None = None, env_id: str = ENV_ID) -> dict[str, Any]:
    """The hyperparameter block of ``env_id`` in ``<algo>.yml`` (a copy)."""
    import yaml

    path = Path(path or HYPERPARAMS_DIR / f"{algo.value}.yml")
    if not path.is_file():
        raise RunError(f"--hyperparams: no such file {path}")
    blocks = yaml.safe_load(path.read_text())
    if not isinstance(blocks, dict):
        raise RunError(f"{path} must map env ids to hyperparameter blocks, got {type(blocks).__name__}")
    if env_id not in blocks:
        raise RunError(f"{path} has no block for {env_id}; blocks: {sorted(blocks)}")
    return json.loads(json.dumps(blocks[env_id]))


def _policy(name: str) -> Any:
    """YAML's policy: SB3's own names, or this package's :class:`~baselines.rl.features.OddMlpPolicy`."""
    return OddMlpPolicy if name == "OddMlpPolicy" else name


def _policy_kwargs(raw: dict[str, Any] | None) -> dict[str, Any]:
    """YAML's policy_kwargs, with the activation named (no eval of strings, unlike the zoo)."""
    import torch

    kwargs = dict(raw or {})
    if "activation_fn" in kwargs:
        name = kwargs["activation_fn"]
        if name not in _ACTIVATIONS:
            raise RunError(f"policy_kwargs.activation_fn must be one of {_ACTIVATIONS}, got {name!r}")
        kwargs["activation_fn"] = getattr(torch.nn, name)
    return kwargs


#: first seed of the validation episodes of ``select_best``
VALIDATION_SEED = 20_000
#: the metrics ``select_best`` can minimize (medians over the validation episodes)
SELECT_METRICS = ("e1_rmse", "e1_rmse_after", "steady_amplitude", "torque_rms", "torque_tv_rate")


@dataclass(frozen=True)
class Selection:
    """The ``select_best`` block: evaluate every ``every`` steps on ``episodes`` validation
    episodes and keep the checkpoint with the lowest median ``metric``."""

    every: int
    episodes: int = 10
    metric: str = "e1_rmse_after"

    def __post_init__(self):
        for name in ("every", "episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise RunError(f"select_best.{name} must be a positive integer, got {value!r}")
        if self.metric not in SELECT_METRICS:
            raise RunError(f"select_best.metric must be one of {SELECT_METRICS}, got {self.metric!r}")

    @classmethod
    def from_config(cls, raw: dict[str, Any] | None) -> Selection | None:
        if raw is None:
            return None
        if not isinstance(raw, dict):
            raise RunError(f"select_best must be a mapping (every, episodes, metric), got {raw!r}")
        try:
            return cls(**raw)
        except TypeError as err:
            raise RunError(f"select_best: {err}") from None


@dataclass(frozen=True)
class TrainConfig:
    algo: str
    scenario: str
    seed: int
    timesteps: int
    checkpoint_every: int
    hyperparams: dict
    command: str = ""  # the command that started the run

    def to_json(self) -> str:
        return json.dumps(self.__dict__, indent=2)


def make_vec_env(hp: dict[str, Any], scenario: str, seed: int):
    """The training VecEnv: native batched env → SB3 adapter → features → monitor."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from flexjoint_gym.sb3 import SB3VecEnv

    venv = SB3VecEnv(int(hp.get("n_envs", 1)), scenario=scenario, **hp.get("env_kwargs", {}))
    venv.seed(seed)
    action_map, feature_set = ActionMap.from_config(hp.get("action")), FeatureSet.from_config(hp.get("features"))
    venv = VecMonitor(FeatureVecEnv(venv, action_map=action_map, feature_set=feature_set))
    if hp.get("normalize_reward", False):
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=hp.get("gamma", 0.99))
    return venv


def _model_kwargs(algo: Algo, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    kwargs = {
        k: v
        for k, v in hp.items()
        if k
        not in {
            "n_envs",
            "env_kwargs",
            "normalize_reward",
            "policy",
            "noise_std",
            "n_timesteps",
            "action",
            "features",
            "select_best",
        }
    }
    kwargs["policy_kwargs"] = _policy_kwargs(kwargs.get("policy_kwargs"))
    if "noise_std" in hp:
        from stable_baselines3.common.noise import NormalActionNoise

        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), hp["noise_std"] * np.ones(n_actions))
    if "train_freq" in kwargs and isinstance(kwargs["train_freq"], list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    for key in ("learning_rate", "clip_range"):
        if isinstance(kwargs.get(key), str):
            kwargs[key] = _schedule(key, kwargs[key])
    return kwargs


def _schedule(key: str, text: str):
    """The zoo's ``lin_<value>``: linear from value at the start of training to 0 at its end.

    A number written as text (YAML reads ``3e-4``, without a dot, as a string) is that number.
    """
    from stable_baselines3.common.utils import LinearSchedule

    try:
        return float(text)
    except ValueError:
        pass
    prefix, _, value = text.partition("_")
    try:
        start = float(value)
    except ValueError:
        start = math.nan
    if prefix != "lin" or not (math.isfinite(start) and start > 0):
        raise RunError(f"{key} must be a positive number or 'lin_<positive number>', got {text!r}")
    return LinearSchedule(start, 0.0, 1.0)


def _checkpoint_callback(run: Path, every: int, started: float, done_before: float):
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    class AtomicCheckpoint(BaseCallback):
        """Every ``every`` steps, replace the checkpoint files one by one, state.json last.

        A checkpoint is taken when a rollout starts, i.e. after the update on the steps
        collected so far: a PPO checkpoint never counts the steps of a half-collected rollout
        (which a resumed run would collect again), and an off-policy checkpoint holds every
        counted step in its replay buffer (``_on_step`` comes before the step is stored).
        """

        def __init__(self):
            super().__init__()
            self.last = 0

        def _on_training_start(self) -> None:
            self.last = self.model.num_timesteps  # a resumed run does not checkpoint at once

        def _on_rollout_start(self) -> None:
            if self.model.num_timesteps - self.last >= every:
                self.last = self.model.num_timesteps
                save_checkpoint(self.model, run, started, done_before)

        def _on_step(self) -> bool:
            return True

    def save_checkpoint(model, run_dir, t0, before):
        ck = run_dir / "checkpoint"
        _save_atomic(model.save, ck / "model.zip")
        if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
            _save_atomic(model.save_replay_buffer, ck / "replay_buffer.pkl")
        env = model.get_env()
        if isinstance(env, VecNormalize):
            _save_atomic(env.save, ck / "vecnormalize.pkl")
        state = {"num_timesteps": int(model.num_timesteps), "wall_seconds": before + time.time() - t0}
        write_atomic(ck / "state.json", json.dumps(state))

    return AtomicCheckpoint(), save_checkpoint


def _selection_callback(run: Path, selection: Selection, agent: Any, scenario: str):
    """The ``select_best`` callback, and ``finish(model)``: score the final model, put the
    selected one in ``run/model.zip`` and return the selection record. The record and the best
    checkpoint survive an interruption (``selection.json``, ``best/model.zip``), so a resumed run
    continues the same selection."""
    from stable_baselines3.common.callbacks import BaseCallback

    path = run / "selection.json"
    record = (
        json.loads(path.read_text())
        if path.is_file()
        else {
            **dataclasses.asdict(selection),
            "seeds": [VALIDATION_SEED + i for i in range(selection.episodes)],
            "history": [],
            "best": None,
        }
    )

    def score(model) -> float:
        value = evaluate_agent(agent(model), scenario, selection.episodes, VALIDATION_SEED)[selection.metric]
        return math.inf if value is None else float(value)

    def consider(model) -> None:
        step, value = int(model.num_timesteps), score(model)
        stored = value if math.isfinite(value) else None  # JSON has no infinity
        record["history"].append([step, stored])
        best = record["best"]
        if best is None or (stored is not None and (best["value"] is None or value < best["value"])):
            _save_atomic(model.save, run / "best" / "model.zip")
            record["best"] = {"step": step, "value": stored}
        write_atomic(path, json.dumps(record, indent=2))

    class SelectBest(BaseCallback):
        def __init__(self):
            super().__init__()
            self.last = 0

        def _on_training_start(self) -> None:
            self.last = self.model.num_timesteps

        def _on_rollout_start(self) -> None:
            if self.model.num_timesteps - self.last >= selection.every:
                self.last = self.model.num_timesteps
                consider(self.model)

        def _on_step(self) -> bool:
            return True

    def finish(model) -> dict[str, Any]:
        if not record["history"] or record["history"][-1][0] != model.num_timesteps:
            consider(model)
        _save_atomic(model.save, run / "final_model.zip")
        replace_atomic(run / "model.zip", lambda tmp: shutil.copyfile(run / "best" / "model.zip", tmp))
        return record

    return SelectBest(), finish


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
    """Train (or resume) one agent and write its run folder; returns the manifest."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    run = Path(out)
    if resume:
        if not (run / "config.json").is_file():
            raise RunError(f"--resume: {run} holds no run (no config.json)")
        if (run / "manifest.json").is_file():
            raise RunError(f"--resume: the run in {run} is already finished (manifest.json exists)")
        cfg = TrainConfig(**json.loads((run / "config.json").read_text()))
    else:
        a = Algo.parse(algo)
        get_scenario(scenario)
        if timesteps is not None and (not isinstance(timesteps, int) or timesteps <= 0):
            raise RunError(f"--timesteps must be a positive integer, got {timesteps!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
            raise RunError(f"--seed must be an integer in [0, 2**32), got {seed!r}")
        if not isinstance(checkpoint_every, int) or checkpoint_every <= 0:
            raise RunError(f"--checkpoint-every must be a positive integer, got {checkpoint_every!r}")
        if run.exists() and not run.is_dir():
            raise RunError(f"{run} is a file, not a run folder")
        if run.exists() and any(run.iterdir()):
            finished = (run / "manifest.json").is_file()
            if not force:
                what = "a finished run" if finished else "an unfinished run (continue it with --resume)"
                raise RunError(f"{run} already holds {what}; pass --force to replace it")
            shutil.rmtree(run)
        hp = load_hyperparams(a, hyperparams)
        Selection.from_config(hp.get("select_best"))  # a bad block fails before anything is written
        steps = int(timesteps if timesteps is not None else float(hp.get("n_timesteps", 100_000)))
        default = (
            f"flexjoint train --algo {a.value} --scenario {scenario} --seed {seed} --timesteps {steps} "
            f"--out {shlex.quote(str(run))}"
        )
        cfg = TrainConfig(a.value, scenario, int(seed), steps, int(checkpoint_every), hp, command or default)
        write_atomic(run / "config.json", cfg.to_json())

    a = Algo.parse(cfg.algo)
    hp = cfg.hyperparams
    venv = make_vec_env(hp, cfg.scenario, cfg.seed)
    nominal = venv.get_attr("params")[0]
    dt, max_torque = float(venv.get_attr("dt")[0]), float(venv.get_attr("max_torque")[0])
    action_map, feature_set = ActionMap.from_config(hp.get("action")), FeatureSet.from_config(hp.get("features"))

    def agent(m) -> AgentPolicy:
        """The model as the policy it is evaluated as: on the nominal model, with its action map and features."""
        return AgentPolicy(m, nominal, dt, max_torque, a.value, action_map=action_map, feature_set=feature_set)

    tb = str(run / "tb") if _has_tensorboard() else None
    state_file = run / "checkpoint" / "state.json"
    if resume and state_file.is_file():
        state = json.loads(state_file.read_text())
        if (run / "checkpoint" / "vecnormalize.pkl").is_file() and isinstance(venv, VecNormalize):
            venv = VecNormalize.load(str(run / "checkpoint" / "vecnormalize.pkl"), venv.venv)
        model = a.model_class.load(run / "checkpoint" / "model.zip", env=venv, device="cpu", tensorboard_log=tb)
        if (run / "checkpoint" / "replay_buffer.pkl").is_file():
            model.load_replay_buffer(run / "checkpoint" / "replay_buffer.pkl")
        # the model's own count: state.json is replaced last, so it may lag a newer model.zip
        done_before, wall_before = int(model.num_timesteps), float(state["wall_seconds"])
    else:
        kwargs = _model_kwargs(a, hp, venv.action_space.shape[0])
        model = a.model_class(
            _policy(hp.get("policy", "MlpPolicy")),
            venv,
            seed=cfg.seed,
            device="cpu",
            tensorboard_log=tb,
            verbose=0,
            **kwargs,
        )
        done_before, wall_before = 0, 0.0
    t0 = time.time()
    callback, save_checkpoint = _checkpoint_callback(run, cfg.checkpoint_every, t0, wall_before)
    selection = Selection.from_config(hp.get("select_best"))
    if selection is not None:
        select, finish_selection = _selection_callback(run, selection, agent, cfg.scenario)
        callback = [callback, select]
    remaining = cfg.timesteps - done_before
    if remaining > 0:
        try:
            model.learn(
                remaining,
                callback=callback,
                progress_bar=progress_bar and _has_progress_bar(),
                reset_num_timesteps=not resume,
                tb_log_name=a.value,
            )
        except ValueError as err:  # torch.distributions rejects NaN parameters: the update diverged
            if "nan" not in str(err).lower():
                raise
            raise RunError(
                f"training diverged at step {model.num_timesteps}: the policy's parameters became NaN. "
                f"The last checkpoint ({run / 'checkpoint'}) holds the run before it; try a lower "
                "learning_rate, or continue from it with --resume"
            ) from None
    wall = wall_before + time.time() - t0
    save_checkpoint(model, run, t0, wall_before)
    if selection is None:
        _save_atomic(model.save, run / "model.zip")
    else:
        selected = finish_selection(model)
    if resume:
        resumed = json.loads((run / "resumed.json").read_text()) if (run / "resumed.json").is_file() else []
        resumed.append(
            {"command": command or f"flexjoint train --resume {shlex.quote(str(run))}", "from_step": done_before}
        )
        write_atomic(run / "resumed.json", json.dumps(resumed, indent=2))
    manifest = {
        "name": a.value,
        "algo": a.value,
        "env_id": ENV_ID,
        "scenario": cfg.scenario,
        "seed": cfg.seed,
        "timesteps": int(model.num_timesteps),
        "command": cfg.command or command,
        "resumed": json.loads((run / "resumed.json").read_text()) if (run / "resumed.json").is_file() else [],
        "wall_seconds": round(wall, 1),
        "env_steps_per_second": round(model.num_timesteps / wall, 1) if wall > 0 else None,
        "dt": dt,
        "max_torque": max_torque,
        "action": action_map.to_config(),
        "features": feature_set.to_config(),
        "params": {k: float(v) for k, v in dataclasses.asdict(nominal).items()},
        "hyperparams": hp,
        **({"selection": selected} if selection is not None else {}),
        "torch_threads": torch.get_num_threads(),
        "python": sys.version.split()[0],
    }
    venv.close()
    if evaluate_seeds > 0:
        if selection is not None:  # the manifest's figures are those of the shipped (selected) model
            model = a.model_class.load(run / "model.zip", device="cpu")
        manifest["evaluation"] = evaluate_agent(agent(model), cfg.scenario, evaluate_seeds)
    write_atomic(run / "manifest.json", json.dumps(manifest, indent=2))
    return manifest


def evaluate_agent(policy: Any, scenario: str, n_seeds: int, first_seed: int = 10_000) -> dict[str, Any]:
    """Median metrics over ``n_seeds`` episodes (seeds ``first_seed + i``), through the one rollout."""
    import gymnasium as gym

    from baselines.benchmark.compare import STEADY_FROM  # e1_rmse_after as the benchmark defines it (t > 5 s)
    from baselines.benchmark.metrics import episode_metrics, rollout

    env = gym.make(ENV_ID, scenario=scenario)
    rows = [episode_metrics(rollout(env, policy, first_seed + i), transient_time=STEADY_FROM) for i in range(n_seeds)]
    keys = ("e1_rmse", "e1_rmse_after", "steady_amplitude", "torque_rms", "torque_tv_rate", "saturation_fraction")
    out = {k: float(np.median([getattr(r, k) for r in rows])) for k in keys}
    out["steady_from"] = STEADY_FROM
    out["seeds"] = [first_seed + i for i in range(n_seeds)]
    out["terminated"] = int(sum(r.terminated for r in rows))
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True
