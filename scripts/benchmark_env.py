"""Speed of FlexibleJoint-v0: single-env step against Pendulum-v1, vector-env throughput,
a whole paper-regulation episode, the controllers' predict, and the torch backend of the vector
env against the numpy one (float64 and float32, numpy arrays out and the tensor interface, the
bare compiled RK4 kernel, the compiled kernel's warm start and the two backends' agreement).

    python scripts/benchmark_env.py                 # prints Markdown tables
    python scripts/benchmark_env.py --json out.json # and writes the figures
    python scripts/benchmark_env.py --backends-json docs/results/benchmark_backends.json  # numpy against torch only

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


# -- the torch backend ----------------------------------------------------------------------------
def cpu_features() -> dict:
    """The CPU's vector extensions (from /proc/cpuinfo where it exists) and the ISA torch's kernels use."""
    flags: set[str] = set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                break
    except OSError:
        pass
    import torch

    return {
        "avx2": "avx2" in flags,
        "avx512f": "avx512f" in flags,
        "fma": "fma" in flags,
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "threads": torch.get_num_threads(),
    }


def _synchronize(device: str) -> None:
    """Wait for a GPU's queued kernels (a CPU runs them at once)."""
    if device != "cpu":
        import torch

        torch.cuda.synchronize()


def _episode_rate(env, actions, steps: int, device: str = "cpu", kernel: list | None = None) -> float:
    """Env-steps per second over ``steps`` steps (whole episodes: the copies that end reset, counted).

    With a list ``kernel``, the torch env's kernel calls are timed too, and the rate they alone would
    give is appended to it (the rest of a step is the host's bookkeeping).
    """
    env.reset(seed=1)
    env.step(actions)  # the first step builds or loads the compiled kernel
    for _ in range(10):
        env.step(actions)
    spent = [0.0]
    if kernel is not None:
        call = env._call_kernel

        def timed(args):
            t = time.perf_counter()
            out = call(args)
            _synchronize(device)
            spent[0] += time.perf_counter() - t
            return out

        env._call_kernel = timed
    _synchronize(device)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    _synchronize(device)
    elapsed = time.perf_counter() - t0
    if kernel is not None:
        kernel.append(env.num_envs * steps / spent[0])
    return env.num_envs * steps / elapsed


def _bare_rate(n: int, dtype, steps: int, device: str = "cpu") -> float:
    from flexjoint_gym.torch_vector_env import bare_kernel

    runner, (x1, x2, x3, x4, u) = bare_kernel(n, dtype, device)
    x = (x1, x2, x3, x4)
    for _ in range(3):
        x = runner(*x, u)
    _synchronize(device)
    t0 = time.perf_counter()
    for _ in range(steps):
        x = runner(*x, u)
    _synchronize(device)
    return n * steps / (time.perf_counter() - t0)


#: The torch variants measured: (key, dtype, tensor interface).
TORCH_VARIANTS = [
    ("torch_float64", "float64", False),
    ("torch_float64_tensors", "float64", True),
    ("torch_float32", "float32", False),
    ("torch_float32_tensors", "float32", True),
]


