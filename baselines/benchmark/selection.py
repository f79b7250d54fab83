"""Which shipped agents the default ``flexjoint compare`` runs: a rule over a validation report.

The default run shows every controller and a few agents a newcomer needs to see the story
(:data:`baselines.benchmark.compare.DEFAULT_AGENTS`). They are chosen on **validation seeds**,
from ``flexjoint compare --policies all --seeds 1700000:1700100``, by one rule:

* a recipe is *eligible* if at most :data:`~baselines.benchmark.statistics.MAX_FAILURE_RATE` of
  its episodes failed, over every condition;
* its *score* is its RMSE of e1 on ``tracking``, as the paired ratio to LQR (IQM);
* the best eligible recipe of each action design (a *family*: SMC residual, adaptive SMC
  residual, LQR–SMC blend residual, feedforward, direct; the direct one is the pure-RL recipe);
* then, for each algorithm not yet among them, its best eligible recipe.

The default run is the paper's plant, so its candidates are the recipes trained on it: a recipe
trained under a real arm's effects (a non-ideality of ``docs/model.md`` in its ``env_kwargs``, such
as ``ppo-blend-real-arm``'s ``effect_randomization``) is made for the ``real-arm`` conditions,
where ``flexjoint compare --policies all --conditions real-arm`` scores it, and is listed but not
chosen (:func:`trained_on_effects`).

:func:`candidates` reduces a report to what the rule reads (written to
``docs/results/default_set.json`` by ``python scripts/choose_default_set.py``); :func:`choose`
applies it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from baselines.benchmark.statistics import MAX_FAILURE_RATE
from flexjoint_gym.scenarios import get_scenario

__all__ = ["candidates", "choose", "trained_on_effects"]

#: The condition and the paired ratio that score a recipe.
SCORE_CONDITION, SCORE_REFERENCE, SCORE_KEY = "tracking", "lqr", "e1_rmse"


def trained_on_effects(manifest: Mapping[str, Any]) -> list[str]:
    """The non-idealities a run was trained under (its scenario with its block's ``env_kwargs``), sorted."""
    env_kwargs = manifest.get("hyperparams", {}).get("env_kwargs") or {}
    return sorted(get_scenario(manifest["scenario"]).with_overrides(**env_kwargs).nonidealities())


def candidates(summary: Mapping[str, Any], manifests: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per shipped recipe (``manifests``: name → a run's manifest): its algorithm, family (action
    design), failed and total episodes over every condition of ``summary``, its score, and the
    real arm's effects it was trained under (``effects``, empty for the paper's plant)."""
    out = {}
    for name, manifest in manifests.items():
        if name not in summary[SCORE_CONDITION]:
            continue
        failed = sum(per[name]["failed"] for per in summary.values() if name in per)
        episodes = sum(per[name]["episodes"] for per in summary.values() if name in per)
        ratio = summary[SCORE_CONDITION]["_paired"][name][SCORE_REFERENCE][SCORE_KEY]["iqm"]
        out[name] = {
            "algo": manifest["algo"],
            "family": manifest["action"]["design"],
            "failed": failed,
            "episodes": episodes,
            "score": ratio,
            "effects": trained_on_effects(manifest),
        }
    return out


def choose(cands: Mapping[str, Mapping[str, Any]]) -> tuple[str, ...]:
    """The default agents by the module's rule: the best eligible recipe of each family, then of
    each algorithm still missing; in the order families and algorithms first appear."""
    eligible = {
        n: c for n, c in cands.items() if c["failed"] <= MAX_FAILURE_RATE * c["episodes"] and not c.get("effects")
    }
    ranked = sorted(eligible, key=lambda n: (eligible[n]["score"], n))
    chosen: list[str] = []
    for family in dict.fromkeys(c["family"] for c in cands.values()):
        best = next((n for n in ranked if eligible[n]["family"] == family), None)
        if best is not None:
            chosen.append(best)
    for algo in dict.fromkeys(c["algo"] for c in cands.values()):
        if not any(eligible[n]["algo"] == algo for n in chosen):
            best = next((n for n in ranked if eligible[n]["algo"] == algo), None)
            if best is not None:
                chosen.append(best)
    return tuple(chosen)
