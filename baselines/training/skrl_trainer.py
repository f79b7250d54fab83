"""PPO from skrl on the batched env: the torch-native trainer of ``flexjoint train`` (the ``torch-rl`` extra).

A recipe with ``trainer: skrl`` (``baselines/hyperparams/skrl/*.yml``) is trained by skrl's own PPO
agent (``skrl.agents.torch.ppo.PPO``) driven by skrl's ``StepTrainer``, one iteration at a time, so
that ``flexjoint train`` can checkpoint, select on validation episodes and stop on a signal between
iterations. Nothing of PPO is written here: only the env, the two models and the files.

The agent sees what the stable-baselines3 recipes see. :class:`SkrlVecEnv` is an skrl env wrapper
over the native vector env (``SAME_STEP`` autoreset, on the block's ``backend``: numpy, or the
torch backend's compiled kernel with ``backend: torch`` or ``flexjoint train --backend torch``) and
one :class:`~baselines.training.tracker.FeatureTracker`, the bookkeeping of both SB3 wrappers: the
same features, memory, action map and reward penalties (:class:`~baselines.inference.step.AgentStep`),
with torch tensors at skrl's side of the boundary. Why the env's numpy interface and not the torch
backend's tensor interface: the agent's step (the features and the tuned SMC under
``smc-residual``) is numpy, so tensors would cross to numpy at every step either way; and at the
few dozen copies a residual recipe trains on, the env is a few percent of a training step
(docs/speed.md).

A time limit is bootstrapped as SB3 does it: the reward of a truncated step gains γ·V(terminal
features) (:attr:`SkrlVecEnv.bootstrap`) and the step is reported to skrl as terminated, so that its
GAE stops there (skrl's own ``time_limit_bootstrap`` would evaluate V on the next episode's first
observation).

The block's keys: ``n_envs``, ``n_timesteps``, ``env_wrapper``, ``callback`` (``SelectBest`` without
``limits``), ``env_kwargs`` as for SB3; ``policy_kwargs`` with ``net_arch`` (``{pi: [...], vf:
[...]}``), ``activation_fn`` (``Tanh``, ``ReLU``), ``log_std_init`` and ``zero_actor`` (the actor's
last layer starts at zero: under ``smc-residual`` training starts as the tuned SMC);
``value_preprocessor: RunningStandardScaler`` or absent; every other key is a field of skrl's
``PPO_CFG`` (``rollouts``, ``learning_epochs``, ``mini_batches``, ``discount_factor``, ...).

Checkpoints are ``agent.pt``: the state dicts of the models, the optimizer and the value
preprocessor, read back with ``torch.load(weights_only=True)`` (tensors only, no pickled objects),
after the run folder has checked its sha256. The shipped policy is the actor's mean as
``policy.npz`` (:func:`export_actor`), what :class:`~baselines.inference.agents.AgentPolicy` loads.
"""

from __future__ import annotations

import dataclasses
import json
import math
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

try:
    import skrl
    import torch
    from gymnasium.vector import AutoresetMode
    from skrl.agents.torch.ppo import PPO, PPO_CFG
    from skrl.envs.wrappers.torch import Wrapper
    from skrl.memories.torch import RandomMemory
    from skrl.models.torch import GaussianMixin, Model
    from skrl.resources.preprocessors.torch import RunningStandardScaler
    from skrl.trainers.torch import StepTrainer
    from torch import nn
except ImportError as err:  # pragma: no cover
    raise ImportError(
        f"baselines.training.skrl_trainer needs the 'torch-rl' extra: pip install 'flexjoint-gym[torch-rl]' ({err})"
    ) from err

from baselines.benchmark.evaluation import evaluate
from baselines.benchmark.seeds import MAX_TRAINING_COPIES, training_seed, validation_seeds
from baselines.inference.actor import NumpyActor, sha256_file
from baselines.inference.agents import WEIGHTS_FILE, AgentPolicy
from baselines.inference.features import space
from baselines.results import replace_atomic, write_atomic
from baselines.training.hyperparams import HyperParams, RunError, Selection
from baselines.training.tracker import FeatureTracker
from flexjoint_gym.vector_env import FlexibleJointVectorEnv

