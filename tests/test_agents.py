"""The shipped agents load, act through predict, and reach their manifest's figures."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402

from baselines.agents import SHIPPED_DIR, AgentPolicy, load_shipped, shipped  # noqa: E402
from baselines.train import evaluate_agent  # noqa: E402

AGENTS = sorted(shipped())


def test_the_three_algorithms_are_shipped_small():
    assert set(AGENTS) <= {"ppo", "sac", "td3"} and AGENTS, AGENTS
    total = sum(p.stat().st_size for p in SHIPPED_DIR.rglob("*") if p.is_file())
    assert total < 8e6  # a few MB in all


@pytest.mark.parametrize("name", AGENTS)
def test_manifest_records_how_the_agent_was_made(name):
    manifest = json.loads((SHIPPED_DIR / name / "manifest.json").read_text())
    for key in ("algo", "seed", "timesteps", "command", "wall_seconds", "env_steps_per_second", "evaluation"):
        assert key in manifest, key
    assert manifest["command"].startswith("flexjoint train --algo " + manifest["algo"])
    assert manifest["timesteps"] > 0 and manifest["wall_seconds"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", AGENTS)
def test_shipped_agent_reaches_its_manifest_figures(name):
    torch.set_num_threads(1)
    manifest = json.loads((SHIPPED_DIR / name / "manifest.json").read_text())
    policy = load_shipped(name)
    assert isinstance(policy, AgentPolicy)
    expected = manifest["evaluation"]
    got = evaluate_agent(policy, manifest["scenario"], len(expected["seeds"]), first_seed=expected["seeds"][0])
    for key in ("e1_rmse", "e1_rmse_after", "torque_rms", "torque_tv_rate"):
        assert got[key] == pytest.approx(expected[key], rel=1e-3), key
    action, state = policy.predict(np.zeros(9, np.float32))
    assert action.shape == (1,) and np.all(np.abs(action) <= 1.0) and state is not None


def test_unknown_shipped_agent_raises():
    with pytest.raises(ValueError, match="shipped agents are"):
        load_shipped("dqn")
