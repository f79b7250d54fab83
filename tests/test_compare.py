"""Tests of baselines.benchmark.compare and baselines.plots.

Oracles: the IQM and the bootstrap CI against direct computation (scipy's trimmed mean,
a loop over the same resamples); the summary, winner and tables of hand-made episode rows.
Equivalence: the SMC scored through the benchmark equals the SMC run by hand.
"""

from __future__ import annotations

import argparse
import csv
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import flexjoint_gym  # noqa: F401 - registers FlexibleJoint-v0
from baselines.benchmark import compare
from baselines.benchmark.metrics import Trajectory, episode_metrics, rollout
from baselines.controllers.smc import SlidingModeController

METRIC_KEYS = [key for key, _ in compare.METRICS]


def test_iqm_is_the_mean_of_the_middle_half():
    assert compare.iqm(np.arange(1.0, 9.0)) == 4.5  # mean of 3, 4, 5, 6
    assert compare.iqm([8, 1, 7, 2, 6, 3, 5, 4]) == 4.5  # order does not matter
    assert compare.iqm([1.0, 2.0, 3.0, 4.0, 100.0]) == 3.0  # mean of 2, 3, 4: the outlier is trimmed
    assert compare.iqm([5.0]) == 5.0 and compare.iqm([1.0, 3.0]) == 2.0
    assert math.isnan(compare.iqm([]))


def test_iqm_equals_scipy_trimmed_mean():
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(0)
    for n in range(1, 20):
        v = rng.lognormal(size=n)
        assert compare.iqm(v) == pytest.approx(stats.trim_mean(v, 0.25), rel=1e-12), n


def test_bootstrap_ci_equals_a_direct_loop():
    stats = pytest.importorskip("scipy.stats")
    v = np.array([0.3, 0.1, 0.7, 0.2, 0.9, 0.4, 0.5])
    lo, hi = compare.bootstrap_ci(v, n_boot=500, seed=3)
    rng = np.random.default_rng(3)
    idx = rng.integers(0, v.size, (500, v.size))
    boot = [stats.trim_mean(v[row], 0.25) for row in idx]
    assert lo == pytest.approx(np.percentile(boot, 2.5), rel=1e-12)
    assert hi == pytest.approx(np.percentile(boot, 97.5), rel=1e-12)
    assert lo <= compare.iqm(v) <= hi and lo < hi
    assert compare.bootstrap_ci(v, n_boot=500, seed=3) == (lo, hi)  # seeded: reproducible
    assert compare.bootstrap_ci([2.5, 2.5, 2.5]) == (2.5, 2.5)
    assert all(math.isnan(x) for x in compare.bootstrap_ci([]))


def row(policy: str, condition: str, seed: int, e1_rmse: float, diverged: bool = False, **values) -> dict:
    """An episode row as evaluate() makes it, every metric 1.0 unless given."""
    out = {"policy": policy, "condition": condition, "seed": seed, "duration": 10.0, **dict.fromkeys(METRIC_KEYS, 1.0)}
    out.update(e1_rmse=e1_rmse, diverged=diverged, **values)
    return out


def hand_rows() -> list[dict]:
    rows = []
    # "a": the lowest RMSE, but one of its five episodes diverged (and has a huge RMSE)
    for seed, e in enumerate([0.1, 0.2, 0.3, 0.4]):
        rows.append(row("a", "c1", seed, e, settling_time=None if seed == 0 else 2.0 + seed))
    rows.append(row("a", "c1", 4, 1e6, diverged=True, settling_time=None))
    # "b" and "c" never diverge; b is clearly better than c
    rows += [row("b", "c1", s, e, torque_rms=math.nan) for s, e in enumerate([0.5, 0.6, 0.7, 0.8, 0.9])]
    rows += [row("c", "c1", s, e) for s, e in enumerate([5.0, 6.0, 7.0, 8.0, 9.0])]
    # in c2, b and c overlap
    rows += [row("b", "c2", s, e) for s, e in enumerate([1.0, 2.0, 3.0, 4.0, 5.0])]
    rows += [row("c", "c2", s, e) for s, e in enumerate([1.5, 2.5, 3.5, 4.5, 5.5])]
    return rows


