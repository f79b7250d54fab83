"""Speed of FlexibleJoint-v0: single-env step against Pendulum-v1, vector-env throughput,
a whole paper-regulation episode, and the controllers' predict.

    python scripts/benchmark_env.py                 # prints Markdown tables
    python scripts/benchmark_env.py --json out.json # and writes the figures

Every figure is a median over repeats, and every ratio is measured in the same run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import flexjoint_gym  # noqa: F401
from baselines.results import write_json
from flexjoint_gym.vector_env import FlexibleJointVectorEnv


def _episode_step_us(env, action_of, episodes: int, seed: int) -> float:
    """Mean time of one step over whole episodes [µs], each reset counted (and divided over its steps)."""
    steps = 0
    t0 = time.perf_counter()
    for e in range(episodes):
        env.reset(seed=seed + e)
        action = action_of(e)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(action)
            done = term or trunc
            steps += 1
    return (time.perf_counter() - t0) / steps * 1e6


def single_env(repeats: int) -> dict:
    """Step plus reset over whole episodes, a fixed random action in ±0.2 per episode, against Pendulum-v1."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (1000, 1)).astype(np.float32)
    ours = gym.make("FlexibleJoint-v0")
    pendulum = gym.make("Pendulum-v1")  # 200-step episodes
    _episode_step_us(ours, lambda e: actions[e], 1, 0)
    _episode_step_us(pendulum, lambda e: actions[e] * 2.0, 1, 0)
    # Interleave the two so that both see the same machine load.
    f_samples, p_samples = [], []
    for r in range(repeats):
        f_samples.append(_episode_step_us(ours, lambda e, r=r: actions[(r + e) % 1000], 1, 100 * r))
        p_samples.append(_episode_step_us(pendulum, lambda e, r=r: actions[(r + e) % 1000] * 2.0, 5, 100 * r))
    t0 = time.perf_counter()
    for r in range(20 * repeats):
        ours.reset(seed=r)
    reset_us = (time.perf_counter() - t0) / (20 * repeats) * 1e6
    f, p = statistics.median(f_samples), statistics.median(p_samples)
    return {"flexjoint_step_us": f, "pendulum_step_us": p, "ratio": f / p, "flexjoint_reset_us": reset_us}


def episode_ms(repeats: int) -> float:
    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation")
    a = np.zeros(1, np.float32)
    samples = []
    for r in range(repeats):
        t0 = time.perf_counter()
        env.reset(seed=r)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(a)
            done = term or trunc
        samples.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(samples)


def _random_actions(n: int, seed: int = 0) -> np.ndarray:
    """A fixed random action in ±0.2 per copy: some copies run away and reset out of step."""
    return np.random.default_rng(seed).uniform(-0.2, 0.2, (n, 1)).astype(np.float32)


def _warmed_vector_env(n: int, seconds: float) -> tuple[FlexibleJointVectorEnv, np.ndarray]:
    """A fresh N-copy vector env stepped for ``seconds`` with its random actions, and those actions.

    The first steps of a new size pay for the allocator growing its heap (glibc adapts its
    mmap threshold after a few frees); a warm-up keeps that out of the figures.
    """
    env = FlexibleJointVectorEnv(n)
    env.reset(seed=0)
    a = _random_actions(n)
    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        env.step(a)
    return env, a


def vector_episodes(n: int = 4096, passes: int = 3, episodes: int = 2) -> dict:
    """Mean env-steps per second over whole episodes with random actions, autoresets included.

    Each pass is a fresh env, reset, then stepped for ``episodes`` episode lengths (1001 steps each
    at the default 10 s): the copies that run away reset out of step, as in a training run.
    """
    rates = []
    for _ in range(passes):
        env, a = _warmed_vector_env(n, 0.2)
        env.reset(seed=1)
        steps = episodes * (env.scenario.n_steps + 1)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(a)
        rates.append(n * steps / (time.perf_counter() - t0))
        env.close()
    return {
        "num_envs": n,
        "actions": "fixed random in ±0.2 per copy",
        "episodes": episodes,
        "env_steps_per_s": statistics.median(rates),
        "range": [min(rates), max(rates)],
    }