__all__ = ["CHECKPOINT_FILE", "SkrlRun", "SkrlSelection", "SkrlVecEnv", "export_actor"]

#: the checkpoint's one model file
CHECKPOINT_FILE = "agent.pt"
#: the keys of a block that are not skrl's PPO_CFG fields
OWN_KEYS = ("policy_kwargs", "value_preprocessor")
ACTIVATIONS = {"Tanh": (nn.Tanh, "tanh"), "ReLU": (nn.ReLU, "relu")}
POLICY_KWARGS = ("net_arch", "activation_fn", "log_std_init", "zero_actor")
#: PPO_CFG's fields a block may set: its scalars (the schedulers, preprocessors and shaper are objects)
CFG_KEYS = tuple(
    f.name
    for f in dataclasses.fields(PPO_CFG)
    if f.name != "experiment" and not f.name.endswith(("_scheduler", "_scheduler_kwargs", "_preprocessor_kwargs"))
    and not f.name.endswith("preprocessor") and f.name not in ("rewards_shaper", "time_limit_bootstrap")
)  # fmt: skip


# -- the env --------------------------------------------------------------------------------------
class SkrlVecEnv(Wrapper):
    """N copies of ``FlexibleJoint-v0`` as skrl sees an env: features in, actions through the action map.

    Args:
        hp: the parsed block (``n_envs``, ``env_kwargs``, the action map and the features).
        scenario: the training scenario (a name or a :class:`~flexjoint_gym.scenarios.Scenario`).
        seed: the run's seed: copy i's first episode is ``training_seed(seed, i)``.

    :meth:`reset` and :meth:`step` return float32 tensors ``(N, 12)`` of features, rewards ``(N, 1)``
    (the env's less the action map's penalties) and bool ``(N, 1)`` terminated and truncated. A copy
    that ends is reset within the step (its next features are the new episode's); a time-limit end
    adds ``γ · bootstrap(terminal features)`` to its reward and is reported as terminated.
    """

    def __init__(self, hp: HyperParams, scenario: Any, seed: int):
        if hp.n_envs > MAX_TRAINING_COPIES or hp.n_envs < 2:
            raise RunError(f"the skrl trainer needs 2 to {MAX_TRAINING_COPIES} copies (n_envs), got {hp.n_envs}")
        venv = FlexibleJointVectorEnv(
            hp.n_envs, scenario, autoreset_mode=AutoresetMode.SAME_STEP, backend=hp.backend, **hp.env_kwargs
        )
        super().__init__(venv)
        self.venv = venv
        self.tracker = FeatureTracker(
            venv.num_envs,
            venv.params,
            venv.dt,
            venv.max_torque,
            action_map=hp.action_map,
            feature_set=hp.feature_set,
        )
        self.seeds = [training_seed(int(seed), i) for i in range(venv.num_envs)]
        self.discount = float(hp.model.get("discount_factor", PPO_CFG.discount_factor))
        #: V of terminal features for the time-limit bootstrap (set to the agent's value once it is built)
        self.bootstrap: Callable[[torch.Tensor], torch.Tensor] | None = None
        self._device = torch.device("cpu")

    # the spaces of one copy, as skrl's models and memory read them
    @property
    def observation_space(self):
        return space()

    @property
    def action_space(self):
        return self.venv.single_action_space

    @property
    def state_space(self):
        return None

    @property
    def num_envs(self) -> int:
        return self.venv.num_envs

    @property
    def num_agents(self) -> int:
        return 1

    def reset(self) -> tuple[torch.Tensor, dict[str, Any]]:
        seeds, self.seeds = self.seeds, None  # later resets continue each copy's stream
        obs, _ = self.venv.reset(seed=seeds)
        return torch.from_numpy(self.tracker.reset(obs)), {}

    def step(self, actions: torch.Tensor):
        a = actions.detach().cpu().numpy().astype(np.float64).reshape(self.num_envs, -1)
        obs, rewards, terminated, truncated, info = self.venv.step(self.tracker.act(a))
        dones = terminated | truncated
        after = obs
        if dones.any():
            after = obs.copy()
            for i in np.flatnonzero(dones):
                after[i] = info["final_obs"][i]
        rewards, finished = self.tracker.observe(after, np.asarray(rewards, dtype=np.float64), dones, next_obs=obs)
        r = torch.as_tensor(rewards, dtype=torch.float32).reshape(-1, 1)
        timeout = truncated & ~terminated
        if timeout.any() and self.bootstrap is not None:
            ended = np.flatnonzero(timeout)
            last = torch.from_numpy(self.tracker.step.features(finished, after)[ended])
            with torch.no_grad():
                r[ended] += self.discount * self.bootstrap(last).reshape(-1, 1).to(torch.float32)
        features = torch.from_numpy(self.tracker.features(obs))
        done = torch.from_numpy(dones).reshape(-1, 1)
        return features, r, done, torch.from_numpy(timeout).reshape(-1, 1), {}

    def state(self) -> None:
        return None

    def render(self, *args, **kwargs) -> None:
        return None

    def close(self) -> None:
        self.venv.close()


