"""Fill the generated blocks of README.md and docs/*.md from the results files.

A generated block names its source and is rewritten from it, never by hand::

    <!-- generated: docs/results/compare/summary.md#tracking -->
    ...
    <!-- end generated -->

Sources:

* ``PATH.md`` (the whole file, without its ``#`` title) or ``PATH.md#SECTION`` (one section, from
  its heading to the next heading of the same or a higher level). ``SECTION`` is the heading's
  text up to `` — ``, or its GitHub anchor (``tracking-f--05-hz-a--1-rad``).
* ``PATH.json#VIEW``: a table rendered from a JSON results file by one of :data:`RENDERERS`.
  ``PATH`` may be a glob (``baselines/agents/**/manifest.json``).

Each results file is written by the command that measures it (:data:`PRODUCERS`); rerun that
command, then this script::

    python scripts/sync_docs.py            # rewrite every stale block
    python scripts/sync_docs.py --check    # exit 1 if a block is stale (tests/test_docs.py does this)
"""

from __future__ import annotations

import argparse
import glob
import json
import re
import statistics
from collections.abc import Callable
from pathlib import Path
from typing import Any

from baselines.benchmark.statistics import seed_spread
from baselines.provenance import ROOT

#: The command that writes each results file (for the docs and for the error of a missing file).
PRODUCERS = {
    "docs/results/compare/": "OMP_NUM_THREADS=1 flexjoint compare --out docs/results/compare --no-progress",
    "docs/results/real_arm/": (
        "OMP_NUM_THREADS=1 flexjoint compare --conditions real-arm --policies all"
        " --out docs/results/real_arm --no-progress"
    ),
    "docs/results/benchmark_env.json": "python scripts/benchmark_env.py",
    "docs/results/compare_speed.json": "python scripts/benchmark_compare.py --json docs/results/compare_speed.json",
    "docs/results/benchmark_backends.json": (
        "python scripts/benchmark_env.py --backends-json docs/results/benchmark_backends.json --cold-compile"
    ),
    "docs/results/paper/": "python scripts/reproduce_paper.py --out docs/results/paper --images docs/images",
    "docs/results/smc_tuning": "python scripts/tune_smc.py --out docs/results",
    "docs/results/teaching/": "python scripts/teaching_figures.py",
    "baselines/agents/": "flexjoint train (the command in each manifest.json)",
    "docs/results/sweep_benchmark.json": "OMP_NUM_THREADS=1 python scripts/benchmark_sweep.py --no-one-cpu",
    "docs/results/learning_curves.json": "python scripts/learning_curves.py",
}

BLOCK = re.compile(r"(<!-- generated: (?P<src>\S+) -->)\n(?P<body>.*?)(<!-- end generated -->)", re.S)
HEADING = re.compile(r"^(#{1,6}) (.*)$")


def producer(path: str) -> str:
    """The command that writes the results file ``path``."""
    for prefix, command in PRODUCERS.items():
        if path.startswith(prefix):
            return command
    return "the command that writes it"


def _missing(path: str) -> FileNotFoundError:
    return FileNotFoundError(f"{path} does not exist: run `{producer(path)}`, then `python scripts/sync_docs.py`")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


# --- Markdown sources -----------------------------------------------------------------------------


def markdown_section(text: str, section: str | None, name: str = "the file") -> str:
    """The whole Markdown ``text`` without its ``#`` title, or its section ``section``."""
    lines = text.splitlines()
    if section is None:
        if lines and lines[0].startswith("# "):
            lines = lines[1:]
        return "\n".join(lines).strip()
    for i, line in enumerate(lines):
        m = HEADING.match(line)
        if m and section in (m.group(2).split(" — ")[0].strip(), slug(m.group(2))):
            level = len(m.group(1))
            end = next(
                (j for j in range(i + 1, len(lines)) if (h := HEADING.match(lines[j])) and len(h.group(1)) <= level),
                len(lines),
            )
            return "\n".join(lines[i:end]).strip()
    raise KeyError(f"{name} has no section {section!r}")


# --- JSON sources ---------------------------------------------------------------------------------


