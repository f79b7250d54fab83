"""Tests of baselines.benchmark.conditions: the benchmark's conditions and their envs."""

from __future__ import annotations

import pytest

from baselines.benchmark.conditions import CONDITIONS, MISMATCHED, Condition, get_condition
from flexjoint_gym.scenarios import paper_tracking


def test_the_conditions():
    assert list(CONDITIONS)[:4] == ["tracking", "paper-regulation", "paper-tracking-0.5hz", "paper-tracking-1hz"]
    assert [c.name for c in CONDITIONS.values() if c.robustness] == [
        "mismatch-20%",
        "mismatch-40%",
        "disturbance-x2",
        "noise",
        "dt-20ms",
        "torque-40Nm",
    ]
    assert all(name == c.name for name, c in CONDITIONS.items())


def test_mismatch_keeps_the_nominal_model_for_the_policies():
    cond = CONDITIONS["mismatch-20%"]
    nominal, plant = cond.make_env(nominal=True), cond.make_env()
    _, info_nominal = nominal.reset(seed=0)
    _, info_plant = plant.reset(seed=0)
    assert info_nominal.get("params", {}) == {}
    assert set(info_plant["params"]) == set(MISMATCHED)
    for name in MISMATCHED:
        assert 0.8 <= info_plant["params"][name] / getattr(nominal.unwrapped.params, name) <= 1.2, name
    assert CONDITIONS["dt-20ms"].make_env().unwrapped.dt == 0.02
    assert CONDITIONS["torque-40Nm"].make_env().unwrapped.max_torque == 40.0


def test_get_condition_by_name_scenario_or_object():
    assert get_condition("noise") is CONDITIONS["noise"]
    cond = Condition("mine", "paper-regulation")
    assert get_condition(cond) is cond
    assert get_condition("paper-tracking-5hz") == Condition("paper-tracking-5hz", "paper-tracking-5hz")  # a scenario
    sc = paper_tracking(5.0, 0.5)
    assert get_condition(sc) == Condition(sc.name, sc)
    assert get_condition(sc).make_env().unwrapped.scenario.reference == sc.reference
    with pytest.raises(ValueError, match="unknown condition 'mars': not one of .* nor a scenario name"):
        get_condition("mars")


def test_with_env_adds_or_replaces_env_keywords():
    fine = get_condition("paper-regulation").with_env(dt=0.001)
    assert fine.name == "paper-regulation, dt=0.001" and fine.env_kwargs == (("dt", 0.001),)
    assert fine.make_env().unwrapped.dt == 0.001
    coarse = CONDITIONS["dt-20ms"].with_env("slow", dt=0.03, episode_seconds=3.0)
    assert coarse.name == "slow" and dict(coarse.env_kwargs) == {"dt": 0.03, "episode_seconds": 3.0}
    assert coarse.robustness and CONDITIONS["dt-20ms"].env_kwargs == (("dt", 0.02),)  # unchanged
