"""Tests of baselines.benchmark.statistics: the IQM, its bootstrap interval and the summary.

Oracles: the IQM of hand-picked samples (the mean of the middle half); the bootstrap interval
pinned (seeded) and against a loop over the same kind of resamples; the summary and the winner
of hand-made episodes (tests/_episodes.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _episodes import episode, episodes, hand_results
from scipy import stats

from baselines.benchmark.statistics import bootstrap_ci, iqm, summarize, winner

KEYS = ("e1_rmse", "settling_time", "torque_rms", "episode_return")


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.arange(1.0, 9.0)) == 4.5  # mean of 3, 4, 5, 6
    assert iqm([8, 1, 7, 2, 6, 3, 5, 4]) == 4.5  # order does not matter
    assert iqm([1.0, 2.0, 3.0, 4.0, 100.0]) == 3.0  # mean of 2, 3, 4: the outlier is trimmed
    assert iqm([5.0]) == 5.0 and iqm([1.0, 3.0]) == 2.0
    assert math.isnan(iqm([]))


def test_bootstrap_ci_is_pinned_and_seeded():
    v = [0.3, 0.1, 0.7, 0.2, 0.9, 0.4, 0.5]
    assert bootstrap_ci(v) == pytest.approx((0.22, 0.68), abs=1e-12)  # golden, seed 0
    assert bootstrap_ci(v, seed=1) == pytest.approx((0.24, 0.68), abs=1e-12)
    assert bootstrap_ci(v) == bootstrap_ci(v)
    assert bootstrap_ci([2.5, 2.5, 2.5]) == (2.5, 2.5) and bootstrap_ci([4.0]) == (4.0, 4.0)
    assert all(math.isnan(x) for x in bootstrap_ci([]))


def test_bootstrap_ci_agrees_with_a_direct_loop():
    v = np.random.default_rng(5).lognormal(size=9)
    rng = np.random.default_rng(0)
    boot = stats.trim_mean(v[rng.integers(0, v.size, (4000, v.size))], 0.25, axis=1)
    lo, hi = bootstrap_ci(v, n_resamples=4000)
    assert lo == pytest.approx(np.percentile(boot, 2.5), rel=0.05)
    assert hi == pytest.approx(np.percentile(boot, 97.5), rel=0.05)
    assert lo < iqm(v) < hi


def test_summarize_counts_failures_and_excludes_them():
    summary = summarize(hand_results(), KEYS)
    assert list(summary) == ["c1", "c2"] and list(summary["c1"]) == ["a", "b", "c", "_winner"]
    a = summary["c1"]["a"]
    assert (a["episodes"], a["diverged"], a["lost_track"], a["failed"]) == (6, 1, 1, 2)
    assert a["e1_rmse"]["n"] == 4 and a["e1_rmse"]["iqm"] == pytest.approx(0.25)  # (0.2 + 0.3) / 2
    assert a["e1_rmse"]["ci95"] == bootstrap_ci([0.1, 0.2, 0.3, 0.4])
    # the episode that never settled counts with its whole duration: IQM of 3, 4, 5, 10
    assert a["settling_time"]["n"] == 4 and a["settling_time"]["iqm"] == pytest.approx(4.5)
    b = summary["c1"]["b"]
    assert b["failed"] == 0 and b["e1_rmse"]["iqm"] == pytest.approx(0.7)
    assert b["torque_rms"]["n"] == 0 and math.isnan(b["torque_rms"]["iqm"])  # NaN is not a value
    assert b["episode_return"]["iqm"] == -1.0


def test_winner_has_no_failed_episode_and_is_clear_only_when_the_intervals_separate():
    summary = summarize(hand_results(), KEYS)
    # a has the lowest IQM but failed twice: b wins, clearly ahead of c
    assert summary["c1"]["_winner"] == {"policy": "b", "metric": "e1_rmse", "clear": True, "runner_up": "c"}
    assert summary["c2"]["_winner"] == {"policy": "b", "metric": "e1_rmse", "clear": False, "runner_up": "c"}
    only = summarize({"c": {"a": episodes("c", episode(0, 0.1, lost=True), episode(1, 0.2))}}, KEYS)
    assert only["c"]["_winner"] == {"policy": None}
    alone = summarize({"c": {"x": episodes("c", *(episode(s, 1.0 + s) for s in range(3)))}}, KEYS)
    assert alone["c"]["_winner"] == {"policy": "x", "metric": "e1_rmse", "clear": True, "runner_up": None}
    assert winner({"_winner": {}}) == {"policy": None}
