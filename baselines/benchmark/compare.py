"""The benchmark: every controller and agent, on the same episodes, through the one evaluation.

``flexjoint compare`` runs each policy on each condition of
:data:`~baselines.benchmark.conditions.CONDITIONS` with
:func:`baselines.benchmark.evaluation.evaluate`: all the episodes of a policy in a condition
run side by side in the native vector env. The episodes are **benchmark seeds**
(:mod:`baselines.benchmark.seeds`): by default the first 100 of each stochastic condition; a
deterministic condition (the paper's experiments) runs once. Nothing in the package was chosen
on these seeds, so its claims must hold on any others (``--seeds 5000:5100``).
The same report on validation seeds (``--seeds 1700000:1700200``) is how a recipe is chosen
without looking at the benchmark.

A policy is a classical controller, or every training run of one recipe: ``ppo`` is all the
shipped PPO runs, and ``NAME=DIR_GLOB`` names run folders of ``flexjoint train`` (e.g.
``ppo-mine=sweeps/s1/ppo/*``). Every episode is scored on the one steady window (t ≥ 5 s);
an episode *fails* if it diverged or lost track (steady RMSE of e1 above 0.1 rad), and failed
episodes are counted, never averaged in. The statistics (:mod:`baselines.benchmark.statistics`)
are the IQM over runs × episodes with a stratified bootstrap CI, each run's median, and paired
verdicts against the reference controllers.

Outputs, written to a temporary folder beside ``--out`` and renamed into place at the end (an
interrupted run leaves nothing that looks complete): ``episodes.csv`` (one row per episode),
``summary.json`` and ``summary.md`` (the report), ``run.json`` (command, git commit, seeds,
package versions, wall time), ``bars_<metric>.png`` and ``trajectories.png``.
"""

from __future__ import annotations

import argparse
import csv
import glob
import io
import json
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.benchmark.conditions import CONDITIONS, get_condition
from baselines.benchmark.evaluation import LOST_TRACK_RMSE, STEADY_FROM, Episodes, evaluate
from baselines.benchmark.seeds import BENCHMARK_END, parse_seeds
from baselines.benchmark.statistics import MAX_FAILURE_RATE, summarize
from baselines.reporting import format_estimate, format_number
from baselines.results import json_safe, write_atomic

__all__ = [
    "DEFAULT_EPISODES",
    "METRICS",
    "POLICIES",
    "REFERENCES",
    "PolicySpec",
    "add_arguments",
    "available_policies",
    "episode_rows",
    "main",
    "markdown",
    "resolve_policies",
    "run_suite",
    "write_outputs",
]

#: Episodes of each stochastic condition by default (benchmark seeds 0..99).
DEFAULT_EPISODES = 100
#: The condition whose first seed is drawn in ``trajectories.png``.
OVERLAY_CONDITION = "tracking"
#: The metrics of ``summary.md``, ``summary.json`` and the bar charts (``episodes.csv`` holds every metric).
TABLE_KEYS = ("e1_rmse", "e1_rmse_after", "torque_rms", "torque_tv_rate")
#: The controllers every policy is paired against: the tuned SMC, LQR, and the SMC on the
#: identified model (the one classical controller that holds ``mismatch-40%``).
REFERENCES = ("smc-tuned", "lqr", "smc-adaptive")


def _smc_paper(env):
    from baselines.controllers.smc import SlidingModeController

    return SlidingModeController.for_env(env)


def _smc_tuned(env):
    from baselines.controllers.smc import TUNED_10MS_GAINS, SlidingModeController

    return SlidingModeController.for_env(env, **TUNED_10MS_GAINS)


def _smc_adaptive(env):
    from baselines.controllers.adaptive_smc import AdaptiveSlidingModeController

    return AdaptiveSlidingModeController.for_env(env)


def _lqr(env):
    from baselines.controllers.lqr import LQRController

    return LQRController.for_env(env)


def _blend(env):
    from baselines.controllers.blend import TUNED_BLEND, BlendedController

    return BlendedController.for_env(env, **TUNED_BLEND)


def _fl(env):
    from baselines.controllers.feedback_linearization import FeedbackLinearizationController

    return FeedbackLinearizationController.for_env(env)