def backends(sizes: list[int], passes: int = 5, device: str = "cpu") -> list[dict]:
    """numpy against torch (float64 and float32, numpy arrays out and the tensor interface) and the bare
    compiled RK4, in one run: env-steps per second over one whole 10 s `tracking` episode per pass (1001
    steps, a fixed random action in ±0.2 per copy, copies running away and resetting out of step).

    Each pass measures every variant once, one after the other, on fresh envs, so that a ratio is
    taken within one pass (a machine whose speed drifts moves both of its terms); a rate is the
    median over ``passes`` (two above N = 4096), and a ratio the median of its passes' ratios.
    ``device``: where the torch envs and the bare kernel run (``"cuda"`` on a GPU; numpy always on the CPU).
    """
    import torch

    torch.set_num_threads(1)
    rows = []
    for n in sizes:
        reps = passes if n <= 4096 else 2
        a = _random_actions(n)
        a_t = torch.from_numpy(a).to(device)
        isa = torch.backends.cpu.get_cpu_capability() if device == "cpu" else torch.cuda.get_device_name(0)
        row: dict = {"num_envs": n, "passes": reps, "isa": isa}
        steps = FlexibleJointVectorEnv(n).scenario.n_steps + 1
        runs: list[dict] = []
        for _ in range(reps):
            run = {"numpy": _episode_rate(FlexibleJointVectorEnv(n), a, steps)}
            for key, dtype, tensors in TORCH_VARIANTS:
                env = FlexibleJointVectorEnv(n, backend="torch", dtype=dtype, tensors=tensors, device=device)
                kernel: list = []
                run[key] = _episode_rate(env, a_t if tensors else a, steps, device, kernel)
                run[f"{key}_kernel"] = kernel[0]  # the kernel calls alone, in the same steps
            for dtype in ("float64", "float32"):
                run[f"bare_{dtype}"] = _bare_rate(n, getattr(torch, dtype), steps, device)
            for key, dtype, _ in TORCH_VARIANTS:
                run[f"{key}_vs_numpy"] = run[key] / run["numpy"]
                run[f"{key}_vs_bare"] = run[key] / run[f"bare_{dtype}"]
                run[f"{key}_kernel_vs_bare"] = run[f"{key}_kernel"] / run[f"bare_{dtype}"]
                run[f"{key}_kernel_share"] = run[key] / run[f"{key}_kernel"]  # of a step's time
            runs.append(run)
        for key in runs[0]:
            row[key] = statistics.median(r[key] for r in runs)
        rows.append(row)
        print(
            f"  N = {n}: "
            + ", ".join(
                f"{k} {v / 1e6:.2f} M"
                for k, v in row.items()
                if "_vs_" not in k and k.endswith(("numpy", "32", "64", "tensors"))
            ),
            flush=True,
        )
    return rows


def equality(n: int = 64) -> dict:
    """The torch backend's episodes against the numpy one's, same seeds and actions, one whole 10 s
    `tracking` episode: float64's largest deviation of the states and rewards, and float32's drift."""
    import torch

    a = _random_actions(n, seed=3)
    envs = {
        "numpy": FlexibleJointVectorEnv(n),
        "float64": FlexibleJointVectorEnv(n, backend="torch"),
        "float32": FlexibleJointVectorEnv(n, backend="torch", dtype="float32"),
    }
    for env in envs.values():
        env.reset(seed=100)
    dev = {"float64_state": 0.0, "float64_reward": 0.0, "float32_state": 0.0, "float32_reward": 0.0}
    same_ends = True
    steps = envs["numpy"].scenario.n_steps
    for _ in range(steps):
        out = {k: env.step(a) for k, env in envs.items()}
        ref = out["numpy"]
        for k in ("float64", "float32"):
            state = out[k][4]["state"].astype(np.float64)
            dev[f"{k}_state"] = max(dev[f"{k}_state"], float(np.abs(state - ref[4]["state"]).max()))
            dev[f"{k}_reward"] = max(dev[f"{k}_reward"], float(np.abs(out[k][1] - ref[1]).max()))
        same_ends &= bool(np.array_equal(out["float64"][2], ref[2]) and np.array_equal(out["float64"][3], ref[3]))
    del torch
    return {"num_envs": n, "steps": steps, "same_ends_float64": same_ends, **dev}


WARM_START = """
import time
t0 = time.perf_counter()
import numpy as np
from flexjoint_gym.vector_env import FlexibleJointVectorEnv
from flexjoint_gym.torch_vector_env import compile_status
env = FlexibleJointVectorEnv(4096, backend="torch", dtype="{dtype}")
env.reset(seed=0)
t1 = time.perf_counter()
env.step(np.zeros((4096, 1), np.float32))
t2 = time.perf_counter()
s = compile_status()
other = FlexibleJointVectorEnv(1000, backend="torch", dtype="{dtype}")
other.reset(seed=0)
t3 = time.perf_counter()
other.step(np.zeros((1000, 1), np.float32))
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, s["compiled"], s["build_s"], s["load_s"], t4 - t3, compile_status()["build_s"] == s["build_s"])
"""


