"""Trained RL agents behind the same ``predict`` interface as the controllers.

An agent is a stable-baselines3 model trained on :mod:`baselines.rl.features`; an
:class:`AgentPolicy` turns raw environment observations into those features (carrying
the integral of error and the previous action as SB3's recurrent ``state``), so that
:func:`baselines.benchmark.metrics.rollout`, SB3's ``evaluate_policy`` and the benchmark run it
exactly as they run the SMC.

The agents shipped with the package live in ``baselines/agents/<algo>/`` with a
``manifest.json`` (algorithm, seed, timesteps, the command that trained it, wall time,
evaluation figures). :func:`shipped` lists them and :func:`load_shipped` loads one.

.. warning::
   An SB3 model file is a zip holding pickled Python objects. Loading one from a stranger
   can execute code; load only files you trust. The shipped agents were produced by this
   repository's own ``flexjoint train`` command.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl import features as feat
from baselines.rl.actions import ActionMap
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.params import FlexibleJointParams

SHIPPED_DIR = Path(__file__).resolve().parents[1] / "agents"


class Algo(ChoiceEnum):
    """The stable-baselines3 algorithms this package trains."""

    PPO = "ppo"
    SAC = "sac"
    TD3 = "td3"

    @classmethod
    def parse(cls, value: str | Algo) -> Algo:
        return cls.coerce(value)

    @property
    def model_class(self) -> type:
        import stable_baselines3 as sb3

        return {Algo.PPO: sb3.PPO, Algo.SAC: sb3.SAC, Algo.TD3: sb3.TD3}[self]


class AgentPolicy:
    """A trained SB3 model acting on raw ``FlexibleJoint-v0`` observations.

    Args:
        model: the SB3 model (its observation space is :func:`baselines.rl.features.space`).
        params: the nominal model used for the features.
        dt: the control period [s] the agent was trained at (for ∫e1 dt).
        max_torque: the torque scale [N·m] it was trained with (informational).
        name: a label for tables and plots.
        action_map: how its actions become torque (:class:`baselines.rl.actions.ActionMap`;
            direct if omitted).
        feature_set: the optional features it was trained with (:class:`baselines.rl.features.FeatureSet`;
            all of them if omitted).
    """

    def __init__(
        self,
        model: Any,
        params: FlexibleJointParams,
        dt: float,
        max_torque: float = 100.0,
        name: str = "agent",
        action_map: ActionMap | None = None,
        feature_set: feat.FeatureSet | None = None,
    ):
        self.model = model
        self.action_map = action_map or ActionMap()
        self.feature_set = feature_set or feat.FeatureSet()
        self.params = params
        self.coeffs = params.coefficients()
        self.dt = float(dt)
        self.max_torque = float(max_torque)
        self.name = name
        self.env_max_torque = float(max_torque)  # the torque scale of the env it acts in

    def for_env(self, env: Any) -> AgentPolicy:
        """Adapt to an env, reading it once: its control period (for ∫e1 dt) and torque scale.

        The agent keeps its torques in N·m: in an env with a smaller ``max_torque`` its
        actions are rescaled and clipped there, as a real actuator limit would clip them.
        """
        self.dt = float(env.unwrapped.dt)
        self.env_max_torque = float(env.unwrapped.max_torque)
        return self

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, np.ndarray] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """SB3's ``PolicyPredictor``: the action, and the memory to pass back as ``state``."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs2 = obs.reshape(-1, obs.shape[-1])
        n = obs2.shape[0]
        if state is None:
            memory = feat.Memory.zeros(n)
        else:
            prev = feat.Memory(*state)
            memory = feat.advance(prev, obs2, prev.prev_action, self.dt)
            if episode_start is not None:
                memory = feat.reset_where(memory, episode_start)
        action, _ = self.model.predict(
            feat.features(obs2, memory, self.coeffs, self.feature_set), deterministic=deterministic
        )
        if not self.action_map.passes_through:
            env_action, applied = self.action_map.env_action(
                action, obs2, self.coeffs, self.max_torque, self.env_max_torque, prev=memory.prev_action
            )
            return (env_action[0] if single else env_action), (memory.integral, applied)
        scale = self.max_torque / self.env_max_torque
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(n, -1) * scale, -1.0, 1.0)
        # the memory holds the applied action in the agent's own units, as in training
        new_state = (memory.integral, action[:, 0] / scale)
        action = action.astype(np.float32)
        return (action[0] if single else action), new_state

    @classmethod
    def load(cls, folder: str | Path, *, device: str = "cpu") -> AgentPolicy:
        """Load ``folder/model.zip`` with the settings in ``folder/manifest.json``."""
        folder = Path(folder)
        manifest = json.loads((folder / "manifest.json").read_text())
        algo = Algo.parse(manifest["algo"])
        model = algo.model_class.load(folder / "model.zip", device=device)
        params = FlexibleJointParams(**manifest.get("params", {}))
        return cls(
            model,
            params,
            manifest["dt"],
            manifest.get("max_torque", 100.0),
            name=manifest.get("name", algo.value),
            action_map=ActionMap.from_config(manifest.get("action")),
            feature_set=feat.FeatureSet.from_config(manifest.get("features")),
        )


def shipped() -> dict[str, Path]:
    """The shipped agents: name → folder."""
    if not SHIPPED_DIR.is_dir():
        return {}
    return {p.name: p for p in sorted(SHIPPED_DIR.iterdir()) if (p / "manifest.json").is_file()}


def load_shipped(name: str) -> AgentPolicy:
    """Load a shipped agent by name (``ppo``, ``sac``, ``td3``)."""
    agents = shipped()
    if name not in agents:
        raise ValueError(f"no shipped agent {name!r}; shipped agents are {sorted(agents)}")
    return AgentPolicy.load(agents[name])
