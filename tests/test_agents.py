"""The shipped agents load, act through predict, and reach their manifest's figures."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402

from baselines.rl.agents import SHIPPED_DIR, AgentPolicy, load_shipped, shipped  # noqa: E402
from baselines.rl.train import evaluate_agent  # noqa: E402

AGENTS = sorted(shipped())


def test_the_three_algorithms_are_shipped_small():
    assert set(AGENTS) <= {"ppo", "sac", "td3"} and AGENTS, AGENTS
    total = sum(p.stat().st_size for p in SHIPPED_DIR.rglob("*") if p.is_file())
    assert total < 1e7  # a few MB in all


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


class _ConstantModel:
    """A stand-in SB3 model whose action is always the same."""

    def __init__(self, value):
        self.value = value

    def predict(self, features, deterministic=True):
        return np.full((len(features), 1), self.value, np.float32), None


def test_agent_keeps_its_torques_in_newton_metres_under_a_tighter_limit():
    import gymnasium as gym

    import flexjoint_gym  # noqa: F401
    from flexjoint_gym.params import FlexibleJointParams

    obs = np.zeros(9, np.float32)
    for value, expected in ((0.3, 0.75), (0.6, 1.0)):  # 30 N·m of 40 N·m; 60 N·m clipped at 40
        agent = AgentPolicy(_ConstantModel(value), FlexibleJointParams(), dt=0.01, max_torque=100.0)
        agent.for_env(gym.make("FlexibleJoint-v0", max_torque=40.0, dt=0.02))
        assert agent.dt == 0.02
        action, state = agent.predict(obs)
        assert action[0] == pytest.approx(expected)
        assert state[1][0] == pytest.approx(min(value, 0.4))  # the applied action, in the agent's units
