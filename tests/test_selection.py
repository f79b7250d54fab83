"""Tests of baselines.benchmark.selection: the default run's agents follow the rule, on the committed
validation figures (docs/results/default_set.json) and on hand-made candidates."""

from __future__ import annotations

import json
from pathlib import Path

from baselines.benchmark.compare import DEFAULT_AGENTS
from baselines.benchmark.selection import choose

ROOT = Path(__file__).resolve().parents[1]


def cand(algo, family, score, failed=0, episodes=1000):
    return {"algo": algo, "family": family, "score": score, "failed": failed, "episodes": episodes}


def test_the_default_agents_are_the_rule_applied_to_the_committed_validation_figures():
    record = json.loads((ROOT / "docs/results/default_set.json").read_text())
    assert int(str(record["seeds"]).split(":")[0]) >= 1_000_000  # validation seeds, never benchmark ones
    assert set(choose(record["candidates"])) == set(DEFAULT_AGENTS) == set(record["chosen"])


def test_the_best_of_each_family_within_the_failure_bar_then_of_each_missing_algorithm():
    cands = {
        "a-res": cand("a", "res", 0.8, failed=11),  # best score, but more than 1% failed
        "a-res2": cand("a", "res", 0.9),
        "b-res": cand("b", "res", 1.0),
        "a-direct": cand("a", "direct", 1.5),
        "b-direct": cand("b", "direct", 1.2, failed=10),  # exactly 1%: eligible
        "c-direct": cand("c", "direct", 3.0, failed=500),  # never eligible: its algorithm stays out
    }
    assert choose(cands) == ("a-res2", "b-direct")
    cands["b-direct"]["failed"] = 11
    assert choose(cands) == ("a-res2", "a-direct", "b-res")


def test_a_recipe_trained_under_a_real_arms_effects_is_listed_but_not_chosen():
    """The default run is the paper's plant: a recipe trained under the effects is scored on the
    real-arm conditions, whatever its score here; its family falls back on the best other recipe."""
    cands = {
        "a-res": cand("a", "res", 0.9),
        "a-real-arm": {**cand("a", "res", 0.7), "effects": ["effect_randomization"]},
        "b-real-arm": {**cand("b", "direct", 0.5), "effects": ["input_delay"]},
    }
    assert choose(cands) == ("a-res",)
    record = json.loads((ROOT / "docs/results/default_set.json").read_text())
    from baselines.benchmark.selection import trained_on_effects
    from baselines.inference.agents import read_manifest, shipped, shipped_runs

    for name, folder in shipped().items():
        effects = trained_on_effects(read_manifest(shipped_runs(folder)[0]))
        assert (name in DEFAULT_AGENTS) <= (not effects), name
        if name in record["candidates"]:
            assert record["candidates"][name]["effects"] == effects, name
    assert record["candidates"]["ppo-blend-real-arm"]["effects"]
