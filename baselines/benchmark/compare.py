"""The benchmark: every controller and agent, on the same scenarios, through the same rollout.

``flexjoint compare`` runs each policy on each condition for several seeds with
:func:`baselines.benchmark.metrics.rollout` and scores every episode with
:func:`baselines.benchmark.metrics.episode_metrics`. Across seeds it reports the interquartile mean
(IQM, the mean of the middle half, as rliable recommends) with a 95% percentile-bootstrap
confidence interval. An episode that terminates (the state ran away) is counted as
*diverged* and left out of the statistics, never averaged in. An episode whose error never
settles below 0.01 rad counts with a settling time of its whole duration.

The policies are built for each condition from the *nominal* model: under parameter
mismatch the controllers keep the nominal parameters while the plant changes. The
conditions are in :data:`CONDITIONS`; the policies in :data:`POLICIES`.

Outputs, in ``--out`` (every file written atomically): ``episodes.csv`` (one row per
episode), ``summary.json`` and ``summary.md`` (IQM and CI per policy and condition, and the
winner of each condition), ``bars_<metric>.png`` (a bar chart per metric) and
``trajectories.png`` (every policy on one nominal episode).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import flexjoint_gym  # noqa: F401
from baselines.benchmark.metrics import episode_metrics, rollout
from baselines.results import json_safe, write_atomic
from flexjoint_gym.disturbances import RandomDisturbance

ENV_ID = "FlexibleJoint-v0"
MISMATCHED = ("k", "I", "J", "m")


@dataclass(frozen=True)
class Condition:
    """A benchmark condition: a scenario and the env keywords that change it.

    ``mismatch`` draws the plant's k, I, J and m in ±mismatch (relative) each episode,
    while every controller keeps the nominal model.
    """

    name: str
    scenario: str
    env_kwargs: tuple = ()
    mismatch: float = 0.0
    robustness: bool = False

    def make_env(self, *, nominal: bool = False) -> gym.Env:
        kwargs = dict(self.env_kwargs)
        if self.mismatch and not nominal:
            kwargs["param_randomization"] = {name: self.mismatch for name in MISMATCHED}
        return gym.make(ENV_ID, scenario=self.scenario, **kwargs)


CONDITIONS: dict[str, Condition] = {
    c.name: c
    for c in (
        Condition("tracking", "tracking"),
        Condition("paper-regulation", "paper-regulation"),
        Condition("paper-tracking-0.5hz", "paper-tracking-0.5hz"),
        Condition("paper-tracking-1hz", "paper-tracking-1hz"),
        Condition("mismatch-20%", "tracking", mismatch=0.2, robustness=True),
        Condition("mismatch-40%", "tracking", mismatch=0.4, robustness=True),
        Condition("disturbance-x2", "tracking", (("disturbance", RandomDisturbance(bound=0.8)),), robustness=True),
        Condition("noise", "tracking", (("observation_noise", (1e-3, 1e-2, 1e-3, 1e-2)),), robustness=True),
        Condition("dt-20ms", "tracking", (("dt", 0.02),), robustness=True),
        Condition("torque-40Nm", "tracking", (("max_torque", 40.0),), robustness=True),
    )
}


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
#: The metrics of the summary table and the bar charts: field, label, lower is better.
METRICS = (
    ("e1_rmse", "RMSE e1 [rad]"),
    ("e1_rmse_after", "steady RMSE e1, t > 5 s [rad]"),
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
STEADY_FROM = 5.0  # s: the SMC's reaching transient lasts 3-4 s


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% (25% trimmed from each end)."""
    v = np.asarray(values, dtype=float)
    return float(_iqm_rows(v[None, :])[0]) if v.size else math.nan


def _iqm_rows(samples: np.ndarray) -> np.ndarray:
    """The IQM of each row of ``samples`` ``(B, n)``."""
    n = samples.shape[1]
    lo, hi = int(math.floor(0.25 * n)), int(math.ceil(0.75 * n))
    if hi <= lo:
        lo, hi = 0, n
    return np.sort(samples, axis=1)[:, lo:hi].mean(axis=1)