#: name → builder(nominal env) of a classical controller.
POLICIES: dict[str, Callable] = {
    "smc-paper": _smc_paper,
    "smc-tuned": _smc_tuned,
    "smc-adaptive": _smc_adaptive,
    "lqr": _lqr,
    "feedback-lin": _fl,
    "lqr-smc-blend": _blend,
}
#: The metrics of the summary and the bar charts: field and label (lower is better, but the return).
METRICS = (
    ("e1_rmse", "RMSE e1 [rad]"),
    ("e1_rmse_after", f"steady RMSE e1, t ≥ {STEADY_FROM:g} s [rad]"),
    ("e1_iae", "IAE [rad·s]"),
    ("e1_max", "max |e1| [rad]"),
    ("settling_time", "settling time [s]"),
    ("e2_rmse", "RMSE e2 [rad/s]"),
    ("torque_rms", "RMS torque [N·m]"),
    ("torque_energy", "∫u² dt [N²·m²·s]"),
    ("torque_peak", "peak |u| [N·m]"),
    ("torque_tv_rate", "TV(u)/s [N·m/s]"),
    ("saturation_fraction", "at torque limit [fraction]"),
    ("episode_return", "return"),
)
METRIC_KEYS = tuple(key for key, _ in METRICS)


# ---------------------------------------------------------------------------------------------
# Policies: a classical controller, or the runs of one recipe
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PolicySpec:
    """A policy of the benchmark: its name and one builder per training run (one for a controller)."""

    name: str
    builders: tuple[Callable, ...]
    runs: tuple[str, ...]  # a label per run (its folder), for the tables


def _agent_builder(folder: Path) -> Callable:
    def build(env):
        from baselines.rl.agents import AgentPolicy

        return AgentPolicy.load(folder).for_env(env)

    return build


def _run_folders(folder: Path) -> list[Path]:
    """A run folder itself, or the run folders directly inside it (a recipe's seeds)."""
    from baselines.rl.agents import shipped_runs

    return shipped_runs(folder)


def _agent_spec(name: str, folders: Sequence[Path]) -> PolicySpec:
    from baselines.rl.agents import read_manifest

    for f in folders:
        read_manifest(f)  # a bad or tampered agent is refused before the first episode
    return PolicySpec(name, tuple(_agent_builder(f) for f in folders), tuple(str(f) for f in folders))


def _one_policy(text: str) -> PolicySpec:
    from baselines.rl.agents import shipped

    name, sep, pattern = text.partition("=")
    if sep:
        if not name or name in POLICIES:
            raise ValueError(f"--policies {text!r}: NAME=DIR_GLOB needs a new name (not one of {list(POLICIES)})")
        folders = [f for p in sorted(glob.glob(pattern)) for f in _run_folders(Path(p))]
        if not folders:
            raise ValueError(f"--policies {text!r}: {pattern!r} matches no run folder of flexjoint train")
        return _agent_spec(name, folders)
    if text in POLICIES:
        return PolicySpec(text, (POLICIES[text],), (text,))
    agents = shipped()
    if text in agents:
        return _agent_spec(text, _run_folders(agents[text]))
    folders = _run_folders(Path(text))
    if folders:
        return _agent_spec(Path(text).name, folders)
    known = list(POLICIES) + sorted(agents)
    raise ValueError(f"unknown policy {text!r}: not one of {known}, a run folder of flexjoint train, nor NAME=DIR_GLOB")


def resolve_policies(texts: Sequence[str]) -> list[PolicySpec]:
    """The policies named on the command line; a name given twice is refused."""
    specs = [_one_policy(t) for t in texts]
    names = [s.name for s in specs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"--policies names {twice} more than once; each policy must be named once")
    return specs


def available_policies() -> list[str]:
    """The default policies: every controller, and the shipped agents."""
    from baselines.rl.agents import shipped

    return [*POLICIES, *shipped()]


# ---------------------------------------------------------------------------------------------
# Running the suite
# ---------------------------------------------------------------------------------------------


def run_suite(
    policies: Sequence[PolicySpec], conditions: Sequence[str], seeds: Sequence[int], progress: bool = True
) -> tuple[dict[str, dict[str, list[Episodes]]], dict[str, Any]]:
    """Every policy on every condition: ``{condition: {policy: [Episodes of each run]}}``, and
    the trajectory of each policy's first run on the first seed of :data:`OVERLAY_CONDITION`."""
    results: dict[str, dict[str, list[Episodes]]] = {}
    overlays: dict[str, Any] = {}
    conds = [get_condition(c) for c in conditions]
    total = sum(len(p.builders) * (1 if c.deterministic else len(seeds)) for c in conds for p in policies)
    bar = _progress(total, progress)
    for cond in conds:
        cond_seeds = list(seeds[:1]) if cond.deterministic else list(seeds)
        record = cond.name == OVERLAY_CONDITION
        results[cond.name] = {}
        for spec in policies:
            runs = [
                evaluate(build, cond, cond_seeds, record=record and i == 0, progress=bar.update)
                for i, build in enumerate(spec.builders)
            ]
            results[cond.name][spec.name] = runs
            if record:
                overlays[spec.name] = runs[0][0].trajectory
    bar.close()
    return results, overlays