# -- the models -----------------------------------------------------------------------------------
def _mlp(sizes: list[int], activation: type, n_out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(a, b), activation()]
    return nn.Sequential(*layers, nn.Linear(sizes[-1], n_out))


class Policy(GaussianMixin, Model):
    """The actor: an MLP for the mean, a state-independent log standard deviation."""

    def __init__(self, observation_space, action_space, hidden: list[int], activation: type, log_std_init: float):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device="cpu")
        GaussianMixin.__init__(self, clip_actions=False, clip_log_std=True, min_log_std=-20.0, max_log_std=2.0)
        self.net = _mlp([self.num_observations, *hidden], activation, self.num_actions)
        self.log_std_parameter = nn.Parameter(torch.full((self.num_actions,), float(log_std_init)))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {"log_std": self.log_std_parameter}


class Value(Model):
    """The critic: an MLP to one value."""

    def __init__(self, observation_space, action_space, hidden: list[int], activation: type):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device="cpu")
        self.net = _mlp([self.num_observations, *hidden], activation, 1)

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {}

    def act(self, inputs, *, role=""):
        return self.compute(inputs, role)


def _policy_kwargs(raw: Any) -> tuple[list[int], list[int], str, float, bool]:
    kwargs = dict(raw or {})
    unknown = sorted(set(kwargs) - set(POLICY_KWARGS))
    if unknown:
        raise RunError(f"policy_kwargs of the skrl trainer takes {list(POLICY_KWARGS)}, got {unknown}")
    arch = kwargs.get("net_arch", {"pi": [64, 64], "vf": [64, 64]})
    if not isinstance(arch, dict) or sorted(arch) != ["pi", "vf"]:
        raise RunError(f"policy_kwargs.net_arch of the skrl trainer is {{pi: [...], vf: [...]}}, got {arch!r}")
    for key in ("pi", "vf"):
        if not isinstance(arch[key], list) or not all(isinstance(n, int) and n > 0 for n in arch[key]):
            raise RunError(f"policy_kwargs.net_arch.{key} must be a list of layer sizes, got {arch[key]!r}")
    activation = kwargs.get("activation_fn", "Tanh")
    if activation not in ACTIVATIONS:
        raise RunError(f"policy_kwargs.activation_fn must be one of {list(ACTIVATIONS)}, got {activation!r}")
    zero = kwargs.get("zero_actor", False)
    if not isinstance(zero, bool):
        raise RunError(f"policy_kwargs.zero_actor must be true or false, got {zero!r}")
    return arch["pi"], arch["vf"], activation, float(kwargs.get("log_std_init", 0.0)), zero


