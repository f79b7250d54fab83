"""stable-baselines3's ``VecEnv`` API over the native vector environment.

stable-baselines3 cannot take a Gymnasium ``VectorEnv`` (its issues #1608 and
#1745); it wants its own ``VecEnv``. :class:`SB3VecEnv` runs a
:class:`~flexjoint_gym.vector_env.FlexibleJointVectorEnv` in ``SAME_STEP``
autoreset mode and presents it as SB3 does with ``DummyVecEnv``: ``reset()``
returns observations only, a finished copy is reset within the same step, its last
observation is in ``infos[i]["terminal_observation"]`` and a time-limit end is
flagged by ``infos[i]["TimeLimit.truncated"]``. It needs the ``rl`` extra.

    from flexjoint_gym.sb3 import SB3VecEnv
    from stable_baselines3 import PPO

    venv = SB3VecEnv(num_envs=16, scenario="tracking")
    model = PPO("MlpPolicy", venv)

It also takes a vector env made already, e.g. by ``gym.make_vec("FlexibleJoint-v0", num_envs=16,
vectorization_mode="vector_entry_point")``: ``SB3VecEnv(venv)``.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise ImportError('flexjoint_gym.sb3 needs stable-baselines3: pip install "flexjoint-gym[rl]"') from err

from flexjoint_gym.vector_env import FlexibleJointVectorEnv

_INFO_KEYS = ("time", "reference", "disturbance", "state", "torque", "applied_torque", "termination")
#: The per-episode draws a reset reports (plant parameters, a real arm's effects).
_DRAWN_KEYS = ("params", "effects")
#: The two ways to build an SB3VecEnv, as its messages show them.
USAGE = (
    "SB3VecEnv(num_envs=8, **env_kwargs), or SB3VecEnv(venv) with venv = "
    "gym.make_vec('FlexibleJoint-v0', num_envs=8, vectorization_mode='vector_entry_point')"
)


def _vector_env(source: Any, env_kwargs: dict[str, Any]) -> FlexibleJointVectorEnv:
    """The SAME_STEP vector env an :class:`SB3VecEnv` steps: built from a number of copies and the
    env's keywords, the given one if it is in SAME_STEP mode, or a SAME_STEP copy of it."""
    same_step = AutoresetMode.SAME_STEP
    if "autoreset_mode" in env_kwargs:
        raise TypeError("SB3VecEnv.autoreset_mode cannot be set: it is always SAME_STEP, as stable-baselines3 expects")
    if isinstance(source, FlexibleJointVectorEnv):
        if env_kwargs:
            raise TypeError(
                f"SB3VecEnv: a vector env carries its own settings; give it alone, got it with {sorted(env_kwargs)}. "
                f"Use {USAGE}"
            )
        if source.autoreset_mode is same_step and not getattr(source, "tensors", False):
            return source
        return FlexibleJointVectorEnv(
            source.num_envs,
            source.scenario,
            render_mode=source.render_mode,
            autoreset_mode=same_step,
            **source.backend_kwargs(),
        )
    if not isinstance(source, numbers.Number):
        shown = repr(source)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        raise TypeError(
            f"SB3VecEnv takes a number of copies or a FlexibleJointVectorEnv: {USAGE}; got {type(source).__name__}: "
            f"{shown}"
        )
    return FlexibleJointVectorEnv(source, autoreset_mode=same_step, **env_kwargs)


def _per_env(info: dict[str, Any], i: int) -> dict[str, Any]:
    """The ``i``-th copy's entries of a Gymnasium vector info dict, as the single env gives them."""
    out = {}
    for key in _INFO_KEYS:
        if key in info and info["_" + key][i]:
            value = info[key][i]
            out[key] = value.item() if np.ndim(value) == 0 and key != "termination" else value
    return out


class SB3VecEnv(VecEnv):
    """A stable-baselines3 ``VecEnv`` of N flexible-joint arms stepped as one batch.

    Args:
        num_envs: number of copies, or a :class:`~flexjoint_gym.vector_env.FlexibleJointVectorEnv`
            (as ``gym.make_vec(..., vectorization_mode="vector_entry_point")`` returns): one in
            ``SAME_STEP`` autoreset mode is stepped as it is; one in ``NEXT_STEP`` mode (the
            default) is rebuilt from its scenario and copies in ``SAME_STEP`` mode, and the one
            given is left alone (so is one of the torch backend's tensor interface: the copy built
            has its backend, device and dtype, with numpy arrays out).
        **env_kwargs: keyword arguments of :class:`~flexjoint_gym.vector_env.FlexibleJointVectorEnv`
            (``scenario``, ``dt``, ``param_randomization``, ...), with a number of copies only.

    Seeding follows ``DummyVecEnv``: ``seed(s)`` makes the next ``reset()`` seed copy i
    with ``s + i``, so that this equals ``DummyVecEnv`` over N single environments.
    """

    def __init__(self, num_envs: int | FlexibleJointVectorEnv, **env_kwargs: Any):
        self.venv = _vector_env(num_envs, env_kwargs)
        num_envs = self.venv.num_envs
        self.render_mode = self.venv.render_mode
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self.actions: np.ndarray | None = None  # of the last step_async, as DummyVecEnv's
        self._seeds: list[int | None] = [None] * num_envs

    # -- VecEnv API -------------------------------------------------------------------------
    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, info = self.venv.reset(seed=seeds)
        self.reset_infos = [_per_env(info, i) for i in range(self.num_envs)]
        for key in (k for k in _DRAWN_KEYS if k in info):
            for i, drawn in enumerate(self._drawn(info, key)):
                self.reset_infos[i][key] = drawn
        self._seeds = [None] * self.num_envs
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self.actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self.actions)
        dones = terminated | truncated
        infos = []
        for i in range(self.num_envs):
            if dones[i]:
                env_info = _per_env(info["final_info"], i)
                env_info["terminal_observation"] = info["final_obs"][i]
                self.reset_infos[i] = _per_env(info, i)
            else:
                env_info = _per_env(info, i)
            env_info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos.append(env_info)
        if dones.any():
            for key in (k for k in _DRAWN_KEYS if k in info):
                for i, drawn in enumerate(self._drawn(info, key)):
                    if dones[i]:
                        self.reset_infos[i][key] = drawn
        return obs, rewards.astype(np.float32), dones, infos

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        if seed is None:
            seed = int(np.random.default_rng().integers(0, np.iinfo(np.uint32).max))
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise AttributeError(f"SB3VecEnv copies share one batched environment; cannot set {attr_name!r} per copy")

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    # -- internals --------------------------------------------------------------------------
    def _indices(self, indices: None | int | Iterable[int]) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices

    def _drawn(self, info: dict[str, Any], key: str) -> list[dict[str, float | int]]:
        """Each copy's draws under ``info[key]`` (``params``, ``effects``), as the single env reports them."""
        drawn = info.get(key, {})
        names = [k for k in drawn if not k.startswith("_")]
        return [{name: drawn[name][i].item() for name in names} for i in range(self.num_envs)]
