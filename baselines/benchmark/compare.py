"""The benchmark: every controller and agent, on the same conditions, through the one evaluation.

``flexjoint compare`` runs each policy of :data:`POLICIES` on each condition of
:data:`~baselines.benchmark.conditions.CONDITIONS` for several seeds with
:func:`baselines.benchmark.evaluation.evaluate`, which scores every episode on the one
steady window (t ≥ :data:`~baselines.benchmark.evaluation.STEADY_FROM` = 5 s) and flags the
failed ones (diverged, or lost track: steady RMSE of e1 above 0.1 rad). Across seeds it
reports the interquartile mean with a 95% percentile-bootstrap confidence interval
(:mod:`baselines.benchmark.statistics`) over the episodes that did not fail; the failed
ones are counted in the tables, never averaged in. An episode whose error never settles
below 0.01 rad counts with a settling time of its whole duration.

The policies are built for each condition from the *nominal* model: under parameter
mismatch the controllers keep the nominal parameters while the plant changes.

Outputs, in ``--out`` (every file written atomically; the names are stable, the docs quote
them): ``episodes.csv`` (one row per episode), ``summary.json`` and ``summary.md`` (IQM
and CI per policy and condition, the failure counts, and the winner of each condition),
``bars_<metric>.png`` (a bar chart per metric) and ``trajectories.png`` (every policy on
one nominal episode).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.benchmark.conditions import CONDITIONS, get_condition
from baselines.benchmark.evaluation import LOST_TRACK_RMSE, STEADY_FROM, Episodes, evaluate
from baselines.benchmark.statistics import summarize
from baselines.reporting import format_interval
from baselines.results import json_safe, write_atomic

__all__ = [
    "METRICS",
    "POLICIES",
    "STEADY_FROM",
    "add_arguments",
    "available_policies",
    "episode_rows",
    "main",
    "markdown",
    "policy_builder",
    "run_suite",
    "write_outputs",
]

#: The condition whose first seed is drawn in ``trajectories.png``.
OVERLAY_CONDITION = "tracking"
#: The columns of ``summary.md``.
TABLE_KEYS = ("e1_rmse", "e1_rmse_after", "torque_rms", "torque_tv_rate", "saturation_fraction")


def _smc_paper(env):
    from baselines.controllers.smc import SlidingModeController

    return SlidingModeController.for_env(env)


def _smc_tuned(env):
    from baselines.controllers.smc import TUNED_10MS_GAINS, SlidingModeController

    return SlidingModeController.for_env(env, **TUNED_10MS_GAINS)


def _lqr(env):
    from baselines.controllers.lqr import LQRController

    return LQRController.for_env(env)


def _fl(env):
    from baselines.controllers.feedback_linearization import FeedbackLinearizationController

    return FeedbackLinearizationController.for_env(env)


def _shipped(name: str) -> Callable:
    def build(env):
        from baselines.rl.agents import load_shipped

        return load_shipped(name).for_env(env)

    return build


#: name → builder(nominal env) of a policy with SB3's ``predict``.
POLICIES: dict[str, Callable] = {
    "smc-paper": _smc_paper,
    "smc-tuned": _smc_tuned,
    "lqr": _lqr,
    "feedback-lin": _fl,
    "ppo": _shipped("ppo"),
    "sac": _shipped("sac"),
    "td3": _shipped("td3"),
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


def run_suite(
    policies: Sequence[str], conditions: Sequence[str], seeds: Sequence[int], progress: bool = True
) -> tuple[dict[str, dict[str, Episodes]], dict[str, Any]]:
    """Every policy on every condition: ``{condition: {policy: Episodes}}``, and the trajectory
    of each policy on the first seed of :data:`OVERLAY_CONDITION`."""
    results: dict[str, dict[str, Episodes]] = {}
    overlays: dict[str, Any] = {}
    bar = _progress(len(policies) * len(conditions) * len(seeds), progress)
    for cond_name in conditions:
        record = cond_name == OVERLAY_CONDITION
        results[cond_name] = {}
        for pol_name in policies:
            episodes = evaluate(
                policy_builder(pol_name), get_condition(cond_name), seeds, record=record, progress=bar.update
            )
            results[cond_name][pol_name] = episodes
            if record:
                overlays[pol_name] = episodes[0].trajectory
    bar.close()
    return results, overlays


def episode_rows(results: Mapping[str, Mapping[str, Episodes]]) -> list[dict[str, Any]]:
    """One flat row per episode (``episodes.csv``): policy, condition, then :meth:`Episode.to_row`."""
    return [
        {"policy": pol, "condition": cond, **episode.to_row()}
        for cond, per_policy in results.items()
        for pol, episodes in per_policy.items()
        for episode in episodes
    ]


def _winner_note(win: Mapping[str, Any]) -> str:
    if win["policy"] is None:
        return ""
    overlap = "" if win["clear"] else f" (CI overlaps {win['runner_up']})"
    return f" — lowest RMSE e1: **{win['policy']}**{overlap}"


def markdown(summary: Mapping[str, Any], keys: Sequence[str] = TABLE_KEYS) -> str:
    """The tables of ``summary.md``: one per condition, a row per policy with its failure counts."""
    labels = dict(METRICS)
    lines = []
    for cond, per in summary.items():
        lines += [
            f"\n### {cond}{_winner_note(per['_winner'])}\n",
            "| policy | episodes | diverged | lost track | " + " | ".join(labels[k] for k in keys) + " |",
            "|---|---:|---:|---:|" + "---:|" * len(keys),
        ]
        for pol, e in per.items():
            if pol.startswith("_"):
                continue
            cells = [str(e["episodes"]), str(e["diverged"]), str(e["lost_track"])]
            cells += [format_interval(e[k]["iqm"], *e[k]["ci95"]) for k in keys]
            lines.append(f"| {pol} | " + " | ".join(cells) + " |")
    note = (
        "\n\nIQM over seeds [95% bootstrap CI] of the episodes that did not fail. An episode fails if it "
        f"diverged (the state ran away) or lost track (steady RMSE e1 over t ≥ {STEADY_FROM:g} s above "
        f"{LOST_TRACK_RMSE:g} rad); failed episodes are counted and excluded from the statistics.\n"
    )
    return "\n".join(lines) + note


def write_outputs(
    out: Path,
    results: Mapping[str, Mapping[str, Episodes]],
    summary: Mapping[str, Any],
    overlays: Mapping[str, Any],
    plots: bool = True,
) -> None:
    """``episodes.csv``, ``summary.json``, ``summary.md`` and (with ``plots``) the figures, in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = episode_rows(results)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(out / "episodes.csv", buf.getvalue())
    write_atomic(out / "summary.json", json.dumps(json_safe(summary), indent=2, allow_nan=False))
    write_atomic(out / "summary.md", markdown(summary))
    if plots:
        from baselines.reporting import bar_charts, trajectory_overlay

        bar_charts(summary, METRICS, out)
        trajectory_overlay(overlays, out / "trajectories.png")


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
        help=f"names of {list(POLICIES)} or run folders of flexjoint train (default: every available name)",
    )
    conditions = ", ".join(CONDITIONS).replace("%", "%%")  # argparse formats help with %
    parser.add_argument("--conditions", nargs="+", default=list(CONDITIONS), help=f"default: all of {conditions}")
    parser.add_argument("--seeds", type=int, default=5, help="episodes per policy and condition (default 5)")
    parser.add_argument("--out", default="results/compare", help="output folder (default results/compare)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def policy_builder(name: str) -> Callable:
    """The builder of a policy named in :data:`POLICIES`, or of the agent in a run folder
    (one holding ``manifest.json`` and ``model.zip``, as ``flexjoint train`` writes it)."""
    if name in POLICIES:
        return POLICIES[name]
    folder = Path(name)
    if (folder / "manifest.json").is_file() and (folder / "model.zip").is_file():

        def build(env):
            from baselines.rl.agents import AgentPolicy

            return AgentPolicy.load(folder).for_env(env)

        return build
    raise ValueError(
        f"unknown policy {name!r}: not one of {list(POLICIES)} nor a run folder with manifest.json and model.zip"
    )


def available_policies() -> list[str]:
    from baselines.rl.agents import shipped

    agents = shipped()
    return [p for p in POLICIES if p not in ("ppo", "sac", "td3") or p in agents]


def main(args: argparse.Namespace) -> int:
    """``flexjoint compare``: check the names, run the suite, write and print the tables."""
    policies = args.policies or available_policies()
    for p in policies:
        policy_builder(p)
    unknown = [c for c in args.conditions if c not in CONDITIONS]
    if unknown:
        raise ValueError(f"unknown conditions {unknown}; conditions: {list(CONDITIONS)}")
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    seeds = list(range(args.seeds))
    results, overlays = run_suite(policies, args.conditions, seeds, progress=not args.no_progress)
    summary = summarize(results, METRIC_KEYS)
    write_outputs(Path(args.out), results, summary, overlays, plots=not args.no_plots)
    print(markdown(summary))
    print(f"wrote {args.out}/episodes.csv, summary.json, summary.md" + ("" if args.no_plots else " and figures"))
    return 0
