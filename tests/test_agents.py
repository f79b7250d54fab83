"""The shipped agents load, act through predict, and reach their manifest's figures."""

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402

from baselines.rl.agents import SHIPPED_DIR, AgentPolicy, load_shipped, shipped  # noqa: E402
from baselines.rl.train import evaluation_record  # noqa: E402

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
    got = evaluation_record(policy, manifest["scenario"], len(expected["seeds"]), first_seed=expected["seeds"][0])
    assert got == expected  # the same episodes, through the one evaluation: the same figures, exactly
    action, state = policy.predict(np.zeros(9, np.float32))
    assert action.shape == (1,) and np.all(np.abs(action) <= 1.0) and state is not None


# Golden actions of the shipped agents on fixed observations (two steps: the second with the
# memory of the first, two copies starting a new episode): pinned bit for bit, so that any
# change to the features, the action map or the loading is caught.
_RNG = np.random.default_rng(2024)
_SCALE = np.array([0.05, 0.2, 0.05, 0.2, 0.3, 0.5, 2.0, 10.0, 50.0])
PIN_OBS = (_RNG.normal(0, 1, (6, 9)) * _SCALE, _RNG.normal(0, 1, (6, 9)) * _SCALE)
PIN_STARTS = np.array([False, True, False, False, True, False])
PINNED = {
    "ppo": (
        [
            -0.19471822679042816,
            0.2739274799823761,
            -0.2447757124900818,
            0.2879730761051178,
            -0.3051548898220062,
            0.20724089443683624,
        ],
        [
            0.18889041244983673,
            0.22932790219783783,
            0.20366685092449188,
            0.2147352397441864,
            -0.21795912086963654,
            0.014839613810181618,
        ],
        [1.0, 1.0, 1.0, 1.0, -1.0, 0.252287358045578],
    ),
    "sac": (
        [
            -0.9963358640670776,
            0.858718752861023,
            -0.6779230833053589,
            0.6708917617797852,
            -0.8358145356178284,
            0.8957242965698242,
        ],
        [
            0.5794005393981934,
            0.19734764099121094,
            0.8149832487106323,
            0.8890362977981567,
            -0.99689781665802,
            -0.13858509063720703,
        ],
        [
            0.5794005393981934,
            0.19734764099121094,
            0.8149832487106323,
            0.8890362977981567,
            -0.99689781665802,
            -0.13858509063720703,
        ],
    ),
    "td3": (
        [-1.0, 0.9994772672653198, -0.9987882375717163, 0.8181420564651489, -0.9999760985374451, 0.9155585765838623],
        [
            0.6302318572998047,
            0.9982490539550781,
            0.8382117748260498,
            0.9995861053466797,
            -0.9999916553497314,
            -0.1974043846130371,
        ],
        [
            0.6302318572998047,
            0.9982490539550781,
            0.8382117748260498,
            0.9995861053466797,
            -0.9999916553497314,
            -0.1974043846130371,
        ],
    ),
}


@pytest.mark.parametrize("name", sorted(PINNED))
def test_shipped_agent_acts_exactly_as_pinned(name):
    torch.set_num_threads(1)
    policy = load_shipped(name)
    first, state = policy.predict(PIN_OBS[0])
    second, (integral, applied) = policy.predict(PIN_OBS[1], state=state, episode_start=PIN_STARTS)
    want_first, want_second, want_applied = PINNED[name]
    assert first.dtype == np.float32 and first.shape == (6, 1)
    np.testing.assert_array_equal(first[:, 0], np.float32(want_first))
    np.testing.assert_array_equal(second[:, 0], np.float32(want_second))
    np.testing.assert_array_equal(applied, want_applied)
    assert np.all(integral[PIN_STARTS] == 0.0) and np.all(integral[~PIN_STARTS] != 0.0)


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
