"""What a sweep on Ray costs and gains on this machine: four equal runs, one after the other and on Ray.

Runs the same four training runs (PPO, ``baselines/hyperparams/ppo.yml``, seeds 0-3, ``--timesteps``
steps each) three ways, each from a fresh process, and times them:

* ``serial``: four ``flexjoint train`` runs one after the other, no Ray;
* ``sweep, 1 CPU``: ``flexjoint sweep --cpus 1`` (one trial at a time: Ray's own overhead);
* ``sweep, N CPUs``: ``flexjoint sweep --cpus N`` (N at once; N = all cores by default).

It prints a table and writes ``docs/results/sweep_benchmark.json`` (``--out``), with Ray's
start-up and shut-down times as the sweeps measured them, and each run's env-steps/s from its
manifest. Run it on an otherwise idle machine::

    OMP_NUM_THREADS=1 python scripts/benchmark_sweep.py
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SEEDS = (0, 1, 2, 3)


def _run(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stderr[-3000:]}")
    return time.perf_counter() - t0


def _train(out: Path, seed: int, timesteps: int) -> list[str]:
    return [sys.executable, "-m", "baselines.cli", "train", "--algo", "ppo", "--seed", str(seed), "--out", str(out),
            "--timesteps", str(timesteps), "--eval-seeds", "5", "--no-progress"]  # fmt: skip


def _sweep(out: Path, cpus: int, timesteps: int) -> list[str]:
    return [sys.executable, "-m", "baselines.cli", "sweep", "--algos", "ppo", "--seeds", f"0:{len(SEEDS)}",
            "--out", str(out), "--timesteps", str(timesteps), "--eval-seeds", "5", "--cpus", str(cpus)]  # fmt: skip


def _throughput(folder: Path) -> list[float]:
    return [json.loads(p.read_text())["env_steps_per_second"] for p in sorted(folder.rglob("manifest.json"))]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timesteps", type=int, default=800_000, help="env steps per run (default 800000)")
    p.add_argument("--cpus", type=int, default=os.cpu_count(), help="CPUs of the parallel sweep (default: all)")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "sweep_benchmark.json")
    p.add_argument("--no-one-cpu", action="store_true", help="leave out the 1-CPU sweep (Ray's own overhead)")
    args = p.parse_args(argv)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        serial = sum(_run(_train(tmp / "serial" / f"seed_{s}", s, args.timesteps), env) for s in SEEDS)
        one = None if args.no_one_cpu else _run(_sweep(tmp / "sweep1", 1, args.timesteps), env)
        many = _run(_sweep(tmp / f"sweep{args.cpus}", args.cpus, args.timesteps), env)
        kinds = [f"sweep{args.cpus}"] + ([] if one is None else ["sweep1"])
        summaries = {k: json.loads((tmp / k / "summary.json").read_text()) for k in kinds}
        result = {
            "command": "python scripts/benchmark_sweep.py " + " ".join(argv or sys.argv[1:]),
            "runs": len(SEEDS),
            "timesteps_per_run": args.timesteps,
            "cpus": args.cpus,
            "wall_seconds": {
                "serial": round(serial, 1),
                "sweep_1_cpu": None if one is None else round(one, 1),
                "sweep_n_cpus": round(many, 1),
            },
            "ratio_parallel_to_serial": round(many / serial, 3),
            "ray_seconds": {k: s["ray_seconds"] for k, s in summaries.items()},
            "env_steps_per_second": {
                "serial": _throughput(tmp / "serial"),
                "sweep_n_cpus": _throughput(tmp / f"sweep{args.cpus}"),
            },
        }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    w = result["wall_seconds"]
    print(f"{len(SEEDS)} PPO runs of {args.timesteps:,} steps")
    print(f"| way | wall [s] |\n|---|---:|\n| one after the other, no Ray | {w['serial']} |")
    if one is not None:
        print(f"| flexjoint sweep --cpus 1 | {w['sweep_1_cpu']} |")
    print(f"| flexjoint sweep --cpus {args.cpus} | {w['sweep_n_cpus']} |")
    print(f"ratio, {args.cpus} at once / one after the other: {result['ratio_parallel_to_serial']}")
    print(f"Ray start / shut-down [s]: {result['ray_seconds']}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