def episode_rows(results: Mapping[str, Mapping[str, Sequence[Episodes]]]) -> list[dict[str, Any]]:
    """One flat row per episode (``episodes.csv``): policy, run, condition, then :meth:`Episode.to_row`."""
    return [
        {"policy": pol, "run": i, "condition": cond, **episode.to_row()}
        for cond, per_policy in results.items()
        for pol, runs in per_policy.items()
        for i, episodes in enumerate(runs)
        for episode in episodes
    ]


# ---------------------------------------------------------------------------------------------
# The report
# ---------------------------------------------------------------------------------------------


def _winner_note(win: Mapping[str, Any]) -> str:
    if win["policy"] is None:
        return " — no policy without failures"
    if win["runner_up"] is None:
        return f" — lowest RMSE e1: **{win['policy']}**"
    r = win["ratio"]
    how = "ahead of" if win["clear"] else "not separated from"
    return f" — lowest RMSE e1: **{win['policy']}**, {how} {win['runner_up']} (paired ratio {format_estimate(r)})"


def _condition_table(cond: str, per: Mapping[str, Any], keys: Sequence[str], labels: Mapping[str, str]) -> list[str]:
    lines = [
        f"\n### {cond}{_winner_note(per['_winner'])}\n",
        "| policy | runs | episodes | diverged | lost track | " + " | ".join(labels[k] for k in keys) + " |",
        "|---|---:|---:|---:|---:|" + "---:|" * len(keys),
    ]
    for pol, e in per.items():
        if pol.startswith("_"):
            continue
        cells = [str(e["runs"]), str(e["episodes"]), str(e["diverged"]), str(e["lost_track"])]
        lines.append(f"| {pol} | " + " | ".join(cells + [format_estimate(e[k]) for k in keys]) + " |")
    return lines


def _spread_table(per: Mapping[str, Any]) -> list[str]:
    multi = {p: e for p, e in per.items() if not p.startswith("_") and e["runs"] > 1}
    if not multi:
        return []
    lines = ["", "Each run's median steady RMSE e1 [rad]:", ""]
    for pol, e in multi.items():
        lines.append(f"- {pol}: " + ", ".join(format_number(v) for v in e["e1_rmse_after"]["per_run_median"]))
    return lines


def _paired_table(per: Mapping[str, Any]) -> list[str]:
    refs = list(dict.fromkeys(r for d in per["_paired"].values() for r in d))
    if not refs:
        return []
    head = [f"{label} / {r}" for r in refs for label in _PAIRED_LABELS.values()]
    lines = ["", "Paired ratios (IQM [95% CI] of per-episode ratios; < 1: the policy is better):", ""]
    lines += ["| policy | " + " | ".join(head) + " |", "|---|" + "---:|" * len(head)]
    for pol, d in per["_paired"].items():
        cells = []
        for r in refs:
            for k in _PAIRED_LABELS:
                m = d.get(r, {}).get(k)
                cells.append("—" if m is None else f"{format_estimate(m)} {_VERDICT_MARK[m['verdict']]}".rstrip())
        lines.append(f"| {pol} | " + " | ".join(cells) + " |")
    return lines


_VERDICT_MARK = {"lower": "(better)", "higher": "(worse)", "not separated": ""}
#: The metrics of the paired ratios (every one of TABLE_KEYS), by their short label.
_PAIRED_LABELS = {
    "e1_rmse": "RMSE",
    "e1_rmse_after": "steady RMSE",
    "torque_rms": "RMS torque",
    "torque_tv_rate": "TV(u)/s",
}


def markdown(summary: Mapping[str, Any], keys: Sequence[str] = TABLE_KEYS) -> str:
    """The report ``summary.md``: a section per condition with its table, the training-seed spread
    and the paired ratios against the reference controllers."""
    labels = dict(METRICS)
    lines: list[str] = []
    for cond, per in summary.items():
        lines += _condition_table(cond, per, keys, labels) + _spread_table(per) + _paired_table(per)
    note = (
        "\n\nIQM over runs × episodes [95% stratified bootstrap CI] of the episodes that did not fail; "
        "a deterministic condition runs once, without an interval. An episode fails if it diverged "
        f"(the state ran away) or lost track (steady RMSE e1 over t ≥ {STEADY_FROM:g} s above "
        f"{LOST_TRACK_RMSE:g} rad); failed episodes are counted and excluded from the statistics, and a "
        f"policy with more than {MAX_FAILURE_RATE:.0%} failed episodes cannot win a condition.\n"
    )
    return "\n".join(lines) + note


