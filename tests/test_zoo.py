"""The hyperparameter files: every algorithm has a recipe on every action design, each file builds
its model and env in ``flexjoint train``, and runs unchanged in rl-zoo3 (slow: a short training
run per file)."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from baselines.rl.hyperparams import FEATURE_WRAPPER, HYPERPARAMS_DIR, HyperParams, load_hyperparams

FILES = sorted(HYPERPARAMS_DIR.glob("*.yml"))
ALGOS = ("ppo", "sac", "td3")
DESIGNS = ("direct", "feedforward", "smc_residual")
#: The design of each algorithm's default file, <algo>.yml (the shipped agent of that name): it
#: is that design's recipe, and no <algo>_<design>.yml repeats it.
DEFAULT_DESIGN = {"ppo": "feedforward", "sac": "direct", "td3": "direct"}


def recipe(algo: str, design: str) -> str:
    return f"{algo}.yml" if DEFAULT_DESIGN[algo] == design else f"{algo}_{design}.yml"


def test_every_algorithm_has_a_recipe_on_every_design():
    names = {f.name for f in FILES}
    missing = [recipe(a, d) for a in ALGOS for d in DESIGNS if recipe(a, d) not in names]
    assert not missing
    repeated = [f"{a}_{d}.yml" for a, d in DEFAULT_DESIGN.items() if f"{a}_{d}.yml" in names]
    assert not repeated, f"{repeated} repeat the default files {list(DEFAULT_DESIGN)}"
    for algo in ALGOS:
        for design in DESIGNS:
            hp = HyperParams.parse(load_hyperparams(algo, HYPERPARAMS_DIR / recipe(algo, design)))
            assert hp.action_map.design.value == design.replace("_", "-")
    robust = HyperParams.parse(load_hyperparams("ppo", HYPERPARAMS_DIR / "ppo_smc_residual_robust.yml"))
    # it trains on mismatched plants (the parameters the benchmark's mismatch conditions draw)
    # and selects on a mismatch condition as well as on nominal tracking
    from baselines.benchmark.conditions import MISMATCHED

    assert set(robust.env_kwargs["param_randomization"]) == set(MISMATCHED)
    assert all(0 < v < 1 for v in robust.env_kwargs["param_randomization"].values())
    assert set(robust.selection.condition) == {"tracking", "mismatch-40%"}
    # its twin trains at every control period of the benchmark's conditions, and differs in nothing else
    from baselines.benchmark.conditions import CONDITIONS

    twin = HyperParams.parse(load_hyperparams("ppo", HYPERPARAMS_DIR / "ppo_smc_residual_robust_dt.yml"))
    periods = set()
    for condition in CONDITIONS.values():
        env = condition.make_env(nominal=True)
        periods.add(env.unwrapped.dt)
        env.close()
    assert set(twin.control_periods) == periods == {0.01, 0.02}
    assert twin.raw["env_wrapper"][1:] == robust.raw["env_wrapper"]
    assert {k: v for k, v in twin.raw.items() if k != "env_wrapper"} == {
        k: v for k, v in robust.raw.items() if k != "env_wrapper"
    }


ADAPTIVE_TWINS = [(algo, f"{algo}_adaptive_smc_residual", f"{algo}_smc_residual") for algo in ALGOS] + [
    ("ppo", "ppo_adaptive_smc_residual_robust", "ppo_smc_residual_robust")
]
# The settings an adaptive recipe sets apart from its twin: the off-policy ones take one gradient
# step per env-step call, which halves their cost (their files give the validation figures).
ADAPTIVE_OWN_SETTINGS = {
    "sac_adaptive_smc_residual": {"gradient_steps": 1},
    "td3_adaptive_smc_residual": {"gradient_steps": 1},
}


@pytest.mark.parametrize(("algo", "file", "twin_file"), ADAPTIVE_TWINS, ids=[t[1] for t in ADAPTIVE_TWINS])
def test_each_adaptive_residual_recipe_is_its_smc_residual_twin_on_the_identified_model(algo, file, twin_file):
    """Each ..._adaptive_smc_residual...yml differs from its smc_residual twin in the model: the
    design, adaptive-smc-residual, features on the identified model, and in no setting but the
    ones ADAPTIVE_OWN_SETTINGS names."""
    adaptive = HyperParams.parse(load_hyperparams(algo, HYPERPARAMS_DIR / f"{file}.yml"))
    twin = HyperParams.parse(load_hyperparams(algo, HYPERPARAMS_DIR / f"{twin_file}.yml"))
    assert adaptive.action_map.design.value == "adaptive-smc-residual"
    assert twin.action_map.design.value == "smc-residual"
    assert adaptive.action_map.to_config() == {**twin.action_map.to_config(), "design": "adaptive-smc-residual"}
    own = ADAPTIVE_OWN_SETTINGS.get(file, {})
    assert all(twin.raw[key] != value for key, value in own.items())
    assert {k: v for k, v in adaptive.raw.items() if k != "env_wrapper"} == {
        **{k: v for k, v in twin.raw.items() if k != "env_wrapper"},
        **own,
    }
    assert adaptive.feature_set == dataclasses.replace(twin.feature_set, identified=True)


@pytest.mark.parametrize("conf", FILES, ids=[f.stem for f in FILES])
def test_every_file_builds_its_model_and_a_zero_actor_starts_at_zero(conf):
    """flexjoint train understands every key (the model and its env build); a file naming a
    ZeroActor policy starts with an actor that commands 0, i.e. the design's zero action."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("stable_baselines3")
    import numpy as np

    from baselines.rl.agents import Algo
    from baselines.rl.inference import export_actor
    from baselines.rl.model import build_model
    from baselines.rl.vec_env import make_training_env

    torch.set_num_threads(1)
    algo = Algo(conf.stem.split("_")[0])
    hp = HyperParams.parse(load_hyperparams(algo, conf))
    venv = make_training_env(hp, "tracking", 0)
    try:
        model = build_model(algo, hp, venv, seed=0)
    finally:
        venv.close()
    assert model.n_envs == hp.n_envs and model.observation_space.shape == (12,)
    f = np.random.default_rng(0).uniform(-3, 3, (16, 12)).astype(np.float32)
    starts_at_zero = not np.any(export_actor(model)(f))
    assert starts_at_zero == ("ZeroActor" in hp.policy)


