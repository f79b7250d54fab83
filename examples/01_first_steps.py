"""01 · First steps: gym.make, the spaces, an episode, the info dict, rendering.

What this teaches
-----------------
* ``gym.make("FlexibleJoint-v0", ...)`` and its keywords (a scenario name, then overrides
  such as ``dt``); the action space (a normalized torque in [-1, 1]) and the observation
  (the state and the reference with its four derivatives, in SI units).
* What the plant does with no torque at all: the link and the motor swing against each
  other through the spring, in two modes (0.35 Hz and 2.28 Hz for the default parameters;
  ``params.natural_frequencies`` computes them).
* What ``info`` carries (the true state, the reference, the disturbance, the torque).
* Rendering: ``render_mode="rgb_array"`` returns frames as H×W×3 uint8 arrays (needs
  pygame: ``pip install "flexjoint-gym[render]"``); ``"human"`` opens a window.
* The batched environment: ``gym.make_vec(..., vectorization_mode="vector_entry_point")``.

Run::

    python examples/01_first_steps.py            # ~3 s
    python examples/01_first_steps.py --fast     # ~1 s

Outputs in ``--out``: ``free_motion.png`` (x1 and x3 with zero torque) and ``frames.png``
(four rendered frames).
"""

from __future__ import annotations

import argparse
import math

import gymnasium as gym
import numpy as np
from example_cli import example_parser  # noqa: E402 - examples/example_cli.py, beside this script

import flexjoint_gym  # noqa: F401  (registers FlexibleJoint-v0)
from flexjoint_gym import observation


def parse_args() -> argparse.Namespace:
    p = example_parser(__doc__, "01_first_steps")
    return p.parse_args()


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    from baselines.reporting import pyplot, save_figure

    plt = pyplot()

    # 1. Make the environment. The default scenario is "tracking" (a random sine to follow);
    #    "paper-regulation" is the paper's: bring the link to 0 from x0 = [0.3, 0.5, 0.3, 0.5].
    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation")
    base = env.unwrapped
    print("action space:     ", env.action_space, f"-> torque u = {base.max_torque:g} N·m × action")
    print("observation space:", env.observation_space.shape, "=", ", ".join(observation.NAMES))
    print(f"control period dt = {base.dt} s, episode = {base.scenario.episode_seconds} s")
    w_low, w_high = base.params.natural_frequencies
    print(
        f"natural frequencies at x = 0: {w_low:.3f} rad/s ({w_low / (2 * math.pi):.3f} Hz) "
        f"and {w_high:.3f} rad/s ({w_high / (2 * math.pi):.3f} Hz)"
    )

    # 2. One episode with zero torque: the arm swings freely (and the disturbance 0.4 sin 3t pushes it).
    obs, info = env.reset(seed=0)
    print("first observation:", dict(zip(observation.NAMES, np.round(obs.astype(float), 3).tolist(), strict=True)))
    print("info keys at reset:", sorted(info))
    times, states, total = [info["time"]], [info["state"]], 0.0
    seconds = 2.0 if args.fast else 10.0
    terminated = truncated = False
    while not (terminated or truncated) and info["time"] < seconds - 1e-9:
        obs, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        times.append(info["time"])
        states.append(info["state"])
        total += reward
    states = np.array(states)
    print(
        f"after {times[-1]:.1f} s with u = 0: x1 = {states[-1, 0]:+.3f} rad, x3 = {states[-1, 2]:+.3f} rad, "
        f"return {total:.2f}; info after a step also has 'torque': {info['torque']} N·m"
    )

    fig, ax = plt.subplots(figsize=(8, 3.2), constrained_layout=True)
    ax.plot(times, states[:, 0], label="x1, link angle")
    ax.plot(times, states[:, 2], label="x3, motor angle", alpha=0.8)
    ax.set(
        xlabel="t [s]",
        ylabel="[rad]",
        title="zero torque: two modes, 0.35 Hz (together) and 2.28 Hz (against each other)",
    )
    ax.legend()
    save_figure(fig, args.out / "free_motion.png")

    # 3. Rendering: frames as arrays (no window). "human" would open a pygame window instead.
    try:
        render_env = gym.make("FlexibleJoint-v0", scenario="paper-tracking-0.5hz", render_mode="rgb_array")
        render_env.reset(seed=0)
        frames = []
        for k in range(4):
            frames.append(render_env.render())
            for _ in range(5 if args.fast else 25):  # 0.05 s or 0.25 s between frames
                render_env.step(np.array([0.1 * (-1) ** k], dtype=np.float32))
        render_env.close()
        print(f"rendered frames: {frames[0].shape} {frames[0].dtype}")
        plt.imsave(args.out / "frames.png", np.concatenate(frames, axis=1))
    except gym.error.DependencyNotInstalled as err:
        print(f"rendering skipped: {err}")

    # 4. The batched environment: N plants in one step, the same physics on arrays.
    venv = gym.make_vec("FlexibleJoint-v0", num_envs=4, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    obs, rewards, terminated, truncated, _ = venv.step(np.zeros((4, 1), dtype=np.float32))
    print(f"vector env: observations {obs.shape}, rewards {rewards.shape}")
    venv.close()
    env.close()
    print(f"wrote {args.out}/free_motion.png" + (" and frames.png" if (args.out / "frames.png").exists() else ""))


if __name__ == "__main__":
    main()