def compile_times(cold: bool) -> dict:
    """The first step of a new process with the kernel already on disk (warm) and, with ``cold``, with
    empty caches (a fresh machine): seconds from the process's start to the env's reset, and of its
    first step (which loads, or builds, the compiled kernel); then the first step of a second env of
    another ``num_envs`` in the same process (the one build serves every size)."""
    import subprocess
    import sys
    import tempfile

    out: dict = {}
    kinds = [("warm", None)] + ([("cold", tempfile.mkdtemp())] if cold else [])
    for kind, tmp in kinds:
        for dtype in ("float64", "float32"):
            env = dict(os.environ)
            if tmp:
                env["FLEXJOINT_KERNEL_CACHE"] = os.path.join(tmp, dtype, "kernels")
                env["TORCHINDUCTOR_CACHE_DIR"] = os.path.join(tmp, dtype, "inductor")
            proc = subprocess.run(
                [sys.executable, "-c", WARM_START.format(dtype=dtype)], capture_output=True, text=True, env=env
            )
            fields = proc.stdout.split()
            if proc.returncode or len(fields) != 7:
                raise RuntimeError(f"the {kind} start failed: {proc.stderr[-2000:]}")
            to_reset, first_step, compiled, build, load, other_step, no_rebuild = fields
            out[f"{kind}_{dtype}"] = {
                "import_and_reset_s": float(to_reset),
                "first_step_s": float(first_step),
                "compiled": compiled == "True",
                "build_s": None if build == "None" else float(build),
                "load_s": None if load == "None" else float(load),
                "other_num_envs_first_step_s": float(other_step),
                "other_num_envs_rebuilt": no_rebuild != "True",
            }
    return out


def torch_figures(args) -> dict:
    """The torch backend's figures: the CPU, the throughput table, the agreement and the start-up times."""
    import torch

    torch.set_num_threads(1)
    out = {"cpu": cpu_features(), "torch_version": torch.__version__}
    out["backends"] = backends(args.backend_sizes)
    out["equality"] = equality()
    out["compile"] = compile_times(args.cold_compile)
    if torch.cuda.is_available():  # the same table on the GPU (numpy stays on the CPU)
        out["gpu"] = {"device": torch.cuda.get_device_name(0), "backends": backends(args.backend_sizes, device="cuda")}
    return out


def print_torch(results: dict) -> None:
    c = results["cpu"]
    print(
        f"\nCPU: AVX2 {c['avx2']}, AVX-512 {c['avx512f']}, torch kernels {c['torch_cpu_capability']}, "
        f"{c['threads']} thread(s)"
    )
    print(
        "\n| N | numpy | torch f64 | f64 tensors | torch f32 | f32 tensors | bare RK4 f64 | bare RK4 f32 |"
        "\n|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    gpu = results.get("gpu", {})
    table = [*results["backends"], *gpu.get("backends", [])]  # the CPU's rows, then the GPU's (its name in N's line)
    for row in table:
        cells = [f"{row[k] / 1e6:.2f} M" for k in ("numpy", *(v[0] for v in TORCH_VARIANTS))]
        print(
            f"| {row['num_envs']} | " + " | ".join(cells) + f" | {row['bare_float64'] / 1e6:.2f} M "
            f"| {row['bare_float32'] / 1e6:.2f} M |"
        )
    for row in table:
        print(
            f"N = {row['num_envs']} ({row['isa']} kernels): "
            + ", ".join(
                f"{key} {row[key + '_vs_numpy']:.2f}x numpy, {row[key + '_vs_bare']:.2f}x bare"
                for key, _, _ in TORCH_VARIANTS
            )
        )
    print(f"\nequality: {results['equality']}")
    print(f"compile: {results['compile']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=15, help="repeats per figure (default 15)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256, 1024, 4096, 16384, 65536])
    parser.add_argument("--json", help="also write the figures to this JSON file")
    parser.add_argument(
        "--backend-sizes", type=int, nargs="*", default=[4096, 65536], help="num_envs of the numpy/torch comparison"
    )
    parser.add_argument("--cold-compile", action="store_true", help="also time a first compile with empty caches")
    parser.add_argument("--no-torch", action="store_true", help="measure the numpy backend only")
    parser.add_argument(
        "--backends-json", help="measure only numpy against torch (and the bare RK4), and write those figures here"
    )
    args = parser.parse_args()
    if args.repeats < 1 or any(n < 1 for n in args.sizes):
        parser.error("--repeats and --sizes must be >= 1")

    results = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, numpy {np.__version__}"
    }
    if args.backends_json:
        results.update(torch_figures(args))
        print_torch(results)
        write_json(Path(args.backends_json), results)
        return
    results["single"] = single_env(args.repeats)
    results["episode_ms"] = episode_ms(args.repeats)
    results["vector"] = vector_env(args.sizes)
    results["vector_episodes"] = vector_episodes()
    results["controllers"] = controllers(max(3, args.repeats // 3))
    if not args.no_torch:
        results.update(torch_figures(args))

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
    if "backends" in results:
        print_torch(results)
    if args.json:
        write_json(Path(args.json), results)


if __name__ == "__main__":
    main()
