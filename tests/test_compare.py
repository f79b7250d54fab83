"""Tests of baselines.benchmark.compare: policies and runs, the suite, its report and its files.

The statistics are tested in test_statistics.py, the evaluation in test_evaluation.py and the
batched episodes in test_batch.py. Here: the report of hand-made episodes (tests/_episodes.py),
the suite against the one evaluation, and the command's checks and files.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil

import pytest
from _episodes import hand_results

import flexjoint_gym  # noqa: F401 - registers FlexibleJoint-v0
from baselines.benchmark import compare
from baselines.benchmark.evaluation import evaluate
from baselines.benchmark.statistics import summarize
from baselines.controllers.smc import SlidingModeController
from baselines.rl.agents import shipped, shipped_runs


def hand_summary():
    return summarize(hand_results(), compare.METRIC_KEYS, references=("c",))


def test_the_report_counts_runs_and_failures_and_pairs_the_verdicts():
    md = compare.markdown(hand_summary())
    assert "### c1 — lowest RMSE e1: **b**, ahead of c (paired ratio 0.1 [0.1, 0.1])\n" in md
    assert "### c2 — lowest RMSE e1: **b**, not separated from c (paired ratio " in md
    header = "| policy | runs | episodes | diverged | lost track | RMSE e1 [rad] | steady RMSE e1, t ≥ 5 s [rad] |"
    assert header in md
    lines = md.splitlines()
    assert next(x for x in lines if x.startswith("| a |")).startswith("| a | 1 | 6 | 1 | 1 | 0.25 [0.1, 0.4] |")
    assert "| b | 0.1 [0.1, 0.1] (better) |" in md  # b / c on the same seeds
    assert "more than 1% failed episodes cannot win" in md


def test_write_outputs_renames_a_complete_folder_into_place(tmp_path):
    out = tmp_path / "report"
    results, summary = hand_results(), hand_summary()
    compare.write_outputs(out, results, summary, {}, {"command": "flexjoint compare"}, plots=False)
    assert sorted(p.name for p in out.iterdir()) == ["episodes.csv", "run.json", "summary.json", "summary.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]  # no temporary folder left beside
    with open(out / "episodes.csv", newline="") as f:
        back = list(csv.DictReader(f))
    assert len(back) == 26 and list(back[0])[:5] == ["policy", "run", "condition", "seed", "duration"]
    assert [(r["diverged"], r["lost_track"]) for r in back[4:6]] == [("True", "False"), ("False", "True")]

    def no_nan(token):
        raise AssertionError(f"summary.json holds {token}")

    data = json.loads((out / "summary.json").read_text(), parse_constant=no_nan)
    assert data["c1"]["a"]["e1_rmse"]["iqm"] == pytest.approx(0.25) and data["c1"]["a"]["lost_track"] == 1
    assert data["c1"]["_winner"]["policy"] == "b"
    assert (out / "summary.md").read_text() == compare.markdown(summary)
    # a second report replaces the first whole
    compare.write_outputs(out, results, summary, {}, {"command": "again"}, plots=False)
    assert json.loads((out / "run.json").read_text()) == {"command": "again"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_the_suite_is_the_one_evaluation_and_a_deterministic_condition_runs_once():
    specs = compare.resolve_policies(["smc-paper"])
    results, overlays = compare.run_suite(specs, ["paper-regulation"], [0, 1, 2], progress=False)
    (runs,) = results["paper-regulation"].values()
    assert len(runs) == 1 and runs[0].seeds == [0]  # deterministic: one episode, whatever the seeds
    direct = evaluate(SlidingModeController.for_env, "paper-regulation", [0])
    assert overlays == {} and runs[0][0].metrics == direct[0].metrics
    m = runs[0][0].metrics  # golden values: the paper's SMC on its regulation at 10 ms
    assert (m.e1_rmse, m.e1_rmse_after, m.steady_amplitude) == pytest.approx(
        (0.08987652200317656, 0.004540053982276341, 0.006307469367011751), rel=1e-9
    )


def test_run_suite_orders_conditions_and_policies_and_keeps_the_tracking_overlay():
    specs = compare.resolve_policies(["smc-tuned", "lqr"])
    results, overlays = compare.run_suite(specs, ["tracking", "dt-20ms"], [3, 4], progress=False)
    assert list(results) == ["tracking", "dt-20ms"] and all(list(r) == ["smc-tuned", "lqr"] for r in results.values())
    assert all(runs[0].seeds == [3, 4] for r in results.values() for runs in r.values())
    assert sorted(overlays) == ["lqr", "smc-tuned"] and all(tr.n_steps == 1000 for tr in overlays.values())
    assert results["dt-20ms"]["lqr"][0][0].metrics.n_steps == 500


def test_policies_are_resolved_and_checked_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match="unknown policy 'nope'"):
        compare.resolve_policies(["nope"])
    with pytest.raises(ValueError, match=r"names \['lqr'\] more than once"):
        compare.resolve_policies(["lqr", "smc-tuned", "lqr"])
    with pytest.raises(ValueError, match="matches no run folder"):
        compare.resolve_policies([f"mine={tmp_path}/*"])
    with pytest.raises(ValueError, match="needs a new name"):
        compare.resolve_policies([f"lqr={tmp_path}/*"])


def test_a_recipe_is_all_its_run_folders(tmp_path):
    ppo = shipped_runs(shipped()["ppo"])[0]
    for seed in (0, 1):
        shutil.copytree(ppo, tmp_path / "ppo" / f"seed_{seed}")
    (spec,) = compare.resolve_policies([f"mine={tmp_path}/ppo/*"])
    assert spec.name == "mine" and len(spec.builders) == 2
    (folder_spec,) = compare.resolve_policies([str(tmp_path / "ppo")])  # a folder of run folders
    assert len(folder_spec.builders) == 2
    results, _ = compare.run_suite([spec], ["tracking"], [0], progress=False)
    a, b = results["tracking"]["mine"]
    assert a[0].metrics == b[0].metrics  # the same agent twice: the same episode


def _args(tmp_path, *argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    compare.add_arguments(parser)
    return parser.parse_args(["--out", str(tmp_path / "out"), "--no-plots", "--no-progress", *argv])


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--policies", "nope"], "unknown policy 'nope'"),
        (["--policies", "lqr", "--conditions", "mars"], r"unknown conditions \['mars'\]"),
        (["--policies", "lqr", "--seeds", "5:5"], "--seeds must be"),
        (["--policies", "lqr", "--seeds", "x"], "--seeds must be"),
    ],
)
def test_main_refuses_bad_input_before_writing(tmp_path, argv, match):
    with pytest.raises(ValueError, match=match):
        compare.main(_args(tmp_path, *argv))
    assert not any(tmp_path.iterdir())


def test_main_refuses_an_out_that_is_not_a_report(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "thesis.tex").write_text("x")
    with pytest.raises(ValueError, match="not a compare report"):
        compare.main(_args(tmp_path, "--policies", "lqr"))
    assert (tmp_path / "out" / "thesis.tex").read_text() == "x"


def test_main_writes_the_report_and_its_provenance(tmp_path, capsys):
    args = _args(tmp_path, "--policies", "lqr", "--conditions", "paper-regulation", "tracking", "--seeds", "7,9")
    assert compare.main(args, ["compare", "--seeds", "7,9"]) == 0
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["episodes.csv", "run.json", "summary.json", "summary.md"]
    run = json.loads((out / "run.json").read_text())
    assert run["command"] == "flexjoint compare --seeds 7,9" and run["seeds"] == [7, 9]
    assert set(run["versions"]) >= {"numpy", "gymnasium"} and run["wall_seconds"] >= 0
    printed = capsys.readouterr().out
    assert "| lqr | 1 | 1 | 0 | 0 |" in printed and "| lqr | 1 | 2 | 0 | 0 |" in printed


def test_available_policies_lists_only_shipped_agents():
    names = compare.available_policies()
    assert names[:6] == ["smc-paper", "smc-tuned", "smc-adaptive", "lqr", "feedback-lin", "lqr-smc-blend"]
    assert names[6:] == sorted(shipped()) and {"ppo", "sac", "td3"} <= set(names)