def num(x: float | None, digits: int = 3) -> str:
    """A figure with ``digits`` significant digits, as the results files' Markdown prints them."""
    if x is None:
        return "—"
    return f"{x:.{digits}g}"


def _table(header: list[str], rows: list[list[str]], align: str | None = None) -> str:
    align = align or "|" + "---|" * len(header)
    return "\n".join(["| " + " | ".join(header) + " |", align] + ["| " + " | ".join(r) + " |" for r in rows])


def speed_single(data: dict[str, Any]) -> str:
    s, v = data["single"], data["vector_episodes"]
    lo, hi = v["range"]
    rows = [
        [
            "`env.step` through `gym.make`, whole `tracking` episodes, resets counted",
            f"{s['flexjoint_step_us']:.2f} µs",
        ],
        ["Pendulum-v1 `env.step`, whole episodes, resets counted, same run", f"{s['pendulum_step_us']:.2f} µs"],
        ["ratio FlexibleJoint-v0 / Pendulum-v1", f"{s['ratio']:.2f}"],
    ]
    if "flexjoint_reset_us" in s:
        rows.append(["one `tracking` reset", f"{s['flexjoint_reset_us']:.0f} µs"])
    rows += [
        ["a 10 s `paper-regulation` episode, zero action (1000 steps, reset included)", f"{data['episode_ms']:.1f} ms"],
        [
            f"vector env, N = {v['num_envs']}, whole episodes, copies resetting out of step",
            f"{v['env_steps_per_s'] / 1e6:.2f} M env-steps/s ({lo / 1e6:.2f}–{hi / 1e6:.2f} M over envs)",
        ],
    ]
    note = "A fixed random action in ±0.2 per episode (single env) or per copy (vector env): some copies run away."
    return _table(["measure", "value"], rows) + f"\n\n{note} Machine: {data['machine']}."


def speed_vector(data: dict[str, Any]) -> str:
    rows = []
    for r in data["vector"]:
        lo, hi = r["env_steps_per_s_range"]
        rows.append(
            [
                str(r["num_envs"]),
                f"{r['step_us']:.0f} µs",
                f"{r['env_steps_per_s'] / 1e6:.2f} M",
                f"{lo / 1e6:.2f}–{hi / 1e6:.2f} M",
            ]
        )
    header = ["num_envs", "one batched step (whole episode, resets counted)", "env-steps per second", "range over envs"]
    return _table(header, rows, "|---:|---:|---:|---:|")


def speed_controllers(data: dict[str, Any]) -> str:
    rows = [
        [r["controller"], f"{r['predict_us']:.2f} µs", f"{r['predict_4096_us']:.0f} µs"] for r in data["controllers"]
    ]
    return _table(["controller", "`predict`, one observation", "`predict`, 4096 observations"], rows, "|---|---:|---:|")


def compare_speed(data: dict[str, Any]) -> str:
    """``flexjoint compare``'s wall time, its split and peak memory, per case of one run."""
    cases = data["cases"]
    base = next((c["wall_seconds"] for c in cases if c["case"] == "default"), None)
    rows = []
    for c in cases:
        label = "default" if not c["args"] else "`" + " ".join(c["args"]) + "`"
        ratio = f" ({c['wall_seconds'] / base:.2f}× default)" if base and c["case"] != "default" else ""
        rows.append(
            [
                label,
                f"{c['wall_seconds']:.1f} s{ratio}",
                f"{c['rollouts']:.1f} s",
                f"{c['statistics']:.1f} s",
                f"{c['report']:.1f} s",
                f"{c['peak_rss_mb'] / 1e3:.2f} GB",
            ]
        )
    header = ["case", "wall time", "rollouts (worker time)", "statistics (worker time)", "report and figures"]
    return _table([*header, "peak RSS"], rows, "|---|---:|---:|---:|---:|---:|")


