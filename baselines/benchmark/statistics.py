"""Statistics of the benchmark: over training runs × episodes, and paired between policies.

A policy is one or more training runs of one recipe (a classical controller is one "run").
For each policy and condition the benchmark reports, over the episodes that did not fail
(:attr:`baselines.benchmark.evaluation.Episodes.values`; the failed ones are counted beside):

* the interquartile mean (IQM: the mean of the middle half, ``scipy.stats.trim_mean(x, 0.25)``,
  as rliable recommends) of the episodes of all runs pooled;
* its 95% percentile-bootstrap confidence interval. With one run that is
  ``scipy.stats.bootstrap(method="percentile")`` over the episodes. With several runs it is a
  *stratified* bootstrap, as rliable does it: each resample draws the runs with replacement,
  then the episodes within each drawn run, so the interval covers the spread over training
  seeds as well as over episodes (scipy has no two-level bootstrap, and rliable does not import
  beside pandas 3, so these few lines do it);
* each run's median beside the aggregate.

**Verdicts are paired.** "A beats B" on a metric is decided from the per-episode ratios A/B on
the same episodes (the same seeds, hence the same references, disturbances and plants): their
IQM and its bootstrap CI, as above over A's runs. A beats B when the CI lies below 1, loses when
it lies above 1; otherwise they are not separated. Overlapping marginal CIs decide nothing.
A deterministic condition runs once: one episode per run, and no interval.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from baselines.benchmark.evaluation import Episodes
from flexjoint_gym.enums import ChoiceEnum

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "MAX_FAILURE_RATE",
    "Verdict",
    "bootstrap_ci",
    "iqm",
    "paired_ratios",
    "ratio_entry",
    "runs_summary",
    "seed_spread",
    "stratified_ci",
    "summarize",
    "winner",
]

#: Resamples of every bootstrap interval.
BOOTSTRAP_RESAMPLES = 2000
#: A policy whose share of failed episodes in a condition exceeds this cannot win it.
MAX_FAILURE_RATE = 0.01
#: The bootstrap's generator keyword: ``rng`` from scipy 1.15, ``random_state`` before.
_RNG_KEYWORD = "rng" if "rng" in inspect.signature(stats.bootstrap).parameters else "random_state"


class Verdict(ChoiceEnum):
    """The paired comparison of A with B on one metric (lower is better)."""

    LOWER = "lower"  # the CI of the ratio A/B lies below 1: A is better
    HIGHER = "higher"  # it lies above 1: B is better
    NOT_SEPARATED = "not separated"  # it contains 1, or there is no interval (one episode)


def iqm(values: Sequence[float]) -> float:
    """The interquartile mean: 25% trimmed from each end, then the mean; ``nan`` if empty."""
    v = np.asarray(values, dtype=float)
    return float(stats.trim_mean(v, 0.25)) if v.size else math.nan


def _iqm_along(x: np.ndarray, axis: int) -> np.ndarray:
    return stats.trim_mean(x, 0.25, axis=axis)


def bootstrap_ci(values: Sequence[float], n_resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> tuple[float, float]:
    """The 95% percentile-bootstrap confidence interval of the IQM over resampled episodes.

    Seeded (``seed``), hence reproducible. One value gives ``(v, v)``; none ``(nan, nan)``.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    if v.size == 1 or np.all(v == v[0]):
        return float(v[0]), float(v[0])
    res = stats.bootstrap(
        (v,),
        _iqm_along,
        n_resamples=n_resamples,
        confidence_level=0.95,
        method="percentile",
        **{_RNG_KEYWORD: np.random.default_rng(seed)},
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _trim_means(sorted_rows: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``scipy.stats.trim_mean(row[:c], 0.25)`` of each sorted row, its first ``c`` entries valid."""
    low = (0.25 * counts).astype(np.int64)  # scipy cuts int(0.25 n) from each end
    cums = np.concatenate([np.zeros((len(counts), 1)), np.cumsum(sorted_rows, axis=1)], axis=1)
    rows = np.arange(len(counts))
    return (cums[rows, counts - low] - cums[rows, low]) / (counts - 2 * low)


def stratified_ci(
    groups: Sequence[np.ndarray], n_resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0
) -> tuple[float, float]:
    """The 95% CI of the pooled IQM of ``groups`` (one array per run): runs resampled with
    replacement, then episodes within each drawn run. One group is :func:`bootstrap_ci`."""
    groups = [np.asarray(g, dtype=float) for g in groups if np.size(g)]
    if len(groups) <= 1:
        return bootstrap_ci(groups[0] if groups else [], n_resamples, seed)
    rng = np.random.default_rng(seed)
    sizes = np.array([g.size for g in groups])
    width = int(sizes.max())
    padded = np.full((len(groups), width), np.inf)  # +inf sorts last and is never counted
    for i, g in enumerate(groups):
        padded[i, : g.size] = g
    runs = rng.integers(0, len(groups), (n_resamples, len(groups)))  # the runs of each resample
    picks = (rng.random((n_resamples, len(groups), width)) * sizes[runs][..., None]).astype(np.int64)
    values = padded[runs[..., None], picks]  # episodes drawn within each drawn run
    values[np.arange(width)[None, None, :] >= sizes[runs][..., None]] = np.inf  # a run draws its own count
    pooled = np.sort(values.reshape(n_resamples, -1), axis=1)
    draws = _trim_means(np.where(np.isinf(pooled), 0.0, pooled), sizes[runs].sum(axis=1))
    low, high = np.percentile(draws, [2.5, 97.5])
    return float(low), float(high)


def _metric(groups: Sequence[np.ndarray], with_ci: bool) -> dict[str, Any]:
    pooled = np.concatenate([np.asarray(g, dtype=float) for g in groups]) if groups else np.empty(0)
    ci = stratified_ci(groups) if with_ci and pooled.size > 1 else None
    medians = [float(np.median(g)) if np.size(g) else None for g in groups]
    return {"iqm": iqm(pooled), "ci95": ci, "n": int(pooled.size), "per_run_median": medians}


def seed_spread(medians: np.ndarray | Sequence[float]) -> np.ndarray:
    """A recipe's training-seed spread: its worst run's median over the median of its runs'
    medians (``per_run_median``), along the last axis."""
    medians = np.asarray(medians, dtype=float)
    return np.max(medians, axis=-1) / np.median(medians, axis=-1)


def runs_summary(runs: Sequence[Episodes], keys: Sequence[str], *, with_ci: bool = True) -> dict[str, Any]:
    """Counts, and per metric the IQM, CI, number of values and each run's median, of one
    policy in one condition: ``runs`` holds one :class:`Episodes` per training run."""
    total = sum(len(e) for e in runs)
    failed = sum(e.n_failed for e in runs)
    entry: dict[str, Any] = {
        "runs": len(runs),
        "episodes": total,
        "diverged": sum(e.n_diverged for e in runs),
        "lost_track": sum(e.n_lost_track for e in runs),
        "failed": failed,
        "success_rate": (total - failed) / total if total else math.nan,
    }
    for key in keys:
        entry[key] = _metric([e.values(key) for e in runs], with_ci)
    return entry


def _by_seed(episodes: Episodes, key: str) -> dict[int, float]:
    return {e.seed: e.value(key) for e in episodes if not e.failed and math.isfinite(e.value(key))}


def paired_ratios(a: Sequence[Episodes], b: Sequence[Episodes], key: str) -> list[np.ndarray]:
    """Per run of A, the ratios A/B of ``key`` on the episodes (seeds) that neither failed.

    B's value on a seed is its median over B's runs on that seed (B's value itself with one run).
    """
    b_runs = [_by_seed(e, key) for e in b]
    seeds = set().union(*b_runs) if b_runs else set()
    b_value = {s: float(np.median([r[s] for r in b_runs if s in r])) for s in seeds}
    out = []
    for run in a:
        mine = _by_seed(run, key)
        common = sorted(s for s in mine if s in b_value and b_value[s] > 0.0)
        out.append(np.array([mine[s] / b_value[s] for s in common]))
    return out


def ratio_entry(groups: Sequence[np.ndarray], with_ci: bool = True) -> dict[str, Any]:
    """The IQM of paired ratios, its CI and the :class:`Verdict`."""
    m = _metric(groups, with_ci)
    ci = m["ci95"]
    verdict = Verdict.NOT_SEPARATED
    if ci is not None and ci[1] < 1.0:
        verdict = Verdict.LOWER
    elif ci is not None and ci[0] > 1.0:
        verdict = Verdict.HIGHER
    return {"iqm": m["iqm"], "ci95": ci, "n": m["n"], "verdict": verdict.value}


def summarize(
    results: Mapping[str, Mapping[str, Sequence[Episodes]]],
    keys: Sequence[str],
    *,
    references: Sequence[str] = (),
    paired_keys: Sequence[str] = ("e1_rmse", "e1_rmse_after"),
    deterministic: Sequence[str] = (),
) -> dict[str, Any]:
    """``{condition: {policy: entry, ..., "_paired": ..., "_winner": ...}}`` from
    ``{condition: {policy: [Episodes of each run]}}``.

    ``_paired[policy][reference][key]`` is the :func:`ratio_entry` of policy/reference for each
    reference present; the conditions in ``deterministic`` get no intervals.
    """
    out: dict[str, Any] = {}
    for cond, per_policy in results.items():
        with_ci = cond not in deterministic
        out[cond] = {pol: runs_summary(runs, keys, with_ci=with_ci) for pol, runs in per_policy.items()}
        paired = {}
        for pol, runs in per_policy.items():
            refs = [r for r in references if r in per_policy and r != pol]
            paired[pol] = {
                ref: {k: ratio_entry(paired_ratios(runs, per_policy[ref], k), with_ci) for k in paired_keys}
                for ref in refs
            }
        out[cond]["_paired"] = paired
        out[cond]["_winner"] = winner(out[cond], per_policy, with_ci=with_ci)
    return out


def winner(
    entries: Mapping[str, Any], results: Mapping[str, Sequence[Episodes]], key: str = "e1_rmse", *, with_ci: bool = True
) -> dict[str, Any]:
    """The policy with the lowest IQM of ``key`` among those with at most :data:`MAX_FAILURE_RATE`
    failed episodes, and whether it is ``clear``: its paired ratio to the runner-up has a CI below 1."""
    cands = [
        (p, e)
        for p, e in entries.items()
        if not p.startswith("_") and e["episodes"] and e["failed"] <= MAX_FAILURE_RATE * e["episodes"] and e[key]["n"]
    ]
    if not cands:
        return {"policy": None}
    cands.sort(key=lambda pe: pe[1][key]["iqm"])
    best = cands[0][0]
    if len(cands) == 1:
        return {"policy": best, "metric": key, "clear": True, "runner_up": None, "ratio": None}
    runner_up = cands[1][0]
    ratio = ratio_entry(paired_ratios(results[best], results[runner_up], key), with_ci)
    clear = ratio["verdict"] == Verdict.LOWER.value
    return {"policy": best, "metric": key, "clear": clear, "runner_up": runner_up, "ratio": ratio}
