"""The training env of ``flexjoint train``: the one pipeline, batched, for stable-baselines3.

:func:`make_training_env` builds it, and every trainer in this repository calls it
(``flexjoint train``, ``examples/04_train_ppo.py``, the exercises)::

    SB3VecEnv (N plants stepped as one batch) → TrainingSeeds → FeatureVecEnv → VecMonitor → VecNormalize

With ``ControlPeriods`` in the block the copies are split among the periods, one SB3VecEnv per
period joined by :class:`ConcatVecEnv`, and the features integrate with each copy's own dt.

:class:`TrainingSeeds` keeps every training episode out of the benchmark and validation sets:
``seed(s)`` (which SB3 calls with the model's seed) starts copy i at
:func:`baselines.benchmark.seeds.training_seed` (s, i) ≥ 2,000,000.

:class:`FeatureVecEnv` is the batched twin of the Gymnasium
:class:`~baselines.rl.wrappers.FeatureWrapper` (which rl-zoo3 uses): both run one
:class:`~baselines.rl.features.FeatureTracker`. Needs stable-baselines3 (the ``rl`` extra).
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor, VecNormalize
except ImportError as err:  # pragma: no cover
    raise ImportError(f"baselines.rl.vec_env needs the 'rl' extra: pip install 'flexjoint-gym[rl]' ({err})") from err

from baselines.benchmark.seeds import MAX_TRAINING_COPIES, training_seed
from baselines.rl.actions import ActionMap
from baselines.rl.features import FeatureSet, FeatureTracker, TorqueLimits, space
from baselines.rl.hyperparams import HyperParams
from flexjoint_gym.params import FlexibleJointParams

__all__ = ["ConcatVecEnv", "FeatureVecEnv", "TrainingSeeds", "make_training_env", "split_copies"]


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
        dt: the control period [s], or one per copy (each copy's ``dt`` attribute if omitted).
        action_map: how the agent's actions become the env's torque (direct if omitted).
        feature_set: the optional features (all of them if omitted).
        torque_limits: a per-episode actuator limit (:class:`~baselines.rl.features.TorqueLimits`;
            the env's own if omitted). ``seed(s)`` seeds copy i's draws with the seed the env
            below gives copy i, as :class:`~baselines.rl.wrappers.FeatureWrapper` does per env.

    A finished episode's ``terminal_observation`` is its features under the memory it ended with.
    """

    def __init__(
        self,
        venv: Any,
        params: FlexibleJointParams | None = None,
        dt: float | None = None,
        action_map: ActionMap | None = None,
        feature_set: FeatureSet | None = None,
        torque_limits: TorqueLimits | None = None,
    ):
        super().__init__(venv, observation_space=space())
        self.tracker = FeatureTracker(
            self.num_envs,
            params or venv.get_attr("params")[0],
            dt if dt is not None else _periods(venv),
            venv.get_attr("max_torque")[0],
            action_map=action_map,
            feature_set=feature_set,
            torque_limits=torque_limits,
        )

    def seed(self, seed: int | None = None):
        seeds = self.venv.seed(seed)
        if seed is not None and seeds is not None and all(s is not None for s in seeds):
            self.tracker.seed(seeds)
        return seeds

    @property
    def memory(self):
        """The memory of each copy (:class:`~baselines.rl.features.Memory`)."""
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
        rewards, finished, finished_plant = self.tracker.observe(after, rewards, dones, next_obs=obs)
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = self.tracker.features(
                after[i], _row(finished, i), _row(finished_plant, i)
            )[0]
        return self.tracker.features(obs), rewards, dones, infos


def _row(fields: Any, i: int) -> Any:
    """Copy ``i`` of a per-copy tuple of arrays (a ``Memory`` or a plant estimate), or None."""
    return None if fields is None else type(fields)(*(field[i : i + 1] for field in fields))


def _periods(venv: Any) -> float | np.ndarray:
    """The copies' control periods: one number if they share it, else an ``(N,)`` array."""
    dts = np.asarray(venv.get_attr("dt"), dtype=np.float64)
    return float(dts[0]) if np.all(dts == dts[0]) else dts


