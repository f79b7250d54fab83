"""The SB3 adapter equals stable-baselines3's DummyVecEnv over single environments."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from flexjoint_gym.env import FlexibleJointEnv  # noqa: E402
from flexjoint_gym.sb3 import SB3VecEnv  # noqa: E402
from flexjoint_gym.vector_env import FlexibleJointVectorEnv  # noqa: E402

KWARGS = dict(scenario="paper-regulation", episode_seconds=0.2, max_torque=2000.0, param_randomization={"k": 0.3})
#: with a real arm's effects drawn per episode too (reported as ``effects`` in the reset infos)
EFFECTS = dict(KWARGS, effect_randomization={"input_delay": [0, 2], "torque_lag": [0.0, 0.01]})


@pytest.mark.slow
@pytest.mark.parametrize("kwargs", [KWARGS, EFFECTS], ids=["params", "params-and-effects"])
def test_adapter_equals_dummy_vec_env(kwargs):
    n = 4
    ours = SB3VecEnv(n, **kwargs)
    ref = DummyVecEnv([lambda: FlexibleJointEnv(**kwargs) for _ in range(n)])
    ours.seed(7)
    ref.seed(7)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    for i in range(n):
        assert ours.reset_infos[i]["params"] == ref.reset_infos[i]["params"]
        assert ours.reset_infos[i].get("effects") == ref.reset_infos[i].get("effects")
    rng = np.random.default_rng(0)
    terminal_seen = 0
    for _ in range(80):
        actions = rng.uniform(-1.0, 2.0, size=(n, 1)).astype(np.float32)
        obs_a, rew_a, done_a, infos_a = ours.step(actions)
        obs_b, rew_b, done_b, infos_b = ref.step(actions)
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(rew_a, rew_b)
        np.testing.assert_array_equal(done_a, done_b)
        for ia, ib in zip(infos_a, infos_b, strict=False):
            assert set(ia) == set(ib)
            for key in ib:
                np.testing.assert_array_equal(ia[key], ib[key], err_msg=key)
            terminal_seen += "terminal_observation" in ib
        for ra, rb in zip(ours.reset_infos, ref.reset_infos, strict=False):
            assert ra.get("params") == rb.get("params")
            assert ra.get("effects") == rb.get("effects")
    assert terminal_seen >= n


def test_adapter_passes_sb3_vec_env_conventions():
    venv = SB3VecEnv(3)
    obs = venv.reset()
    assert obs.shape == (3, 9) and obs.dtype == np.float32
    assert venv.env_is_wrapped(object) == [False, False, False]
    assert venv.get_attr("dt") == [0.01] * 3
    obs, rewards, dones, infos = venv.step(np.zeros((3, 1), np.float32))
    assert rewards.shape == (3,) and dones.dtype == bool and len(infos) == 3
    assert all("TimeLimit.truncated" in info for info in infos)
    with pytest.raises(TypeError, match="SAME_STEP"):
        SB3VecEnv(2, autoreset_mode="NextStep")


@pytest.mark.slow
def test_ppo_learns_from_the_adapter_without_error():
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", SB3VecEnv(4, episode_seconds=0.5), n_steps=32, batch_size=64, n_epochs=1, seed=0)
    model.learn(256)
    action, _ = model.predict(np.zeros(9, np.float32), deterministic=True)
    assert action.shape == (1,) and np.all(np.abs(action) <= 1.0)


@pytest.mark.parametrize("autoreset", ["NextStep", "SameStep"])
def test_adapter_takes_a_vector_env(autoreset):
    import gymnasium as gym

    import flexjoint_gym  # noqa: F401

    made = gym.make_vec("FlexibleJoint-v0", num_envs=3, vectorization_mode="vector_entry_point", **KWARGS)
    if autoreset == "SameStep":
        made = FlexibleJointVectorEnv(3, autoreset_mode=autoreset, **KWARGS)
    ours, ref = SB3VecEnv(made), SB3VecEnv(3, **KWARGS)
    assert ours.num_envs == 3 and (ours.venv is made) == (autoreset == "SameStep")
    ours.seed(3)
    ref.seed(3)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(1)
    for _ in range(40):  # past the end of the 0.2 s episodes: the resets within the step agree
        actions = rng.uniform(-1.0, 1.0, size=(3, 1)).astype(np.float32)
        (obs_a, rew_a, done_a, infos_a), (obs_b, rew_b, done_b, infos_b) = ours.step(actions), ref.step(actions)
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(rew_a, rew_b)
        np.testing.assert_array_equal(done_a, done_b)
        assert ["terminal_observation" in i for i in infos_a] == ["terminal_observation" in i for i in infos_b]


def test_adapter_shows_the_call_for_anything_else():
    import gymnasium as gym

    sync = gym.make_vec("FlexibleJoint-v0", num_envs=2, vectorization_mode="sync")
    with pytest.raises(TypeError) as info:
        SB3VecEnv(sync)
    text = str(info.value)
    assert text.startswith("SB3VecEnv takes a number of copies or a FlexibleJointVectorEnv: ")
    assert "SB3VecEnv(num_envs=8, **env_kwargs)" in text and "SB3VecEnv(venv)" in text and "got SyncVectorEnv" in text
    with pytest.raises(TypeError, match=r"a vector env carries its own settings; give it alone, got it with \['dt'\]"):
        SB3VecEnv(FlexibleJointVectorEnv(2), dt=0.02)
