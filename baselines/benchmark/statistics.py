"""Statistics across seeds: the interquartile mean, its bootstrap interval, and the benchmark summary.

Across the seeds of one policy in one condition the benchmark reports the interquartile
mean (IQM: the mean of the middle half, ``scipy.stats.trim_mean(x, 0.25)``, as rliable
recommends) with a 95% percentile-bootstrap confidence interval (``scipy.stats.bootstrap``).
Both are taken over the episodes that did not fail
(:attr:`baselines.benchmark.evaluation.Episodes.values`); the failed ones are counted beside
them: diverged, and lost track.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from baselines.benchmark.evaluation import Episodes

__all__ = ["BOOTSTRAP_RESAMPLES", "bootstrap_ci", "iqm", "summarize", "winner"]

#: Resamples of the bootstrap interval.
BOOTSTRAP_RESAMPLES = 2000
#: The bootstrap's generator keyword: ``rng`` from scipy 1.15, ``random_state`` before.
_RNG_KEYWORD = "rng" if "rng" in inspect.signature(stats.bootstrap).parameters else "random_state"


def iqm(values: Sequence[float]) -> float:
    """The interquartile mean: 25% trimmed from each end, then the mean; ``nan`` if empty."""
    v = np.asarray(values, dtype=float)
    return float(stats.trim_mean(v, 0.25)) if v.size else math.nan


def _iqm_along(x: np.ndarray, axis: int) -> np.ndarray:
    return stats.trim_mean(x, 0.25, axis=axis)


def bootstrap_ci(values: Sequence[float], n_resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> tuple[float, float]:
    """The 95% percentile-bootstrap confidence interval of the IQM, over resampled seeds.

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


def _entry(episodes: Episodes, keys: Sequence[str]) -> dict[str, Any]:
    """Counts and, per metric, IQM, CI and the number of values of one policy in one condition."""
    entry: dict[str, Any] = {
        "episodes": len(episodes),
        "diverged": episodes.n_diverged,
        "lost_track": episodes.n_lost_track,
        "failed": episodes.n_failed,
    }
    for key in keys:
        v = episodes.values(key)
        entry[key] = {"iqm": iqm(v), "ci95": bootstrap_ci(v), "n": int(v.size)}
    return entry


def summarize(results: Mapping[str, Mapping[str, Episodes]], keys: Sequence[str]) -> dict[str, Any]:
    """``{condition: {policy: entry, ..., "_winner": winner}}`` from ``{condition: {policy: Episodes}}``.

    An entry holds ``episodes``, ``diverged``, ``lost_track``, ``failed`` and, for each of
    ``keys``, ``{"iqm", "ci95", "n"}`` over the episodes that did not fail.
    """
    out: dict[str, Any] = {}
    for cond, per_policy in results.items():
        out[cond] = {pol: _entry(episodes, keys) for pol, episodes in per_policy.items()}
        out[cond]["_winner"] = winner(out[cond])
    return out


def winner(per_policy: Mapping[str, Any], key: str = "e1_rmse") -> dict[str, Any]:
    """The policy with the lowest IQM of ``key`` among those with no failed episode, and whether
    its CI separates it from the runner-up's (``clear``)."""
    cands = [(p, e) for p, e in per_policy.items() if not p.startswith("_") and e["failed"] == 0 and e[key]["n"]]
    if not cands:
        return {"policy": None}
    cands.sort(key=lambda pe: pe[1][key]["iqm"])
    best, entry = cands[0]
    clear = len(cands) == 1 or entry[key]["ci95"][1] < cands[1][1][key]["ci95"][0]
    runner_up = cands[1][0] if len(cands) > 1 else None
    return {"policy": best, "metric": key, "clear": bool(clear), "runner_up": runner_up}
