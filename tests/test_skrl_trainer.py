"""Tests of baselines.training.skrl_trainer: skrl's PPO behind flexjoint train.

The env and the actor export are checked without training; the tiny runs (2 copies, 1-second
episodes, a few rollouts) are marked slow.
"""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

pytest.importorskip("skrl")
pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")
yaml = pytest.importorskip("yaml")

import baselines.training.train as tr  # noqa: E402
from baselines import cli  # noqa: E402
from baselines.inference.actor import NumpyActor  # noqa: E402
from baselines.inference.agents import AgentPolicy  # noqa: E402
from baselines.training.hyperparams import FEATURE_WRAPPER, SELECT_BEST, HyperParams, RunError, Trainer  # noqa: E402
from baselines.training.skrl_trainer import SkrlRun, SkrlVecEnv, export_actor  # noqa: E402
from baselines.training.vec_env import make_training_env  # noqa: E402
from flexjoint_gym import ENV_ID  # noqa: E402

N_ENVS, ROLLOUTS = 2, 32
ROLLOUT = N_ENVS * ROLLOUTS
ACTION = {"design": "smc-residual", "residual_torque": 60.0, "expo": 0.95, "change_weight": 3.0, "size_weight": 20.0}
TINY = {
    "trainer": "skrl",
    "n_envs": N_ENVS,
    "rollouts": ROLLOUTS,
    "learning_epochs": 2,
    "mini_batches": 2,
    "discount_factor": 0.99,
    "learning_rate": 1.0e-3,
    "value_preprocessor": "RunningStandardScaler",
    "policy_kwargs": {"net_arch": {"pi": [8], "vf": [8]}, "log_std_init": -1.0},
    "env_kwargs": {"episode_seconds": 0.3},  # episode ends (and time-limit bootstraps) within a short run
    "env_wrapper": [{FEATURE_WRAPPER: {"action": ACTION, "features": {"integral": True}}}],
}


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


def tiny_yaml(folder, **changes):
    path = folder / "tiny_skrl.yml"
    path.write_text(yaml.safe_dump({ENV_ID: {**TINY, **changes}}))
    return path


def block(**changes) -> HyperParams:
    return HyperParams.parse({**TINY, **changes})


def test_each_skrl_recipe_is_checked_and_documented():
    """The recipes of ``baselines/hyperparams/skrl/``: a block the skrl trainer takes, with the
    zoo's short header naming its section in docs/recipes/."""
    import re

    from baselines.provenance import ROOT
    from baselines.training.hyperparams import HYPERPARAMS_DIR, load_hyperparams
    from baselines.training.skrl_trainer import check_block

    files = sorted((HYPERPARAMS_DIR / "skrl").glob("*.yml"))
    assert files
    for conf in files:
        hp = HyperParams.parse(load_hyperparams("ppo", conf))
        assert hp.trainer is Trainer.SKRL
        check_block(hp)
        page = re.search(r"docs/recipes/([\w-]+\.md)#([\w-]+)", conf.read_text())
        assert page and page[2] == conf.stem, conf.name
        assert f"## `{conf.stem}`" in (ROOT / "docs" / "recipes" / page[1]).read_text()


