"""The training env of ``flexjoint train``: the one pipeline, batched, for stable-baselines3.

:func:`make_training_env` builds it, and every trainer in this repository calls it
(``flexjoint train``, ``examples/04_train_ppo.py``, the exercises)::

    SB3VecEnv (N plants stepped as one batch) → TrainingSeeds → FeatureVecEnv → VecMonitor → VecNormalize

:class:`TrainingSeeds` keeps every training episode out of the benchmark and validation sets:
``seed(s)`` (which SB3 calls with the model's seed) starts copy i at
:func:`baselines.benchmark.seeds.training_seed` (s, i) ≥ 2,000,000.

:class:`FeatureVecEnv` is the batched twin of the Gymnasium
:class:`~baselines.training.wrappers.FeatureWrapper` (which rl-zoo3 uses): both run one
:class:`~baselines.training.tracker.FeatureTracker`. Needs stable-baselines3 (the ``rl`` extra).
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor, VecNormalize
except ImportError as err:  # pragma: no cover
    raise ImportError(
        f"baselines.training.vec_env needs the 'rl' extra: pip install 'flexjoint-gym[rl]' ({err})"
    ) from err

from baselines.benchmark.seeds import MAX_TRAINING_COPIES, training_seed
from baselines.inference.actions import ActionMap
from baselines.inference.features import FeatureSet, space
from baselines.training.hyperparams import HyperParams
from baselines.training.tracker import FeatureTracker
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.sb3 import SB3VecEnv

__all__ = ["FeatureVecEnv", "TrainingSeeds", "make_training_env"]


class TrainingSeeds(VecEnvWrapper):
    """``seed(s)`` seeds copy i with ``training_seed(s, i)``: the training set of seeds, never a
    benchmark or validation episode. ``venv`` seeds copy i with ``seed + i``, as SB3's
    ``DummyVecEnv`` and :class:`flexjoint_gym.sb3.SB3VecEnv` do."""

    def __init__(self, venv: Any):
        if venv.num_envs > MAX_TRAINING_COPIES:
            raise ValueError(f"a training run has at most {MAX_TRAINING_COPIES} copies (n_envs), got {venv.num_envs}")
        super().__init__(venv)

    def seed(self, seed: int | None = None):
        if seed is None:
            return self.venv.seed(None)
        return self.venv.seed(training_seed(int(seed), 0))  # copy i: training_seed(s, 0) + i == training_seed(s, i)

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


class FeatureVecEnv(VecEnvWrapper):
    """An SB3 ``VecEnvWrapper`` that turns raw observations into features and maps the actions.

    Args:
        venv: an SB3 VecEnv of ``FlexibleJoint-v0`` (e.g. :class:`flexjoint_gym.sb3.SB3VecEnv`).
        params: the nominal model (``venv.get_attr("params")[0]`` if omitted).
        dt: the control period [s] (``venv.get_attr("dt")[0]`` if omitted).
        action_map: how the agent's actions become the env's torque (direct if omitted).
        feature_set: the optional features (all of them if omitted).

    A finished episode's ``terminal_observation`` is its features under the memory it ended with.
    """

    def __init__(
        self,
        venv: Any,
        params: FlexibleJointParams | None = None,
        dt: float | None = None,
        action_map: ActionMap | None = None,
        feature_set: FeatureSet | None = None,
    ):
        super().__init__(venv, observation_space=space())
        self.tracker = FeatureTracker(
            self.num_envs,
            params or venv.get_attr("params")[0],
            dt if dt is not None else venv.get_attr("dt")[0],
            venv.get_attr("max_torque")[0],
            action_map=action_map,
            feature_set=feature_set,
        )

    @property
    def memory(self):
        """The memory of each copy (:class:`~baselines.inference.features.Memory`)."""
        return self.tracker.memory

    def reset(self) -> np.ndarray:
        return self.tracker.reset(self.venv.reset())

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.tracker.act(actions))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        after = obs.copy()
        for i in np.flatnonzero(dones):
            after[i] = infos[i]["terminal_observation"]
        rewards, finished = self.tracker.observe(after, rewards, dones, next_obs=obs)
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = self.tracker.features(after[i], finished.row(i))[0]
        return self.tracker.features(obs), rewards, dones, infos


def make_training_env(hp: HyperParams, scenario: Any, seed: int) -> Any:
    """The training VecEnv of a hyperparameter block: N batched plants → features → monitor → normalization.

    Args:
        hp: the parsed block (its ``n_envs``, ``env_kwargs``, ``backend``, action map, feature set and
            ``normalize``).
        scenario: the scenario (a name or a :class:`~flexjoint_gym.scenarios.Scenario`).
        seed: the run's seed: copy i's first episode is seeded with ``training_seed(seed, i)``
            (and so again when SB3 seeds the env with the model's seed).
    """
    raw = SB3VecEnv(hp.n_envs, scenario=scenario, backend=hp.backend, **hp.env_kwargs)
    venv = FeatureVecEnv(TrainingSeeds(raw), action_map=hp.action_map, feature_set=hp.feature_set)
    venv.seed(seed)
    venv = VecMonitor(venv)
    if hp.normalize is not None:
        venv = VecNormalize(venv, **hp.normalize)
    return venv