def check_block(hp: HyperParams) -> None:
    """Raise :class:`RunError` for a block the skrl trainer cannot run (nothing is built)."""
    if hp.normalize is not None:
        raise RunError("the skrl trainer has no VecNormalize: write value_preprocessor: RunningStandardScaler instead")
    if hp.noise is not None:
        raise RunError("the skrl trainer runs PPO: noise_type does not apply")
    if hp.policy != "MlpPolicy":
        raise RunError(f"the skrl trainer builds its own models from policy_kwargs; remove policy: {hp.policy}")
    if hp.selection is not None and hp.selection.limits:
        raise RunError("the skrl trainer's SelectBest does not take limits")
    if hp.callbacks:
        raise RunError(f"the skrl trainer runs SelectBest and StopAt only, got {[name for name, _ in hp.callbacks]}")
    if hp.stop_at is not None:
        raise RunError("the skrl trainer does not take StopAt: set n_timesteps (its learning rate is constant)")
    _policy_kwargs(hp.model.get("policy_kwargs"))
    pre = hp.model.get("value_preprocessor")
    if pre not in (None, "RunningStandardScaler"):
        raise RunError(f"value_preprocessor must be RunningStandardScaler or absent, got {pre!r}")
    unknown = sorted(set(hp.model) - set(CFG_KEYS) - set(OWN_KEYS))
    if unknown:
        raise RunError(f"the skrl trainer's PPO takes the keys {sorted(CFG_KEYS)}; unknown: {unknown}")