def test_the_trainer_key_is_an_enum_and_a_typo_raises():
    assert block().trainer is Trainer.SKRL
    assert HyperParams.parse({k: v for k, v in TINY.items() if k != "trainer"}).trainer is Trainer.SB3
    with pytest.raises(RunError, match="'sb3', 'skrl'"):
        block(trainer="skrll")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"algo": "sac"}, "the skrl trainer runs PPO"),
        ({"changes": {"n_stpes": 64}}, "unknown: \\['n_stpes'\\]"),
        ({"changes": {"normalize": True}}, "no VecNormalize"),
        ({"changes": {"time_limit_bootstrap": True}}, "unknown: \\['time_limit_bootstrap'\\]"),
        ({"changes": {"policy_kwargs": {"net_arch": [8]}}}, "net_arch of the skrl trainer"),
        ({"changes": {"callback": [{SELECT_BEST: {"every": 64, "limits": {"torque_rms": 1.1}}}]}}, "limits"),
    ],
)
def test_bad_skrl_requests_raise_before_writing_anything(tmp_path, kwargs, message):
    changes = kwargs.pop("changes", {})
    with pytest.raises(RunError, match=message):
        tr.train(kwargs.get("algo", "ppo"), out=tmp_path / "run", hyperparams=tiny_yaml(tmp_path, **changes))
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("backend", ["numpy", "torch"])
def test_the_env_is_the_sb3_pipelines_features_and_actions(backend):
    """Same seeds, same actions: the skrl env's features and penalized rewards are those of the SB3
    training env (the native vector env and one FeatureTracker each), episode ends included; on the
    torch backend (``backend: torch``) to the float32 rounding of the observations."""
    torch_env = {"backend": "torch", "env_kwargs": {**TINY["env_kwargs"], "compile": False}}
    hp = block(**(torch_env if backend == "torch" else {}))
    tol = 0.0 if backend == "numpy" else 1e-5
    skrl_env = SkrlVecEnv(hp, "paper-regulation", seed=3)
    sb3_env = make_training_env(HyperParams.parse({**TINY, "trainer": "sb3"}), "paper-regulation", 3)
    try:
        f, _ = skrl_env.reset()
        g = sb3_env.reset()
        np.testing.assert_allclose(f.numpy(), g, rtol=0, atol=tol)
        actions = np.random.default_rng(0).uniform(-0.3, 0.3, (40, N_ENVS, 1)).astype(np.float32)
        ended = 0
        for a in actions:
            f, r, terminated, truncated, _ = skrl_env.step(torch.from_numpy(a))
            g, rg, dones, _ = sb3_env.step(a)
            np.testing.assert_allclose(f.numpy(), g, rtol=0, atol=tol)
            np.testing.assert_array_equal(terminated.numpy()[:, 0], dones)
            np.testing.assert_allclose(r.numpy()[:, 0], rg, rtol=1e-6)
            ended += int(dones.sum())
        assert ended == N_ENVS  # 0.3-s episodes at 10 ms: one end per copy in 40 steps
    finally:
        skrl_env.close()
        sb3_env.close()


@pytest.mark.slow  # the first agent built in a process imports torch._dynamo (about 4 s)
def test_the_numpy_actor_is_the_torch_actors_mean():
    run = SkrlRun(block(), "paper-regulation", seed=0)
    try:
        with torch.no_grad():
            for p in run.agent.policy.net.parameters():
                p.normal_(0.0, 0.5)
        f = np.random.default_rng(1).uniform(-3, 3, (64, 12)).astype(np.float32)
        with torch.no_grad():
            _, out = run.agent.policy.act({"observations": torch.from_numpy(f)}, role="policy")
        mean = torch.clamp(out["mean_actions"], -1.0, 1.0).numpy()
        np.testing.assert_allclose(export_actor(run.agent.policy)(f), mean, atol=1e-6)
    finally:
        run.close()


@pytest.mark.slow
def test_a_zero_actor_starts_as_the_tuned_smc():
    run = SkrlRun(block(policy_kwargs={"net_arch": {"pi": [], "vf": [8]}, "zero_actor": True}), "tracking", 0)
    try:
        f = np.random.default_rng(2).uniform(-3, 3, (16, 12)).astype(np.float32)
        assert not np.any(run.actor()(f))
    finally:
        run.close()


@pytest.mark.slow
def test_a_tiny_skrl_run_ships_what_the_inference_loader_loads(tmp_path):
    select = [{SELECT_BEST: {"every": 2 * ROLLOUT, "episodes": 2, "metric": "e1_rmse_geomean"}}]
    manifest = tr.train(
        "ppo",
        scenario="paper-regulation",
        timesteps=6 * ROLLOUT,
        out=tmp_path / "run",
        hyperparams=tiny_yaml(tmp_path, callback=select),
        progress_bar=False,
        evaluate_seeds=2,
    )
    run = tmp_path / "run"
    assert manifest["timesteps"] == 6 * ROLLOUT and manifest["trainer"]["name"] == "skrl"
    assert [h[0] for h in manifest["selection"]["history"]] == [0, 2 * ROLLOUT, 4 * ROLLOUT, 6 * ROLLOUT]
    assert manifest["evaluation"]["seed_set"] == "validation"
    agent = AgentPolicy.load(run)
    assert isinstance(agent.model, NumpyActor) and agent.action_map.design.value == "smc-residual"
    # the shipped actor is the selected checkpoint's, and equals the torch actor it was exported from
    best = manifest["selection"]["best"]["step"]
    assert (run / "best/policy.npz").read_bytes() == (run / "policy.npz").read_bytes()
    final = SkrlRun(HyperParams.parse(manifest["hyperparams"]), "paper-regulation", 0)
    try:
        final.load(run / "checkpoint/agent.pt", manifest["timesteps"])
        f = np.random.default_rng(3).uniform(-3, 3, (32, 12)).astype(np.float32)
        with torch.no_grad():
            _, out = final.agent.policy.act({"observations": torch.from_numpy(f)}, role="policy")
        np.testing.assert_allclose(final.actor()(f), torch.clamp(out["mean_actions"], -1, 1).numpy(), atol=1e-6)
        if best == manifest["timesteps"]:
            np.testing.assert_array_equal(agent.model(f), final.actor()(f))
    finally:
        final.close()