def vector_env(sizes: list[int], passes: int = 3) -> list[dict]:
    """Per size, the median over ``passes`` fresh envs of the env-steps per second over one whole
    episode with random actions (copies resetting out of step), resets included."""
    rows = []
    for n in sizes:
        rates = [vector_episodes(n, passes=1, episodes=1)["env_steps_per_s"] for _ in range(passes)]
        rate = statistics.median(rates)
        rows.append(
            {
                "num_envs": n,
                "step_us": n / rate * 1e6,
                "env_steps_per_s": rate,
                "env_steps_per_s_range": [min(rates), max(rates)],
            }
        )
    return rows


def controllers(repeats: int) -> list[dict]:
    from baselines.controllers.feedback_linearization import FeedbackLinearizationController
    from baselines.controllers.lqr import LQRController
    from baselines.controllers.smc import SlidingModeController

    env = gym.make("FlexibleJoint-v0")
    obs, _ = env.reset(seed=0)
    batch = np.repeat(obs[None], 4096, axis=0)
    rows = []
    for cls in (SlidingModeController, LQRController, FeedbackLinearizationController):
        ctrl = cls.for_env(env)
        single, batched = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(2000):
                ctrl.predict(obs)
            single.append((time.perf_counter() - t0) / 2000 * 1e6)
            t0 = time.perf_counter()
            for _ in range(20):
                ctrl.predict(batch)
            batched.append((time.perf_counter() - t0) / 20 * 1e6)
        rows.append(
            {
                "controller": cls.__name__,
                "predict_us": statistics.median(single),
                "predict_4096_us": statistics.median(batched),
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=15, help="repeats per figure (default 15)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256, 1024, 4096, 16384, 65536])
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()
    if args.repeats < 1 or any(n < 1 for n in args.sizes):
        parser.error("--repeats and --sizes must be >= 1")

    results = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, numpy {np.__version__}"
    }
    results["single"] = single_env(args.repeats)
    results["episode_ms"] = episode_ms(args.repeats)
    results["vector"] = vector_env(args.sizes)
    results["vector_episodes"] = vector_episodes()
    results["controllers"] = controllers(max(3, args.repeats // 3))

    s = results["single"]
    print("| measure | value |\n|---|---|")
    print(
        f"| `env.step` + `reset` through `gym.make`, whole episodes, random action | {s['flexjoint_step_us']:.2f} µs |"
    )
    print(f"| Pendulum-v1 `env.step` + `reset`, same run | {s['pendulum_step_us']:.2f} µs |")
    print(f"| ratio FlexibleJoint / Pendulum | {s['ratio']:.2f} |")
    print(f"| `reset` of `tracking` | {s['flexjoint_reset_us']:.0f} µs |")
    print(
        f"| 10 s `paper-regulation` episode, zero action (1000 steps, reset included) "
        f"| {results['episode_ms']:.1f} ms |"
    )
    ve = results["vector_episodes"]
    lo, hi = (v / 1e6 for v in ve["range"])
    print(
        f"| vector env, N = {ve['num_envs']}, whole episodes, random actions, autoresets out of step "
        f"| {ve['env_steps_per_s'] / 1e6:.2f} M env-steps/s ({lo:.2f}–{hi:.2f} M over 3 envs) |"
    )
    print(
        "\n| num_envs | step (whole episode, random actions) | env-steps/s | range over 3 envs |\n|---:|---:|---:|---:|"
    )
    for row in results["vector"]:
        lo, hi = (v / 1e6 for v in row["env_steps_per_s_range"])
        rate = row["env_steps_per_s"] / 1e6
        print(f"| {row['num_envs']} | {row['step_us']:.0f} µs | {rate:.2f} M | {lo:.2f}–{hi:.2f} M |")
    print("\n| controller | `predict`, one observation | `predict`, 4096 observations |\n|---|---:|---:|")
    for row in results["controllers"]:
        print(f"| {row['controller']} | {row['predict_us']:.2f} µs | {row['predict_4096_us']:.0f} µs |")
    if args.json:
        write_json(Path(args.json), results)


if __name__ == "__main__":
    main()