class ConcatVecEnv(VecEnv):
    """Several SB3 VecEnvs stepped as one: the copies of ``venvs[0]``, then those of ``venvs[1]``, ...

    The parts must have the same spaces. ``seed(s)`` seeds copy i of the whole with ``s + i``,
    as one VecEnv of all the copies would (each part seeds its copy j with its own seed + j).
    """

    def __init__(self, venvs: list[Any]):
        if not venvs:
            raise ValueError("ConcatVecEnv.venvs must hold at least one VecEnv, got none")
        first = venvs[0]
        for v in venvs[1:]:
            if v.observation_space != first.observation_space or v.action_space != first.action_space:
                raise ValueError("ConcatVecEnv.venvs must share one observation space and one action space")
        self.venvs = list(venvs)
        self._starts = np.cumsum([0] + [v.num_envs for v in self.venvs])
        super().__init__(int(self._starts[-1]), first.observation_space, first.action_space)

    def reset(self) -> np.ndarray:
        obs = np.concatenate([v.reset() for v in self.venvs])
        self.reset_infos = [info for v in self.venvs for info in v.reset_infos]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        for v, lo in zip(self.venvs, self._starts, strict=False):
            v.step_async(actions[lo : lo + v.num_envs])

    def step_wait(self):
        parts = [v.step_wait() for v in self.venvs]
        self.reset_infos = [info for v in self.venvs for info in v.reset_infos]
        obs, rewards, dones, infos = zip(*parts, strict=True)
        return np.concatenate(obs), np.concatenate(rewards), np.concatenate(dones), [i for p in infos for i in p]

    def seed(self, seed: int | None = None) -> list[int | None]:
        if seed is None:  # each part draws its own
            return [s for v in self.venvs for s in v.seed(None)]
        return [s for v, lo in zip(self.venvs, self._starts, strict=False) for s in v.seed(seed + int(lo))]

    def close(self) -> None:
        for v in self.venvs:
            v.close()

    def get_images(self) -> list[Any]:
        return [frame for v in self.venvs for frame in v.get_images()]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [v.get_attr(attr_name, j)[0] for v, j in self._locate(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for v, j in self._locate(indices):
            v.set_attr(attr_name, value, j)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        located = self._locate(indices)
        return [v.env_method(method_name, *method_args, indices=j, **method_kwargs)[0] for v, j in located]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [v.env_is_wrapped(wrapper_class, j)[0] for v, j in self._locate(indices)]

    def _locate(self, indices: Any) -> list[tuple[Any, int]]:
        """(part, index within it) of each copy of ``indices`` (every copy if None)."""
        which = self._get_indices(indices)
        out = []
        for i in which:
            part = int(np.searchsorted(self._starts, i, side="right")) - 1
            out.append((self.venvs[part], int(i - self._starts[part])))
        return out


def split_copies(n_envs: int, periods: tuple[float, ...]) -> list[int]:
    """How many of ``n_envs`` copies run at each control period: as even as can be, the first periods take the rest."""
    if n_envs < len(periods):
        raise ValueError(f"n_envs must be >= the number of control periods ({len(periods)}), got {n_envs}")
    base, extra = divmod(n_envs, len(periods))
    return [base + (i < extra) for i in range(len(periods))]


def make_training_env(hp: HyperParams, scenario: Any, seed: int) -> Any:
    """The training VecEnv of a hyperparameter block: N batched plants → features → monitor → normalization.

    Args:
        hp: the parsed block (its ``n_envs``, ``env_kwargs``, action map, feature set and ``normalize``).
        scenario: the scenario (a name or a :class:`~flexjoint_gym.scenarios.Scenario`).
        seed: the run's seed: copy i's first episode is seeded with ``training_seed(seed, i)``
            (and so again when SB3 seeds the env with the model's seed).
    """
    from flexjoint_gym.sb3 import SB3VecEnv

    if hp.control_periods is None:
        raw = SB3VecEnv(hp.n_envs, scenario=scenario, **hp.env_kwargs)
    else:  # the copies split among the periods, each part a native batch of its own
        if "dt" in hp.env_kwargs:
            raise ValueError("env_kwargs.dt cannot be set with ControlPeriods, which sets each copy's dt")
        counts = split_copies(hp.n_envs, hp.control_periods)
        parts = zip(counts, hp.control_periods, strict=True)
        raw = ConcatVecEnv([SB3VecEnv(n, scenario=scenario, dt=p, **hp.env_kwargs) for n, p in parts])
    venv = FeatureVecEnv(
        TrainingSeeds(raw), action_map=hp.action_map, feature_set=hp.feature_set, torque_limits=hp.torque_limits
    )
    venv.seed(seed)  # the copies, and the torque limits' draws with the copies' seeds
    venv = VecMonitor(venv)
    if hp.normalize is not None:
        venv = VecNormalize(venv, **hp.normalize)
    return venv