@pytest.mark.slow
def test_an_interrupted_skrl_run_resumes_from_its_checkpoint(tmp_path, capsys):
    total = 8 * ROLLOUT
    seen = []

    class Interrupted(Exception):
        pass

    def crash_at_5(run) -> bool:
        seen.append(run.num_timesteps)
        if run.num_timesteps >= 5 * ROLLOUT:
            raise Interrupted
        return False

    hyperparams = tiny_yaml(tmp_path)
    with pytest.raises(Interrupted):
        tr.train("ppo", scenario="paper-regulation", timesteps=total, out=tmp_path / "run", hyperparams=hyperparams,
                 progress_bar=False, evaluate_seeds=0, checkpoint_every=2 * ROLLOUT,
                 callbacks=[crash_at_5])  # fmt: skip
    run = tmp_path / "run"
    state = json.loads((run / "checkpoint/state.json").read_text())
    assert state["num_timesteps"] == 4 * ROLLOUT and sorted(state["files"]) == ["agent.pt"]
    assert not (run / "manifest.json").exists()
    saved = torch.load(run / "checkpoint/agent.pt", weights_only=True)

    seen.clear()

    def count(run) -> bool:
        seen.append(run.num_timesteps)
        return False

    resumed = SkrlRun(HyperParams.parse(json.loads((run / "config.json").read_text())["hyperparams"]), "tracking", 0)
    try:
        resumed.load(run / "checkpoint/agent.pt", state["num_timesteps"])
        for name, module in resumed.modules().items():  # the checkpoint holds every module's state
            for key, value in module.state_dict().items():
                if isinstance(value, torch.Tensor):
                    assert torch.equal(value, saved[name][key]), (name, key)
    finally:
        resumed.close()
    manifest = tr.train(out=run, resume=True, progress_bar=False, evaluate_seeds=0, callbacks=[count])
    assert seen[0] == 4 * ROLLOUT and seen[-1] == total  # it went on from the checkpoint, to the end
    assert manifest["timesteps"] == total and manifest["resumed"][0]["from_step"] == 4 * ROLLOUT
    assert isinstance(AgentPolicy.load(run).model, NumpyActor)
    # a finished run is refused by --resume, from the command line too
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) != 0
    assert "already finished" in capsys.readouterr().err


@pytest.mark.slow
def test_ctrl_c_stops_an_skrl_run_at_the_next_step_with_a_checkpoint(tmp_path):
    def ctrl_c_at_3(run) -> bool:
        if run.num_timesteps == 3 * ROLLOUT:
            os.kill(os.getpid(), signal.SIGINT)
        return False

    with pytest.raises(tr.TrainingInterrupted) as stopped:
        tr.train("ppo", scenario="paper-regulation", timesteps=8 * ROLLOUT, out=tmp_path / "run",
                 hyperparams=tiny_yaml(tmp_path), progress_bar=False, evaluate_seeds=0,
                 callbacks=[ctrl_c_at_3])  # fmt: skip
    stop = 3 * ROLLOUT + N_ENVS  # the next step of every copy
    assert stopped.value.exit_code == 130 and stopped.value.step == stop
    state = json.loads((tmp_path / "run/checkpoint/state.json").read_text())
    assert state["num_timesteps"] == stop and not (tmp_path / "run/manifest.json").exists()
    seen = []

    def count(run) -> bool:
        seen.append(run.num_timesteps)
        return False

    manifest = tr.train(out=tmp_path / "run", resume=True, progress_bar=False, evaluate_seeds=0, callbacks=[count])
    # the resumed run's rollouts start at the checkpoint (its last one is cut at the run's length)
    assert seen == [stop + i * ROLLOUT for i in range(5)]
    assert manifest["timesteps"] == 8 * ROLLOUT