def bootstrap_ci(values: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float]:
    """95% percentile-bootstrap confidence interval of the IQM over resampled seeds."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    stats = _iqm_rows(v[rng.integers(0, v.size, (n_boot, v.size))])
    return float(np.percentile(stats, 2.5)), float(np.percentile(stats, 97.5))


def run_episode(policy: Any, env: gym.Env, seed: int) -> tuple[dict[str, Any], Any]:
    """One scored episode: every metric of :func:`episode_metrics`, plus the return."""
    traj = rollout(env, policy, seed)
    row = episode_metrics(traj, transient_time=STEADY_FROM).to_dict()
    row["episode_return"] = float(np.sum(traj.reward))
    row["diverged"] = bool(traj.terminated)
    return row, traj


def evaluate(
    policies: Sequence[str],
    conditions: Sequence[str],
    seeds: Sequence[int],
    progress: bool = True,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Run the suite; returns the per-episode rows and one recorded trajectory per policy."""
    rows, overlays = [], {}
    jobs = [(p, c) for c in conditions for p in policies]
    bar = _progress(len(jobs) * len(seeds), progress)
    for cond_name, pol_name in ((c, p) for p, c in jobs):
        cond = CONDITIONS[cond_name]
        policy = policy_builder(pol_name)(cond.make_env(nominal=True))
        env = cond.make_env()
        for seed in seeds:
            row, traj = run_episode(policy, env, seed)
            rows.append({"policy": pol_name, "condition": cond_name, "seed": seed, **row})
            if cond_name == "tracking" and seed == seeds[0]:
                overlays[pol_name] = traj
            bar.update(1)
        env.close()
    bar.close()
    return rows, overlays


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """IQM and CI per (condition, policy, metric) over the episodes that did not diverge."""
    out: dict[str, Any] = {}
    for cond in dict.fromkeys(r["condition"] for r in rows):
        out[cond] = {}
        for pol in dict.fromkeys(r["policy"] for r in rows if r["condition"] == cond):
            eps = [r for r in rows if r["condition"] == cond and r["policy"] == pol]
            ok = [r for r in eps if not r["diverged"]]
            entry = {"episodes": len(eps), "diverged": len(eps) - len(ok)}
            for key, _ in METRICS:
                if key == "settling_time":  # never settled: counts as the whole episode, not as missing
                    vals = np.array([r["duration"] if r[key] is None else r[key] for r in ok], dtype=float)
                else:
                    vals = np.array([r[key] for r in ok if r[key] is not None], dtype=float)
                vals = vals[np.isfinite(vals)]
                entry[key] = {"iqm": iqm(vals), "ci95": bootstrap_ci(vals), "n": int(vals.size)}
            out[cond][pol] = entry
        out[cond]["_winner"] = _winner(out[cond])
    return out


def _winner(per_policy: dict[str, Any], key: str = "e1_rmse") -> dict[str, Any]:
    """The policy with the lowest IQM of ``key`` among those that never diverged, and whether
    its CI separates it from the runner-up."""
    cands = [(p, e) for p, e in per_policy.items() if not p.startswith("_") and e["diverged"] == 0 and e[key]["n"]]
    if not cands:
        return {"policy": None}
    cands.sort(key=lambda pe: pe[1][key]["iqm"])
    best, entry = cands[0]
    clear = len(cands) == 1 or entry[key]["ci95"][1] < cands[1][1][key]["ci95"][0]
    return {"policy": best, "metric": key, "clear": bool(clear), "runner_up": cands[1][0] if len(cands) > 1 else None}


def _fmt(entry: dict[str, Any], key: str) -> str:
    m = entry[key]
    if not m["n"] or not math.isfinite(m["iqm"]):
        return "—"
    lo, hi = m["ci95"]
    return f"{m['iqm']:.3g} [{lo:.3g}, {hi:.3g}]"


def markdown(
    summary: dict[str, Any],
    keys: Sequence[str] = ("e1_rmse", "e1_rmse_after", "torque_rms", "torque_tv_rate", "saturation_fraction"),
) -> str:
    labels = dict(METRICS)
    lines = []
    for cond, per in summary.items():
        win = per["_winner"]
        note = (
            ""
            if win["policy"] is None
            else f" — lowest RMSE e1: **{win['policy']}**"
            + ("" if win["clear"] else f" (CI overlaps {win['runner_up']})")
        )
        lines += [
            f"\n### {cond}{note}\n",
            "| policy | diverged | " + " | ".join(labels[k] for k in keys) + " |",
            "|---|---:|" + "---:|" * len(keys),
        ]
        for pol, entry in per.items():
            if pol.startswith("_"):
                continue
            lines.append(
                f"| {pol} | {entry['diverged']}/{entry['episodes']} | "
                + " | ".join(_fmt(entry, k) for k in keys)
                + " |"
            )
    return (
        "\n".join(lines)
        + "\n\nIQM over seeds [95% bootstrap CI]; diverged episodes are excluded from the statistics.\n"
    )


def write_outputs(
    out: Path, rows: list[dict[str, Any]], summary: dict[str, Any], overlays: dict[str, Any], plots: bool = True
) -> None:
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(out / "episodes.csv", buf.getvalue())
    write_atomic(out / "summary.json", json.dumps(json_safe(summary), indent=2, allow_nan=False))
    write_atomic(out / "summary.md", markdown(summary))
    if plots:
        from baselines.plots import bar_charts, trajectory_overlay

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
    policies = args.policies or available_policies()
    for p in policies:
        policy_builder(p)
    unknown = [c for c in args.conditions if c not in CONDITIONS]
    if unknown:
        raise ValueError(f"unknown conditions {unknown}; conditions: {list(CONDITIONS)}")
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    seeds = list(range(args.seeds))
    rows, overlays = evaluate(policies, args.conditions, seeds, progress=not args.no_progress)
    summary = summarize(rows)
    write_outputs(Path(args.out), rows, summary, overlays, plots=not args.no_plots)
    print(markdown(summary))
    print(f"wrote {args.out}/episodes.csv, summary.json, summary.md" + ("" if args.no_plots else " and figures"))
    return 0