def speed_backends(data: dict[str, Any]) -> str:
    """The numpy and torch backends side by side, with the bare compiled RK4, as rates and ratios of one run."""
    if "backends" not in data:
        return "The torch backend was not measured in this run (`--no-torch`)."
    variants = [
        ("torch_float64", "torch float64"),
        ("torch_float64_tensors", "torch float64, tensor interface"),
        ("torch_float32", "torch float32"),
        ("torch_float32_tensors", "torch float32, tensor interface"),
    ]
    rows = []
    c = data["cpu"]
    isa = "AVX-512" if c["avx512f"] else ("AVX2" if c["avx2"] else "neither AVX2 nor AVX-512")
    gpu = data.get("gpu", {})
    for where, table in (("", data["backends"]), (f" on {gpu.get('device')}", gpu.get("backends", []))):
        for r in table:
            n = str(r["num_envs"])
            kernels = r.get("isa", c["torch_cpu_capability"])  # the vector extension the compiled kernels use
            rows.append([n, "numpy", f"{r['numpy'] / 1e6:.2f} M", "1", "—", "—", "—", "—"])
            for key, label in variants:
                rate, vs_numpy, vs_bare = r[key], r[f"{key}_vs_numpy"], r[f"{key}_vs_bare"]
                kernel = r.get(f"{key}_kernel_vs_bare")
                alone = "—" if kernel is None else f"{kernel:.2f}"
                share = "—" if kernel is None else f"{r[f'{key}_kernel_share']:.0%}"
                rate = f"{rate / 1e6:.2f} M"
                rows.append([n, label + where, rate, f"{vs_numpy:.2f}", f"{vs_bare:.2f}", alone, share, kernels])
            for dtype in ("float64", "float32"):
                bare = f"{r[f'bare_{dtype}'] / 1e6:.2f} M"
                rows.append([n, f"bare compiled RK4, {dtype}{where}", bare, "—", "1", "1", "100%", kernels])
    header = [
        "num_envs",
        "backend",
        "env-steps per second",
        "× numpy",
        "× bare RK4 of its dtype",
        "its kernel alone, × bare RK4",
        "the kernel's share of a step",
        "vector extension",
    ]
    note = (
        f"CPU: {data['machine']}; vector extensions: {isa} (torch's kernels: {c['torch_cpu_capability']}); "
        f"one torch thread; torch {data['torch_version']}; "
        + (f"GPU: {gpu['device']}." if gpu else "no GPU (the rows of one appear here when the script finds one).")
    )
    return _table(header, rows, "|---:|---|---:|---:|---:|---:|---:|---|") + "\n\n" + note


def speed_torch_checks(data: dict[str, Any]) -> str:
    """The two backends' agreement over a whole episode, and the compiled kernel's start-up times."""
    if "equality" not in data:
        return "The torch backend was not measured in this run (`--no-torch`)."
    e = data["equality"]
    rows = [
        ["float64: largest state deviation from numpy [rad, rad/s]", f"{e['float64_state']:.2g}"],
        ["float64: largest reward deviation from numpy", f"{e['float64_reward']:.2g}"],
        ["float64: the same terminations and truncations at every step", "yes" if e["same_ends_float64"] else "no"],
        ["float32: largest state drift from numpy [rad, rad/s]", f"{e['float32_state']:.2g}"],
        ["float32: largest reward deviation from numpy", f"{e['float32_reward']:.2g}"],
    ]
    for key, c in data["compile"].items():
        kind, dtype = key.split("_")
        what = "kernel on disk" if kind == "warm" else "empty caches (first compile)"
        if c.get("build_s"):
            cost = f"built in {c['build_s']:.1f} s"
        else:
            cost = f"loaded in {c['load_s'] * 1e3:.0f} ms" if c["load_s"] < 0.1 else f"loaded in {c['load_s']:.2f} s"
        rows.append(
            [
                f"{dtype}, new process, {what}: import + reset, then the first step",
                f"{c['import_and_reset_s']:.1f} s + {c['first_step_s']:.1f} s ({cost})",
            ]
        )
        if "other_num_envs_first_step_s" in c:
            again = "rebuilt" if c["other_num_envs_rebuilt"] else "no rebuild"
            rows.append(
                [
                    f"{dtype}, {what}: then the first step of N = 1000 in the same process",
                    f"{c['other_num_envs_first_step_s'] * 1e3:.0f} ms ({again})",
                ]
            )
    n, steps = e["num_envs"], e["steps"]
    note = f"{n} copies of one whole `tracking` episode ({steps} steps), the same seeds and random actions in ±0.2."
    return _table(["measure", "value"], rows) + "\n\n" + note


