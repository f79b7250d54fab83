"""A short PPO training run through ``baselines.rl.train.train``, shared by the exercise solutions.

It writes a hyperparameter file derived from ``baselines/hyperparams/ppo.yml`` (the
repository's PPO block) with the changes an exercise asks for, then calls the package's own
training function, so the run folder is a normal one: ``AgentPolicy.load(folder)`` loads it.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from baselines.benchmark.metrics import episode_metrics, rollout
from baselines.rl.agents import AgentPolicy, Algo
from baselines.rl.train import ENV_ID, HYPERPARAMS_DIR, load_hyperparams, train


def held_out(policy: Any, seeds: range, **env_kwargs: Any) -> tuple[list, int, Any]:
    """Episodes of ``tracking`` (with ``env_kwargs``) on held-out seeds 10000 + s.

    Returns the episodes that did not diverge, the number that did, and ``med(key)``, the
    median of a metric over the former (diverged episodes are counted, never averaged in).
    """
    env = gym.make(ENV_ID, scenario="tracking", **env_kwargs)
    rows = [episode_metrics(rollout(env, policy, 10_000 + s), transient_time=5.0) for s in seeds]
    ok = [r for r in rows if not r.terminated]

    def med(key: str) -> float:
        return float(np.median([getattr(r, key) for r in ok])) if ok else float("nan")

    return ok, len(rows) - len(ok), med


def train_ppo(
    out: Path,
    timesteps: int,
    *,
    reward_weights: dict[str, float] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    ppo: dict[str, Any] | None = None,
    seed: int = 0,
) -> AgentPolicy:
    """Train PPO on ``tracking`` for ``timesteps`` steps into ``out``; return the agent.

    ``reward_weights`` replaces entries of the YAML's reward weights; ``env_kwargs`` adds
    environment keywords (e.g. ``{"param_randomization": {"k": 0.4}}``); ``ppo`` replaces PPO
    hyperparameters (e.g. ``{"sde_sample_freq": -1}``). The network is
    [64, 64], as in examples/04_train_ppo.py, so that a few minutes of CPU go further.
    """
    hp = copy.deepcopy(load_hyperparams(Algo.PPO, HYPERPARAMS_DIR / "ppo_direct.yml"))
    hp.setdefault("policy_kwargs", {})["net_arch"] = [64, 64]
    kwargs = hp.setdefault("env_kwargs", {})
    if reward_weights:
        kwargs["reward_weights"] = {**kwargs.get("reward_weights", {}), **reward_weights}
    kwargs.update(env_kwargs or {})
    hp.update(ppo or {})
    out.mkdir(parents=True, exist_ok=True)
    hp_file = out.parent / f"{out.name}.hyperparams.yml"
    hp_file.write_text(yaml.safe_dump({ENV_ID: hp}, sort_keys=False))
    manifest = train(
        "ppo",
        scenario="tracking",
        seed=seed,
        timesteps=int(timesteps),
        out=out,
        force=True,
        checkpoint_every=10**9,
        hyperparams=hp_file,
        progress_bar=False,
        evaluate_seeds=0,
    )
    print(f"  trained {out.name}: {manifest['timesteps']} steps in {manifest['wall_seconds']:.0f} s", flush=True)
    return AgentPolicy.load(out)


def low_pass_vec_env(venv: Any, beta: float) -> Any:
    """An SB3 VecEnv wrapper applying ā_k = ā_{k−1} + β (a_k − ā_{k−1}) to the agent's actions.

    Placed above ``FeatureVecEnv``, so that the features' "previous action" is the filtered ā,
    the filter's state, and the policy stays Markov.
    """
    import numpy as np
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class LowPassAction(VecEnvWrapper):
        def __init__(self, inner: Any):
            super().__init__(inner)
            self.abar = np.zeros((self.num_envs, 1), dtype=np.float32)

        def reset(self):
            self.abar[:] = 0.0
            return self.venv.reset()

        def step_async(self, actions):
            a = np.clip(np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 1), -1.0, 1.0)
            self.abar = self.abar + beta * (a - self.abar)
            self.venv.step_async(self.abar.copy())

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            self.abar[dones] = 0.0
            return obs, rewards, dones, infos

    return LowPassAction(venv)


class FilteredAgent:
    """An ``AgentPolicy`` whose actions pass through the same low-pass filter, behind ``predict``."""

    def __init__(self, agent: AgentPolicy, beta: float):
        self.agent, self.beta, self.name = agent, float(beta), f"{agent.name}, low-pass β = {beta:g}"

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        import numpy as np

        obs = np.asarray(observation, dtype=np.float64)
        n = 1 if obs.ndim == 1 else obs.shape[0]
        integral, abar = (np.zeros(n), np.zeros(n)) if state is None else (state[0], state[1])
        if episode_start is not None:
            abar = np.where(np.asarray(episode_start, dtype=bool), 0.0, abar)
        action, (integral, _) = self.agent.predict(
            obs,
            state=None if state is None else (integral, abar),
            episode_start=episode_start,
            deterministic=deterministic,
        )
        abar = abar + self.beta * (np.clip(np.asarray(action, dtype=np.float64).reshape(n), -1.0, 1.0) - abar)
        out = abar.astype(np.float32)
        return (out if obs.ndim == 1 else out[:, None]), (integral, abar)


def train_ppo_low_pass(out: Path, timesteps: int, beta: float, *, seed: int = 0) -> FilteredAgent:
    """PPO on ``tracking`` with the repository's settings ([64, 64] network), its actions low-pass filtered."""
    import json

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from baselines.rl.features import FeatureVecEnv
    from flexjoint_gym.sb3 import SB3VecEnv

    torch.set_num_threads(1)
    hp = copy.deepcopy(load_hyperparams(Algo.PPO, HYPERPARAMS_DIR / "ppo_direct.yml"))
    venv = SB3VecEnv(int(hp["n_envs"]), scenario="tracking", **hp["env_kwargs"])
    venv.seed(seed)
    venv = VecNormalize(
        VecMonitor(low_pass_vec_env(FeatureVecEnv(venv), beta)),
        norm_obs=False,
        norm_reward=True,
        gamma=float(hp["gamma"]),
    )
    params, dt = venv.get_attr("params")[0], float(venv.get_attr("dt")[0])
    policy_kwargs = {**hp.get("policy_kwargs", {}), "net_arch": [64, 64]}
    keys = (
        "n_steps",
        "batch_size",
        "n_epochs",
        "gamma",
        "gae_lambda",
        "learning_rate",
        "clip_range",
        "ent_coef",
        "use_sde",
        "sde_sample_freq",
    )
    model = PPO(
        "MlpPolicy",
        venv,
        seed=seed,
        device="cpu",
        verbose=0,
        policy_kwargs=policy_kwargs,
        **{k: hp[k] for k in keys if k in hp},
    )
    model.learn(int(timesteps))
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    manifest = {
        "name": "ppo",
        "algo": "ppo",
        "dt": dt,
        "max_torque": float(venv.get_attr("max_torque")[0]),
        "params": {k: float(getattr(params, k)) for k in ("m", "k", "l", "g", "I", "J")},
        "low_pass_beta": beta,
        "timesteps": int(model.num_timesteps),
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    venv.close()
    print(f"  trained {out.name}: {model.num_timesteps} steps", flush=True)
    return FilteredAgent(AgentPolicy.load(out), beta)