def zoo(tmp_path: Path, algo: str, conf: Path, steps: int) -> subprocess.CompletedProcess:
    pytest.importorskip("rl_zoo3")
    argv = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", "FlexibleJoint-v0"]
    argv += ["--gym-packages", "flexjoint_gym", "-conf", str(conf), "-n", str(steps), "--seed", "0"]
    argv += ["-f", str(tmp_path / "logs"), "--eval-freq", "-1", "--device", "cpu"]
    env = {"HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    return subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)


@pytest.mark.slow
@pytest.mark.parametrize("conf", FILES, ids=[f.stem for f in FILES])
def test_zoo_trains_on_every_hyperparameter_file(tmp_path, conf):
    algo = conf.stem.split("_")[0]
    done = zoo(tmp_path, algo, conf, 2000)
    assert done.returncode == 0, done.stderr[-3000:]
    assert list((tmp_path / "logs" / algo).glob("FlexibleJoint-v0_1/FlexibleJoint-v0.zip"))


@pytest.mark.slow
def test_select_best_runs_in_the_zoo(tmp_path):
    """The SelectBest callback, named in the file, evaluates during a zoo run and leaves the
    selected parameters in the model the zoo saves; its StopAt ends the zoo's run too."""
    text = (HYPERPARAMS_DIR / "ppo.yml").read_text()
    changes = (
        (r"every: 50000, episodes: \d+", "every: 256, episodes: 1"),
        ("n_envs: 16", "n_envs: 2"),
        (r"StopAt: \{timesteps: \d+\}", "StopAt: {timesteps: 1000}"),
    )
    for old, new in changes:
        assert re.search(old, text)
        text = re.sub(old, new, text)
    text = text.replace("n_steps: 256", "n_steps: 128").replace("batch_size: 512", "batch_size: 128")
    conf = tmp_path / "small.yml"
    conf.write_text(text)
    done = zoo(tmp_path, "ppo", conf, 2048)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "select_best/" in done.stdout  # the logger groups select_best/value and select_best/failed
    from stable_baselines3 import PPO

    (saved,) = (tmp_path / "logs" / "ppo").glob("FlexibleJoint-v0_1/FlexibleJoint-v0.zip")
    # rollouts of 128 steps x 2 copies: the first to start at or after 1000 starts at 1024
    assert PPO.load(saved, device="cpu").num_timesteps == 1024 + 2


def test_the_limits_recipe_is_the_adaptive_robust_one_under_a_randomized_torque_limit():
    """ppo_adaptive_smc_residual_robust_limits.yml adds torque_limits to its FeatureWrapper, and
    nothing else; the parser carries them to the run, and refuses bad ones by name."""
    from baselines.rl.features import TorqueLimits

    limits = HyperParams.parse(load_hyperparams("ppo", HYPERPARAMS_DIR / "ppo_adaptive_smc_residual_robust_limits.yml"))
    robust = HyperParams.parse(load_hyperparams("ppo", HYPERPARAMS_DIR / "ppo_adaptive_smc_residual_robust.yml"))
    assert limits.torque_limits == TorqueLimits(share=0.5, low=30.0, high=60.0) and robust.torque_limits is None
    wrapper = limits.raw["env_wrapper"][0][FEATURE_WRAPPER]
    assert {k: v for k, v in wrapper.items() if k != "torque_limits"} == robust.raw["env_wrapper"][0][FEATURE_WRAPPER]
    assert {k: v for k, v in limits.raw.items() if k != "env_wrapper"} == {
        k: v for k, v in robust.raw.items() if k != "env_wrapper"
    }
    bad = json.loads(json.dumps(limits.raw))
    bad["env_wrapper"][0][FEATURE_WRAPPER]["torque_limits"]["share"] = 2.0
    with pytest.raises(ValueError, match="TorqueLimits.share"):
        HyperParams.parse(bad)