def _agent_action(m: dict[str, Any]) -> str:
    action = m.get("action") or {}
    design = action.get("design", "torque")
    if design == "feedforward":
        return f"feedforward + correction (≤ {num(action.get('residual_torque'))} N·m)"
    if design == "smc-residual":
        return f"tuned SMC + residual (≤ {num(action.get('residual_torque'))} N·m)"
    if design == "blend-residual":
        return f"LQR + SMC blend + residual (≤ {num(action.get('residual_torque'))} N·m)"
    return design


def training(manifests: list[dict[str, Any]]) -> str:
    rows = []
    for m in manifests:
        resumed = "; ".join(f"resumed at {r['from_step']:,}" for r in m.get("resumed", [])) or "—"
        rows.append(
            [
                m["name"],
                m["algo"].upper(),
                _agent_action(m),
                f"{m['timesteps']:,}",
                str(m["seed"]),
                f"{m['wall_seconds'] / 60:.1f} min",
                f"{m['env_steps_per_second']:,.0f}",
                str(m.get("torch_threads", "—")),
                resumed,
                f"`{m['command']}`",
            ]
        )
    header = [
        "agent",
        "algorithm",
        "action",
        "env-steps",
        "seed",
        "wall time",
        "env-steps/s",
        "torch threads",
        "resumed",
        "command",
    ]
    return _table(header, rows, "|---|---|---|---:|---:|---:|---:|---:|---|---|")


def training_evaluation(manifests: list[dict[str, Any]]) -> str:
    rows = []
    for m in manifests:
        e = m["evaluation"]
        seeds = e["seeds"]
        rows.append(
            [
                m["name"],
                f"{seeds[0]}–{seeds[-1]}"
                if seeds == list(range(seeds[0], seeds[-1] + 1))
                else ", ".join(map(str, seeds)),
                f"{e['diverged']} + {e['lost_track']} / {len(seeds)}",
                num(e["e1_rmse"]),
                num(e["e1_rmse_after"]),
                num(e["torque_rms"]),
                num(e["torque_tv_rate"]),
                num(e["saturation_fraction"]),
            ]
        )
    header = [
        "agent",
        "seeds",
        "failed (diverged + lost track)",
        "RMSE e1 [rad]",
        "steady RMSE e1 [rad]",
        "RMS torque [N·m]",
        "TV(u)/s [N·m/s]",
        "at torque limit",
    ]
    return _table(header, rows, "|---|---|---:|---:|---:|---:|---:|---:|")


def _case_label(run: dict[str, Any]) -> str:
    if run["case"] == "regulation":
        return "regulation"
    return f"{num(run['frequency'])} Hz, A = {num(run['amplitude'])} rad"


def paper_steady_amplitude(data: dict[str, Any]) -> str:
    """Steady amplitude of e1 per scenario: continuous, 1 ms and 10 ms, paper and tuned gains (sat)."""
    columns = [(None, "paper"), (0.001, "paper"), (0.01, "paper"), (0.001, "tuned"), (0.01, "tuned")]
    cells: dict[str, dict[tuple, str]] = {}
    for run in data["runs"]:
        if run["switching"] != "sat" or (run["dt"], run["gains"]) not in columns:
            continue
        m = run["metrics"]
        text = num(m["steady_amplitude"], 2)
        if m["terminated"]:
            text += " (diverges)"
        elif m["sigma_entry_time"] is None or m["sigma_entry_time"] == float("inf"):
            text += " (σ never enters)"
        elif m["sigma_stays"] is False:
            text += " (σ leaves)"
        cells.setdefault(_case_label(run), {})[(run["dt"], run["gains"])] = text
    header = ["scenario", "continuous, paper", "1 ms, paper", "10 ms, paper", "1 ms, tuned", "10 ms, tuned"]
    rows = [[case] + [row.get(c, "—") for c in columns] for case, row in cells.items()]
    return _table(header, rows)