def test_summarize_excludes_diverged_episodes_and_missing_values():
    summary = compare.summarize(hand_rows())
    assert list(summary) == ["c1", "c2"] and list(summary["c1"]) == ["a", "b", "c", "_winner"]
    a = summary["c1"]["a"]
    assert a["episodes"] == 5 and a["diverged"] == 1
    assert a["e1_rmse"]["n"] == 4 and a["e1_rmse"]["iqm"] == pytest.approx(0.25)  # (0.2 + 0.3) / 2, no 1e6
    assert a["e1_rmse"]["ci95"] == compare.bootstrap_ci([0.1, 0.2, 0.3, 0.4])
    # the episode that never settled counts with the whole duration: IQM of 3, 4, 5, 10
    assert a["settling_time"]["n"] == 4 and a["settling_time"]["iqm"] == pytest.approx(4.5)
    b = summary["c1"]["b"]
    assert b["diverged"] == 0 and b["e1_rmse"]["iqm"] == pytest.approx(0.7)
    assert b["torque_rms"]["n"] == 0 and math.isnan(b["torque_rms"]["iqm"])  # NaN is not a value


def test_winner_never_diverged_and_clear_only_when_the_intervals_separate():
    summary = compare.summarize(hand_rows())
    # a has the lowest IQM but diverged once: b wins, clearly ahead of c
    assert summary["c1"]["_winner"] == {"policy": "b", "metric": "e1_rmse", "clear": True, "runner_up": "c"}
    assert summary["c2"]["_winner"] == {"policy": "b", "metric": "e1_rmse", "clear": False, "runner_up": "c"}
    only = compare.summarize([row("a", "c", s, 0.1 * s, diverged=s == 0) for s in range(3)])
    assert only["c"]["_winner"] == {"policy": None}
    alone = compare.summarize([row("x", "c", s, 1.0 + s) for s in range(3)])
    assert alone["c"]["_winner"] == {"policy": "x", "metric": "e1_rmse", "clear": True, "runner_up": None}


def test_markdown_table():
    summary = compare.summarize(hand_rows())
    md = compare.markdown(summary)
    assert "### c1 — lowest RMSE e1: **b**\n" in md
    assert "### c2 — lowest RMSE e1: **b** (CI overlaps c)\n" in md
    lines = md.splitlines()
    a_line = next(line for line in lines if line.startswith("| a |"))
    assert a_line.startswith("| a | 1/5 | 0.25 [")
    b_line = next(line for line in lines if line.startswith("| b |"))
    assert b_line.split(" | ")[4] == "—"  # RMS torque: no finite value
    assert "diverged episodes are excluded" in md