def _episodes_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def write_outputs(
    out: Path,
    results: Mapping[str, Mapping[str, Sequence[Episodes]]],
    summary: Mapping[str, Any],
    overlays: Mapping[str, Any],
    run: Mapping[str, Any],
    plots: bool = True,
) -> None:
    """Write the outputs into a temporary folder beside ``out``, then rename it into place."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    tmp.chmod(0o755)  # mkdtemp's folder is private; the report is not
    try:
        write_atomic(tmp / "episodes.csv", _episodes_csv(episode_rows(results)))
        write_atomic(tmp / "summary.json", json.dumps(json_safe(summary), indent=2, allow_nan=False))
        write_atomic(tmp / "summary.md", markdown(summary))
        if plots:
            from baselines.reporting import bar_charts, trajectory_overlay

            bar_charts(summary, [(k, label) for k, label in METRICS if k in TABLE_KEYS], tmp)
            trajectory_overlay(overlays, tmp / "trajectories.png")
        write_atomic(tmp / "run.json", json.dumps(json_safe(dict(run)), indent=2))
        _replace_folder(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _replace_folder(new: Path, out: Path) -> None:
    """Move ``new`` to ``out``; a previous report there is moved aside first, then removed."""
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{time.time_ns()}")
        out.rename(old)
    new.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# ---------------------------------------------------------------------------------------------
# The command
# ---------------------------------------------------------------------------------------------


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool):
    if not enabled:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:
        return _NoBar()
    return tqdm(total=total, desc="episodes", unit="ep")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--policies",
        nargs="+",
        default=None,
        help=f"names of {list(POLICIES)} or of shipped agents (baselines/agents/), run folders of "
        "flexjoint train, or NAME=DIR_GLOB (all run folders of one recipe); default: every controller "
        "and shipped agent",
    )
    conditions = ", ".join(CONDITIONS).replace("%", "%%")  # argparse formats help with %
    parser.add_argument("--conditions", nargs="+", default=list(CONDITIONS), help=f"default: all of {conditions}")
    parser.add_argument(
        "--seeds",
        default=str(DEFAULT_EPISODES),
        help=f"benchmark seeds (< {BENCHMARK_END:,}): a count N (seeds 0..N-1), a range A:B (B excluded) or a "
        f"list a,b,c (default {DEFAULT_EPISODES}); a deterministic condition runs once. Validation seeds "
        f"({BENCHMARK_END:,} and up, e.g. 1700000:1700200) give the same report for choosing a recipe",
    )
    parser.add_argument("--out", default="results/compare", help="output folder (default results/compare)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / "summary.md").is_file():
        raise ValueError(f"--out {out} holds files that are not a compare report; choose another folder")


def run_record(argv: Sequence[str], seeds: Sequence[int], policies: Sequence[PolicySpec], wall: float) -> dict:
    """``run.json``: what produced the report."""
    from importlib import metadata

    from baselines.rl.train import git_commit

    versions = {}
    for pkg in ("flexjoint-gym", "gymnasium", "numpy", "scipy", "stable-baselines3", "torch"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {
        "command": "flexjoint " + " ".join(argv or sys.argv[1:]),
        "git_commit": git_commit(),
        "seeds": list(seeds),
        "policies": {p.name: list(p.runs) for p in policies},
        "versions": versions,
        "python": sys.version.split()[0],
        "wall_seconds": round(wall, 1),
    }


def main(args: argparse.Namespace, argv: Sequence[str] = ()) -> int:
    """``flexjoint compare``: check every input, run the suite, write and print the report."""
    started = time.time()
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    out = Path(args.out)
    _check_out(out)
    seeds = parse_seeds(args.seeds)
    policies = resolve_policies(args.policies or available_policies())
    unknown = [c for c in args.conditions if c not in CONDITIONS]
    if unknown:
        raise ValueError(f"unknown conditions {unknown}; conditions: {list(CONDITIONS)}")
    deterministic = [c for c in args.conditions if CONDITIONS[c].deterministic]
    results, overlays = run_suite(policies, args.conditions, seeds, progress=not args.no_progress)
    summary = summarize(
        results, TABLE_KEYS, references=REFERENCES, deterministic=deterministic, paired_keys=tuple(_PAIRED_LABELS)
    )
    wall = time.time() - started
    write_outputs(out, results, summary, overlays, run_record(argv, seeds, policies, wall), plots=not args.no_plots)
    print(markdown(summary))
    print(f"{len(seeds)} episodes per stochastic condition in {wall:.0f} s; wrote {out}/summary.md, summary.json, "
          "episodes.csv, run.json" + ("" if args.no_plots else " and figures"))  # fmt: skip
    return 0