# -- a run ----------------------------------------------------------------------------------------
class SkrlRun:
    """One skrl PPO run: the env, the agent, its trainer and the env-steps done so far.

    Args:
        hp: the parsed block (``trainer: skrl``).
        scenario: the training scenario.
        seed: the run's seed (torch's generator, and the first training episodes).
    """

    def __init__(self, hp: HyperParams, scenario: Any, seed: int):
        check_block(hp)
        torch.manual_seed(int(seed))
        self.hp = hp
        self.env = SkrlVecEnv(hp, scenario, seed)
        pi, vf, activation, log_std_init, zero = _policy_kwargs(hp.model.get("policy_kwargs"))
        act = ACTIVATIONS[activation][0]
        obs_space, action_space = self.env.observation_space, self.env.action_space
        policy = Policy(obs_space, action_space, pi, act, log_std_init)
        if zero:
            last = policy.net[-1]
            with torch.no_grad():
                last.weight.zero_()
                last.bias.zero_()
        value = Value(obs_space, action_space, vf, act)
        cfg = {k: v for k, v in hp.model.items() if k not in OWN_KEYS}
        if hp.model.get("value_preprocessor") == "RunningStandardScaler":
            cfg["value_preprocessor"] = RunningStandardScaler
            cfg["value_preprocessor_kwargs"] = {"size": 1, "device": "cpu"}
        cfg["experiment"] = {"write_interval": 0, "checkpoint_interval": 0, "directory": "", "experiment_name": "run"}
        try:
            ppo_cfg = PPO_CFG(**cfg)
        except TypeError as err:
            raise RunError(f"the skrl PPO block: {err}") from None
        self.rollouts = int(ppo_cfg.rollouts)
        memory = RandomMemory(memory_size=self.rollouts, num_envs=self.env.num_envs, device="cpu")
        self.agent = PPO(
            models={"policy": policy, "value": value},
            memory=memory,
            observation_space=obs_space,
            action_space=action_space,
            device="cpu",
            cfg=ppo_cfg,
        )
        self.env.bootstrap = self._value
        self.trainer = StepTrainer(
            env=self.env,
            agents=self.agent,
            cfg={"timesteps": 1, "headless": True, "disable_progressbar": True, "close_environment_at_exit": False},
        )
        self.iterations = 0  # skrl's timesteps: one is a step of every copy
        self._start = 0  # the iteration this process began at (the agent counts its rollouts from it)

    @property
    def num_envs(self) -> int:
        return self.env.num_envs

    @property
    def num_timesteps(self) -> int:
        """Env-steps so far (over all copies), as SB3 counts them."""
        return self.iterations * self.num_envs

    @property
    def at_rollout_start(self) -> bool:
        """Before the first step, or right after an update (the agent's rollouts start where this
        process began, a checkpoint taken mid-rollout included: its partial rollout is not kept)."""
        return (self.iterations - self._start) % self.rollouts == 0

    def _value(self, features: torch.Tensor) -> torch.Tensor:
        values, _ = self.agent.value.act({"observations": features, "states": None}, role="value")
        return self.agent._value_preprocessor(values, inverse=True)

    def learn(self, steps: int, on_rollout: Callable[[SkrlRun], bool] | None = None, stop: Any = None) -> None:
        """Train ``steps`` more env-steps (rounded up to whole steps of every copy). At each rollout's
        start (after an update, and before the first step) ``on_rollout(self)`` runs, and training ends
        if it returns True; ``stop.requested`` (a signal) ends it at the next step."""
        end = self.iterations + -(-int(steps) // self.num_envs)
        total = max(end, 1)
        while self.iterations < end:
            if stop is not None and stop.requested:
                return
            if self.at_rollout_start and on_rollout is not None and on_rollout(self):
                return
            self.trainer.train(timestep=self.iterations, timesteps=total)
            self.iterations += 1
        if self.at_rollout_start and on_rollout is not None:
            on_rollout(self)

    def actor(self) -> NumpyActor:
        """The deterministic actor (the policy's mean, clipped to the action space) in numpy."""
        return export_actor(self.agent.policy)

    def agent_policy(self, actor: NumpyActor | None = None, name: str = "ppo") -> AgentPolicy:
        """``actor`` (the current one if omitted) as the agent it is evaluated and shipped as."""
        t = self.env.tracker
        return AgentPolicy(actor or self.actor(), t.params, t.dt, t.max_torque, name,
                           action_map=t.action_map, feature_set=t.feature_set)  # fmt: skip

    # -- checkpoints ------------------------------------------------------------------------
    def modules(self) -> dict[str, Any]:
        out = {"policy": self.agent.policy, "value": self.agent.value, "optimizer": self.agent.optimizer}
        if "value_preprocessor" in self.agent.checkpoint_modules:
            out["value_preprocessor"] = self.agent.checkpoint_modules["value_preprocessor"]
        return out

    def save(self, path: Path) -> None:
        """The state dicts of the models, the optimizer and the value preprocessor, as ``path``."""
        torch.save({name: m.state_dict() for name, m in self.modules().items()}, path)

    def load(self, path: Path, steps: int) -> None:
        """The checkpoint ``path`` of this run at ``steps`` env-steps (tensors only: ``weights_only``)."""
        state = torch.load(path, map_location="cpu", weights_only=True)
        modules = self.modules()
        if sorted(state) != sorted(modules):
            raise RunError(f"{path}: holds {sorted(state)}, this run's checkpoint has {sorted(modules)}")
        for name, module in modules.items():
            module.load_state_dict(state[name])
        if steps % self.num_envs:
            raise RunError(f"{path}: {steps} env-steps are not whole steps of {self.num_envs} copies")
        self.iterations = self._start = steps // self.num_envs

    def close(self) -> None:
        self.env.close()


def export_actor(policy: Policy) -> NumpyActor:
    """The mean of an skrl :class:`Policy` as a :class:`~baselines.inference.actor.NumpyActor`: its
    linear layers and activations, the actions clipped to the action space as SB3's PPO clips them."""
    weights, biases, layers = [], [], []
    names = {cls: name for cls, name in ACTIVATIONS.values()}
    for m in policy.net:
        if isinstance(m, nn.Linear):
            layers.append(("linear", len(weights)))
            weights.append(m.weight.detach().cpu().numpy().astype(np.float32, copy=True))
            biases.append(m.bias.detach().cpu().numpy().astype(np.float32, copy=True))
        else:
            layers.append(("activation", names[type(m)]))
    space_ = policy.action_space
    low, high = (np.asarray(b, dtype=np.float32) for b in (space_.low, space_.high))
    return NumpyActor(tuple(weights), tuple(biases), tuple(layers), "none", "clip", low, high)


def write_weights(actor: NumpyActor, folder: Path) -> dict[str, Any]:
    """``folder/policy.npz`` of ``actor``; the manifest's ``actor`` and ``files`` entries."""
    path = Path(folder) / WEIGHTS_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    replace_atomic(path, actor.save)
    return {"actor": actor.spec(WEIGHTS_FILE), "files": {WEIGHTS_FILE: sha256_file(path)}}


# -- selection on validation episodes ---------------------------------------------------------------
class SkrlSelection:
    """``SelectBest`` for an skrl run: the same record (``selection.json``), seeds, metric and rule.

    Every ``every`` env-steps (at a rollout's start, and at step 0 of a fresh run) the deterministic
    actor is scored on the selection's validation episodes; the one with the fewest failed episodes,
    then the lowest median of the metric, is kept as ``best/policy.npz``. The history holds ``[step,
    median, failed, seconds]``, ``seconds`` the wall time of training so far (evaluations included,
    continued across a resume), as :class:`~baselines.training.callbacks.SelectBest` writes it.
    """

    def __init__(self, selection: Selection, folder: Path, condition: Any):
        self.selection, self.folder = selection, Path(folder)
        self.conditions = [condition] if isinstance(condition, str) else list(condition)
        path = self.folder / "selection.json"
        if path.is_file():
            self.record = json.loads(path.read_text())
        else:
            s = selection
            self.record = {"every": s.every, "episodes": s.episodes, "metric": s.metric,
                           "seeds": validation_seeds(s.episodes), "history": [], "best": None}  # fmt: skip
        history = self.record["history"]
        self.last = history[-1][0] if history else None
        self._clock = time.perf_counter() - (history[-1][3] if history else 0.0)

    def score(self, agent: AgentPolicy) -> tuple[float, int]:
        medians, failed = [], 0
        for condition in self.conditions:
            episodes = evaluate(agent.for_env, condition, self.record["seeds"])
            medians.append(episodes.median(self.selection.metric))
            failed += episodes.n_failed
        if not all(math.isfinite(v) for v in medians):
            return math.inf, failed
        return (medians[0] if len(medians) == 1 else statistics.geometric_mean(medians)), failed

    def due(self, steps: int) -> bool:
        return self.last is None or steps - self.last >= self.selection.every

    def consider(self, run: SkrlRun) -> None:
        step, actor = run.num_timesteps, run.actor()
        value, failed = self.score(run.agent_policy(actor))
        stored = value if math.isfinite(value) else None
        self.record["history"].append([step, stored, failed, round(time.perf_counter() - self._clock, 3)])
        best = self.record["best"]
        rank = (failed, math.inf if stored is None else stored)
        if best is None or rank < (best["failed"], math.inf if best["value"] is None else best["value"]):
            self.record["best"] = {"step": step, "value": stored, "failed": failed}
            write_weights(actor, self.folder / "best")
        write_atomic(self.folder / "selection.json", json.dumps(self.record, indent=2))
        self.last = step

    def finish(self, run: SkrlRun) -> tuple[NumpyActor, dict[str, Any]]:
        """Score the final actor (unless just scored); the selected actor and the record."""
        if self.last != run.num_timesteps:
            self.consider(run)
        spec = run.actor().spec(WEIGHTS_FILE)
        return NumpyActor.load(spec, self.folder / "best" / WEIGHTS_FILE), self.record


def versions() -> dict[str, str]:
    """The trainer's versions, for the manifest."""
    return {"skrl": skrl.__version__, "torch": torch.__version__}