def sweep_runs(data: dict[str, Any]) -> str:
    w = data["wall_seconds"]
    n, cpus = data["runs"], data["cpus"]
    rows = [["one after the other, `flexjoint train`, no Ray", f"{w['serial']:.0f} s", "1"]]
    if w.get("sweep_1_cpu") is not None:
        rows.append(
            ["`flexjoint sweep --cpus 1`", f"{w['sweep_1_cpu']:.0f} s", f"{w['sweep_1_cpu'] / w['serial']:.2f}"]
        )
    rows.append(
        [f"`flexjoint sweep --cpus {cpus}`", f"{w['sweep_n_cpus']:.0f} s", f"{data['ratio_parallel_to_serial']:.2f}"]
    )
    ray = data["ray_seconds"][f"sweep{cpus}"]
    note = (
        f"\n\n{n} PPO runs of {data['timesteps_per_run']:,} env-steps each (`baselines/hyperparams/ppo.yml`). "
        f"Ray's start-up took {ray['start']:.1f} s and its shut-down {ray['shutdown']:.1f} s."
    )
    return _table(["way", "wall time", "ratio to one after the other"], rows, "|---|---:|---:|") + note


#: Steps of a full run of the shipped PPO recipe, and the runs a lab's study reaches.
FULL_RUN_STEPS = 2_400_000
LAB_RUNS = 300


