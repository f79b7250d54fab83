"""Tests of baselines.benchmark.compare: the suite, its tables and its files.

The statistics are tested in test_statistics.py, the evaluation in test_evaluation.py. Here:
the tables and files of hand-made episodes (tests/_episodes.py), and the suite against the one
evaluation (equivalence) with golden values of the SMC.
"""

from __future__ import annotations

import argparse
import csv
import json

import numpy as np
import pytest
from _episodes import hand_results

import flexjoint_gym  # noqa: F401 - registers FlexibleJoint-v0
from baselines.benchmark import compare
from baselines.benchmark.evaluation import evaluate
from baselines.benchmark.metrics import Trajectory
from baselines.benchmark.statistics import summarize
from baselines.controllers.smc import SlidingModeController


def hand_summary():
    return summarize(hand_results(), compare.METRIC_KEYS)


def test_markdown_tables_count_the_failures():
    md = compare.markdown(hand_summary())
    assert "### c1 — lowest RMSE e1: **b**\n" in md
    assert "### c2 — lowest RMSE e1: **b** (CI overlaps c)\n" in md
    lines = md.splitlines()
    assert "| policy | episodes | diverged | lost track | RMSE e1 [rad] | steady RMSE e1, t ≥ 5 s [rad] |" in md
    a_line = next(line for line in lines if line.startswith("| a |"))
    assert a_line.startswith("| a | 6 | 1 | 1 | 0.25 [0.1, 0.4] | 0.01 [0.01, 0.01] |")
    b_line = next(line for line in lines if line.startswith("| b |"))
    assert b_line.split(" | ")[6] == "–"  # RMS torque: no finite value
    assert "failed episodes are counted and excluded from the statistics" in md


def test_write_outputs_without_plots(tmp_path):
    results, summary = hand_results(), hand_summary()
    compare.write_outputs(tmp_path, results, summary, {}, plots=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv", "summary.json", "summary.md"]
    with open(tmp_path / "episodes.csv", newline="") as f:
        back = list(csv.DictReader(f))
    rows = compare.episode_rows(results)
    assert len(back) == len(rows) == 26 and list(back[0])[:4] == ["policy", "condition", "seed", "duration"]
    assert [r["e1_rmse"] for r in back] == [str(r["e1_rmse"]) for r in rows]
    assert [(r["diverged"], r["lost_track"]) for r in back[4:6]] == [("True", "False"), ("False", "True")]

    def no_nan(token):
        raise AssertionError(f"summary.json holds {token}")

    data = json.loads((tmp_path / "summary.json").read_text(), parse_constant=no_nan)
    assert data["c1"]["a"]["e1_rmse"]["iqm"] == pytest.approx(0.25) and data["c1"]["a"]["lost_track"] == 1
    assert data["c1"]["b"]["torque_rms"]["iqm"] is None and data["c1"]["b"]["torque_rms"]["ci95"] == [None, None]
    assert data["c1"]["_winner"]["policy"] == "b"
    assert (tmp_path / "summary.md").read_text() == compare.markdown(summary)


@pytest.mark.slow
def test_plots_are_written(tmp_path):
    pytest.importorskip("matplotlib")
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
    compare.write_outputs(tmp_path, hand_results(), hand_summary(), {"b": traj, "c": traj}, plots=True)
    for name in [f"bars_{key}.png" for key in compare.METRIC_KEYS] + ["trajectories.png"]:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000, name
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def test_the_suite_is_the_one_evaluation():
    results, overlays = compare.run_suite(["smc-paper"], ["paper-regulation"], [0], progress=False)
    direct = evaluate(SlidingModeController.for_env, "paper-regulation", [0])
    got = results["paper-regulation"]["smc-paper"]
    assert overlays == {} and got[0].metrics == direct[0].metrics and got[0].episode_return == direct[0].episode_return
    m = got[0].metrics  # golden values: the paper's SMC on its regulation at 10 ms
    assert (m.e1_rmse, m.e1_rmse_after, m.steady_amplitude) == pytest.approx(
        (0.08987652200317656, 0.004540053982276341, 0.006307469367011751), rel=1e-9
    )


def test_run_suite_orders_conditions_and_policies_and_keeps_the_tracking_overlay():
    results, overlays = compare.run_suite(["smc-tuned", "lqr"], ["tracking", "dt-20ms"], [0, 1], progress=False)
    assert list(results) == ["tracking", "dt-20ms"] and all(list(r) == ["smc-tuned", "lqr"] for r in results.values())
    assert all(eps.seeds == [0, 1] for r in results.values() for eps in r.values())
    assert sorted(overlays) == ["lqr", "smc-tuned"] and all(tr.n_steps == 1000 for tr in overlays.values())
    assert results["dt-20ms"]["lqr"][0].metrics.n_steps == 500
    rows = compare.episode_rows(results)
    assert [(r["condition"], r["policy"], r["seed"]) for r in rows] == [
        (c, p, s) for c in ("tracking", "dt-20ms") for p in ("smc-tuned", "lqr") for s in (0, 1)
    ]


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


def test_main_writes_the_stable_file_names(tmp_path, capsys):
    assert compare.main(_args(tmp_path, policies=["lqr"], conditions=["paper-regulation"], seeds=1)) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv", "summary.json", "summary.md"]
    assert "| lqr | 1 | 0 | 0 |" in capsys.readouterr().out


def test_available_policies_lists_only_shipped_agents():
    from baselines.rl.agents import shipped

    names = compare.available_policies()
    assert names[:4] == ["smc-paper", "smc-tuned", "lqr", "feedback-lin"]
    assert set(names[4:]) == set(shipped()) & {"ppo", "sac", "td3"}


@pytest.mark.slow
def test_a_run_folder_is_a_policy():
    """compare takes the folder of a finished training run, and evaluates its agent exactly as
    the same agent shipped: the shipped PPO's folder gives the figures of the name "ppo"."""
    from baselines.rl.agents import shipped

    folder = str(shipped()["ppo"])
    results, _ = compare.run_suite(["ppo", folder], ["tracking"], [0], progress=False)
    by_name = results["tracking"]
    assert by_name[folder][0].metrics == by_name["ppo"][0].metrics
