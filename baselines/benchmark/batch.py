"""Episodes of one policy run side by side in the native vector env, one batched ``predict`` a step.

:func:`rollout_batch` runs one episode per seed in a
:class:`~flexjoint_gym.vector_env.FlexibleJointVectorEnv` of as many copies, each copy reset
with its own seed, so that copy i draws exactly the episode a single env draws with seed i.
The policy acts on the ``(N, 9)`` observations at once; a policy with memory (an RL agent's
∫e1 dt and previous action) keeps it per copy through SB3's ``state``. A copy whose episode
has ended is no longer recorded (the env's autoreset of it is ignored).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from baselines.benchmark.conditions import MISMATCHED, Condition
from baselines.benchmark.metrics import Trajectory
from flexjoint_gym.vector_env import FlexibleJointVectorEnv

__all__ = ["make_vector_env", "rollout_batch"]


def make_vector_env(condition: Condition, num_envs: int) -> FlexibleJointVectorEnv:
    """The condition's env as ``num_envs`` copies (its plant mismatch included)."""
    kwargs = dict(condition.env_kwargs)
    if condition.mismatch:
        kwargs["param_randomization"] = {name: condition.mismatch for name in MISMATCHED}
    return FlexibleJointVectorEnv(num_envs, condition.scenario, **kwargs)


def _reason(reasons: Any, i: int) -> str | None:
    reason = None if reasons is None else reasons[i]
    return None if reason is None else str(getattr(reason, "value", reason))


def rollout_batch(policy: Any, condition: Condition, seeds: Sequence[int]) -> list[Trajectory]:
    """One :class:`Trajectory` per seed, each equal to :func:`baselines.benchmark.metrics.rollout`
    of the same policy in a single env reset with that seed."""
    seeds = [int(s) for s in seeds]
    n = len(seeds)
    if n == 0:
        return []
    env = make_vector_env(condition, n)
    try:
        obs, info = env.reset(seed=seeds)
        steps = env.scenario.n_steps
        t = np.empty((steps + 1, n))
        state = np.empty((steps + 1, n, 4))
        ref = np.empty((steps + 1, n, 5))
        torque = np.empty((steps, n))
        rewards = np.empty((steps, n))
        t[0], state[0], ref[0] = info["time"], info["state"], info["reference"]
        length = np.full(n, steps)
        terminated_at = np.zeros(n, dtype=bool)
        reasons: list[str | None] = [None] * n
        running = np.ones(n, dtype=bool)
        memory, start = None, np.ones(n, dtype=bool)
        for k in range(steps):
            action, memory = policy.predict(obs, state=memory, episode_start=start, deterministic=True)
            start = np.zeros(n, dtype=bool)
            obs, r, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32).reshape(n, 1))
            t[k + 1], state[k + 1], ref[k + 1] = info["time"], info["state"], info["reference"]
            torque[k], rewards[k] = info["torque"], r
            ended = running & (terminated | truncated)
            for i in np.flatnonzero(ended & terminated):
                terminated_at[i] = True
                reasons[i] = _reason(info.get("termination"), i)
            length[ended] = k + 1
            running &= ~ended
            if not running.any():
                break
        dt, max_torque = float(env.dt), float(env.max_torque)
    finally:
        env.close()
    return [
        Trajectory(
            t=t[: length[i] + 1, i].copy(),
            state=state[: length[i] + 1, i].copy(),
            reference=ref[: length[i] + 1, i].copy(),
            torque=torque[: length[i], i].copy(),
            reward=rewards[: length[i], i].copy(),
            dt=dt,
            max_torque=max_torque,
            terminated=bool(terminated_at[i]),
            termination=reasons[i],
        )
        for i in range(n)
    ]