def sweep_plan(data: dict[str, Any]) -> str:
    rate = statistics.median(data["env_steps_per_second"]["sweep_n_cpus"])
    run_min = FULL_RUN_STEPS / rate / 60
    rows = []
    for nodes, cores in ((1, data["cpus"]), (1, 32), (4, 32), (10, 32)):
        at_once = nodes * cores
        waves = -(-LAB_RUNS // at_once)
        rows.append(
            [f"{nodes} × {cores} cores", str(at_once), f"{60 * at_once / run_min:.0f}", f"{waves * run_min / 60:.1f} h"]
        )
    note = (
        f"Measured: {rate:,.0f} env-steps/s per run with {data['cpus']} runs at once, so a full run of "
        f"{FULL_RUN_STEPS:,} steps takes {run_min:.1f} min on one core. Assuming that rate per core holds on "
        f"larger nodes (one run per core, one torch thread each), {LAB_RUNS} such runs take:\n\n"
    )
    return note + _table(["cluster", "runs at once", "runs per hour", f"{LAB_RUNS} runs"], rows, "|---|---:|---:|---:|")


def _ratio(summary: dict[str, Any], policy: str, ref: str, key: str, cond: str = "tracking") -> str:
    """The paired ratio of ``policy`` to ``ref`` in ``cond``, as the report prints it."""
    from baselines.reporting import format_estimate

    m = summary[cond]["_paired"].get(policy, {}).get(ref, {}).get(key)
    return "—" if m is None else format_estimate(m)


def _learned(summary: dict[str, Any]) -> list[str]:
    """The report's learned policies: every policy of ``tracking`` but the controllers."""
    from baselines.controllers.registry import CONTROLLERS

    return [p for p in summary["tracking"] if not p.startswith("_") and p not in CONTROLLERS]


def scorecard(summary: dict[str, Any]) -> str:
    """Each learned policy against the targets' references, on nominal tracking: paired ratios
    (IQM [95% CI]) to LQR and the tuned SMC, failures, the worst condition's failure rate and
    the training-seed spread of the steady RMSE (worst run's median / median of the runs')."""
    rows = []
    for pol in _learned(summary):
        row = summary["tracking"][pol]
        worst = max((summary[c][pol]["failed"] / summary[c][pol]["episodes"], c) for c in summary if pol in summary[c])
        runs = row["e1_rmse_after"]["per_run_median"]
        spread = num(float(seed_spread(runs)), 2) if len(runs) > 1 else "—"
        rows.append(
            [
                pol,
                str(row["runs"]),
                _ratio(summary, pol, "lqr", "e1_rmse"),
                _ratio(summary, pol, "smc-tuned", "e1_rmse"),
                _ratio(summary, pol, "smc-tuned", "e1_rmse_after"),
                _ratio(summary, pol, "smc-tuned", "torque_rms"),
                _ratio(summary, pol, "smc-tuned", "torque_tv_rate"),
                f"{row['failed']} / {row['episodes']}",
                f"{worst[0]:.1%} ({worst[1]})",
                spread,
            ]
        )
    header = [
        "policy",
        "runs",
        "RMSE / lqr",
        "RMSE / smc-tuned",
        "steady RMSE / smc-tuned",
        "RMS torque / smc-tuned",
        "TV(u)/s / smc-tuned",
        "failed, tracking",
        "most failures (condition)",
        "worst run / median, steady",
    ]
    return _table(header, rows, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")


def robust_scorecard(summary: dict[str, Any]) -> str:
    """Steady RMSE of each learned policy paired against the reference controllers: mismatch-40%, noise, dt-20ms."""
    conds = [c for c in ("mismatch-40%", "noise", "dt-20ms") if c in summary]
    refs = list(dict.fromkeys(r for c in conds for d in summary[c]["_paired"].values() for r in d))
    rows = []
    for pol in _learned(summary):
        rows.append([pol] + [_ratio(summary, pol, r, "e1_rmse_after", c) for c in conds for r in refs])
    header = ["policy"] + [f"steady / {r}, {c}" for c in conds for r in refs]
    return _table(header, rows, "|---|" + "---:|" * (len(header) - 1))


def real_arm(summary: dict[str, Any]) -> str:
    """Each policy under each effect of a real arm: its steady RMSE (IQM, rad), its failed
    episodes, and its hardware-like ratios (IQM [95% CI]) to the tuned SMC and the LQR."""
    conds = list(summary)
    policies = [p for p in summary[conds[0]] if not p.startswith("_")]
    last = "hardware-like" if "hardware-like" in summary else None
    rows = []
    for pol in policies:
        cells = []
        for c in conds:
            entry = summary[c].get(pol)
            cells.append("—" if entry is None else f"{num(entry['e1_rmse_after']['iqm'])} ({entry['failed']})")
        if last:
            cells += [
                _ratio(summary, pol, ref, key, last) for ref in ("smc-tuned", "lqr") for key in ("e1_rmse_after",)
            ]
            cells.append(_ratio(summary, pol, "smc-tuned", "torque_rms", last))
        rows.append([pol, *cells])
    header = ["policy", *(f"{c}: steady RMSE (failed)" for c in conds)]
    if last:
        header += [
            "steady / smc-tuned, hardware-like",
            "steady / lqr, hardware-like",
            "RMS torque / smc-tuned, hardware-like",
        ]
    return _table(header, rows, "|---|" + "---:|" * (len(header) - 1))


def _failed(row: list) -> str:
    """A median curve's point: its median number of failed validation episodes, if any."""
    return f" ({row[4]:g} failed)" if row[4] else ""


def learning_curves(data: dict[str, Any]) -> str:
    """Per recipe with a timed history: steps, wall time and throughput per run, and its validation curve."""
    rows = []
    for name, d in data.items():
        med = [r for r in d["median"] if r[2] is not None]  # step, seconds, value, runs, failed
        if med:
            start, end = med[0], min(med, key=lambda r: (r[4], r[2]))  # the fewest failed, then the lowest value
            curve = f"{num(start[2])}{_failed(start)} → {num(end[2])}{_failed(end)} at {end[1] / 60:.1f} min"
        else:
            curve = "never scored: the median run lost every validation episode at every checkpoint"
        w = d["wall_seconds"]
        rows.append(
            [
                name,
                d["design"] or "—",
                str(len(d["runs"])),
                f"{d['timesteps']:,}",
                f"{min(w) / 60:.1f}–{max(w) / 60:.1f} min",
                f"{statistics.median(d['env_steps_per_second']):,.0f}",
                d["metric"],
                curve,
            ]
        )
    header = [
        "recipe",
        "action",
        "runs",
        "env-steps per run",
        "wall time per run",
        "env-steps/s (median)",
        "selection metric",
        "validation median: first scored → best",
    ]
    return _table(header, rows, "|---|---|---:|---:|---:|---:|---|---|")


#: ``(path glob, view) -> renderer``; the renderer takes the loaded JSON (a list for a glob).
RENDERERS: dict[tuple[str, str], Callable[[Any], str]] = {
    ("docs/results/compare/summary.json", "scorecard"): scorecard,
    ("docs/results/compare/summary.json", "robust"): robust_scorecard,
    ("docs/results/real_arm/summary.json", "real-arm"): real_arm,
    ("docs/results/learning_curves.json", "recipes"): learning_curves,
    ("docs/results/benchmark_env.json", "single"): speed_single,
    ("docs/results/benchmark_env.json", "vector"): speed_vector,
    ("docs/results/benchmark_env.json", "controllers"): speed_controllers,
    ("docs/results/benchmark_backends.json", "backends"): speed_backends,
    ("docs/results/compare_speed.json", "cases"): compare_speed,
    ("docs/results/benchmark_backends.json", "torch-checks"): speed_torch_checks,
    ("baselines/agents/**/manifest.json", "training"): training,
    ("baselines/agents/**/manifest.json", "evaluation"): training_evaluation,
    ("docs/results/paper/metrics.json", "steady-amplitude"): paper_steady_amplitude,
    ("docs/results/sweep_benchmark.json", "runs"): sweep_runs,
    ("docs/results/sweep_benchmark.json", "plan"): sweep_plan,
}


# --- blocks ---------------------------------------------------------------------------------------


def render(source: str, root: Path = ROOT) -> str:
    """The content of the block whose source is ``source`` (``PATH[#SECTION]``)."""
    path, _, anchor = source.partition("#")
    if path.endswith(".md"):
        file = root / path
        if not file.exists():
            raise _missing(path)
        return markdown_section(file.read_text(encoding="utf-8"), anchor or None, path)
    if (path, anchor) not in RENDERERS:
        raise KeyError(f"no renderer for {source!r}; known: {sorted('#'.join(k) for k in RENDERERS)}")
    if any(c in path for c in "*?["):
        files = sorted(glob.glob(str(root / path), recursive=True))
        if not files:
            raise _missing(path)
        data = [json.loads(Path(f).read_text(encoding="utf-8")) for f in files]
    else:
        if not (root / path).exists():
            raise _missing(path)
        data = json.loads((root / path).read_text(encoding="utf-8"))
    return RENDERERS[(path, anchor)](data)


def sources(text: str) -> list[str]:
    """The sources of the generated blocks in ``text``, in order."""
    return [m.group("src") for m in BLOCK.finditer(text)]


def sync_text(text: str, root: Path = ROOT) -> str:
    """``text`` with every generated block rewritten from its source."""

    def fill(m: re.Match) -> str:
        return f"{m.group(1)}\n\n{render(m.group('src'), root).strip()}\n\n{m.group(4)}"

    return BLOCK.sub(fill, text)


def documents(root: Path = ROOT) -> list[Path]:
    """README.md and docs/*.md (not the results' own Markdown)."""
    return [root / "README.md"] + sorted((root / "docs").rglob("*.md"))


def stale(root: Path = ROOT) -> list[Path]:
    """The documents with a generated block that differs from its source."""
    out = []
    for doc in documents(root):
        text = doc.read_text(encoding="utf-8")
        if sync_text(text, root) != text:
            out.append(doc)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a block is stale; write nothing")
    args = parser.parse_args(argv)
    changed = stale()
    if args.check:
        for doc in changed:
            print(f"stale: {doc.relative_to(ROOT)} (run python scripts/sync_docs.py)")
        return 1 if changed else 0
    for doc in changed:
        doc.write_text(sync_text(doc.read_text(encoding="utf-8")), encoding="utf-8")
        print(f"updated {doc.relative_to(ROOT)}")
    return 0
