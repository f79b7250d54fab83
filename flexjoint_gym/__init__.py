"""flexjoint-gym: the single-link flexible-joint arm as a Gymnasium environment.

``import flexjoint_gym`` registers ``FlexibleJoint-v0``::

    import gymnasium as gym
    import flexjoint_gym  # noqa: F401

    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation")
    venv = gym.make_vec("FlexibleJoint-v0", num_envs=1024, vectorization_mode="vector_entry_point")
"""

from gymnasium.envs.registration import register, registry

from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.reward import RewardWeights
from flexjoint_gym.scenarios import (
    SCENARIOS,
    EffectRandomization,
    InitialState,
    ParamRandomization,
    Scenario,
    ScenarioName,
    get_scenario,
)

__all__ = [
    "EffectRandomization",
    "FlexibleJointParams",
    "InitialState",
    "ParamRandomization",
    "RewardWeights",
    "SCENARIOS",
    "Scenario",
    "ScenarioName",
    "get_scenario",
]
__version__ = "0.1.0"

ENV_ID = "FlexibleJoint-v0"

if ENV_ID not in registry:
    # No max_episode_steps: the time limit is the environment's own, in seconds, so that
    # changing dt keeps the duration of an episode rather than its number of steps.
    register(
        id=ENV_ID,
        entry_point="flexjoint_gym.env:FlexibleJointEnv",
        vector_entry_point="flexjoint_gym.vector_env:FlexibleJointVectorEnv",
    )