def test_write_outputs_without_plots(tmp_path):
    rows = hand_rows()
    summary = compare.summarize(rows)
    compare.write_outputs(tmp_path, rows, summary, {}, plots=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv", "summary.json", "summary.md"]
    with open(tmp_path / "episodes.csv", newline="") as f:
        back = list(csv.DictReader(f))
    assert len(back) == len(rows) and list(back[0]) == list(rows[0])
    assert [r["e1_rmse"] for r in back] == [str(r["e1_rmse"]) for r in rows]

    def no_nan(token):
        raise AssertionError(f"summary.json holds {token}")

    data = json.loads((tmp_path / "summary.json").read_text(), parse_constant=no_nan)
    assert data["c1"]["a"]["e1_rmse"]["iqm"] == pytest.approx(0.25)
    assert data["c1"]["b"]["torque_rms"]["iqm"] is None and data["c1"]["b"]["torque_rms"]["ci95"] == [None, None]
    assert data["c1"]["_winner"]["policy"] == "b"
    assert (tmp_path / "summary.md").read_text() == compare.markdown(summary)


@pytest.mark.slow
def test_plots_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    rows = hand_rows()
    n = 50
    t = np.arange(n + 1) * 0.01
    traj = Trajectory(
        t=t,
        state=np.column_stack([np.sin(t), np.cos(t), np.sin(t), np.cos(t)]),
        reference=np.zeros((n + 1, 5)),
        torque=np.linspace(-1.0, 1.0, n),
        reward=np.zeros(n),
        dt=0.01,
        max_torque=100.0,
    )
    compare.write_outputs(tmp_path, rows, compare.summarize(rows), {"b": traj, "c": traj}, plots=True)
    for name in [f"bars_{key}.png" for key in METRIC_KEYS] + ["trajectories.png"]:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000, name
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def direct_smc_rows(scenario: str, seeds) -> list[dict]:
    """The SMC run by hand: gym.make, the controller for that env, the rollout, the metrics."""
    env = gym.make("FlexibleJoint-v0", scenario=scenario)
    controller = SlidingModeController.for_env(env)
    rows = []
    for seed in seeds:
        traj = rollout(env, controller, seed)
        metrics = episode_metrics(traj, transient_time=compare.STEADY_FROM).to_dict()
        rows.append({**metrics, "episode_return": float(np.sum(traj.reward)), "diverged": traj.terminated})
    return rows


def test_smc_through_compare_equals_smc_by_hand():
    direct = direct_smc_rows("paper-regulation", [0])[0]
    rows, overlays = compare.evaluate(["smc-paper"], ["paper-regulation"], [0], progress=False)
    assert len(rows) == 1 and overlays == {}
    got = rows[0]
    assert (got["policy"], got["condition"], got["seed"]) == ("smc-paper", "paper-regulation", 0)
    assert {k: v for k, v in got.items() if k not in ("policy", "condition", "seed")} == direct
    assert direct["e1_rmse"] > 0 and not direct["diverged"] and direct["n_steps"] == 1000
    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation")
    one, traj = compare.run_episode(SlidingModeController.for_env(env), env, 0)
    assert one == direct and traj.n_steps == 1000


def test_evaluate_orders_rows_and_keeps_the_tracking_overlay():
    rows, overlays = compare.evaluate(["smc-tuned", "lqr"], ["tracking", "paper-regulation"], [0, 1], progress=False)
    assert [(r["condition"], r["policy"], r["seed"]) for r in rows] == [
        (c, p, s) for c in ("tracking", "paper-regulation") for p in ("smc-tuned", "lqr") for s in (0, 1)
    ]
    assert sorted(overlays) == ["lqr", "smc-tuned"] and all(tr.n_steps == 1000 for tr in overlays.values())


def test_conditions_keep_the_nominal_model_for_the_policies():
    cond = compare.CONDITIONS["mismatch-20%"]
    nominal, plant = cond.make_env(nominal=True), cond.make_env()
    _, info_nominal = nominal.reset(seed=0)
    _, info_plant = plant.reset(seed=0)
    assert info_nominal.get("params", {}) == {}
    assert set(info_plant["params"]) == set(compare.MISMATCHED)
    assert all(
        0.8 <= info_plant["params"][name] / getattr(nominal.unwrapped.params, name) <= 1.2
        for name in compare.MISMATCHED
    )


def _args(tmp_path, **changes) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    compare.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path), "--no-plots", "--no-progress"])
    return argparse.Namespace(**{**vars(args), **changes})


def test_main_rejects_unknown_names_and_no_seeds(tmp_path):
    with pytest.raises(ValueError, match="unknown policy 'nope': not one of .* nor a run folder"):
        compare.main(_args(tmp_path, policies=["nope"]))
    with pytest.raises(ValueError, match="unknown conditions \\['mars'\\]"):
        compare.main(_args(tmp_path, policies=["lqr"], conditions=["mars"]))
    with pytest.raises(ValueError, match="--seeds must be >= 1"):
        compare.main(_args(tmp_path, policies=["lqr"], seeds=0))
    assert not any(tmp_path.iterdir())


def test_available_policies_lists_only_shipped_agents():
    from baselines.rl.agents import shipped

    names = compare.available_policies()
    assert names[:4] == ["smc-paper", "smc-tuned", "lqr", "feedback-lin"]
    assert set(names[4:]) == set(shipped()) & {"ppo", "sac", "td3"}


def test_a_run_folder_is_a_policy(tmp_path):
    """compare takes the folder of a finished training run, and evaluates its agent exactly as
    the same agent shipped: the shipped PPO's folder gives the figures of the name "ppo"."""
    from baselines.rl.agents import shipped

    folder = str(shipped()["ppo"])
    rows, _ = compare.evaluate(["ppo", folder], ["tracking"], [0], progress=False)
    by_name = {r["policy"]: r for r in rows}
    for key in ("e1_rmse", "e1_rmse_after", "torque_rms", "torque_tv_rate"):
        assert by_name[folder][key] == by_name["ppo"][key], key
