"""The torch backend of the vector env against the numpy one: the same physics source, the same
episodes for the same seeds (float64 within 1e-9 over whole episodes), the numpy env's interface,
the tensor interface, and the eager fallback when torch.compile cannot build."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")

import flexjoint_gym  # noqa: E402, F401
from flexjoint_gym import dynamics  # noqa: E402
from flexjoint_gym import torch_vector_env as tve  # noqa: E402
from flexjoint_gym.params import FlexibleJointParams, PlantCoefficients  # noqa: E402
from flexjoint_gym.reward import RewardWeights, reward  # noqa: E402
from flexjoint_gym.vector_env import FlexibleJointVectorEnv  # noqa: E402

torch.set_num_threads(1)

#: The agreement the issue asks of float64 episodes: states [rad, rad/s] and rewards.
TOL = 1e-9

CONFIGS = {
    # whole default episodes: 10 s of the random sine under the random disturbance
    "tracking": dict(scenario="tracking"),
    "paper-regulation": dict(scenario="paper-regulation"),
    # short episodes, plant randomization and noise: autoresets out of step
    "randomized-noisy": dict(
        scenario="tracking",
        episode_seconds=0.25,
        param_randomization={"k": 0.4, "J": 0.2, "m": 0.3, "motor_damping": 0.5},
        params=FlexibleJointParams(motor_damping=0.01, link_damping=0.002),
        observation_noise=[0.01, 0.05, 0.01, 0.05],
    ),
    # runaways: terminations out of step
    "runaway": dict(scenario="paper-regulation", episode_seconds=0.5, max_torque=2000.0),
    "log-reward": dict(
        scenario="paper-tracking-1hz", episode_seconds=0.3, reward_weights={"log_error": 2.0, "abs_error": 1.0}
    ),
    "sum-step-smooth": dict(
        scenario="paper-regulation",
        episode_seconds=2.0,
        disturbance=[{"step": {"magnitude": 0.3, "time": 0.5}}, {"random": {"bound": 0.2}}, {"zero": {}}],
        reference=flexjoint_gym.references.SmoothStep(0.0, 0.5, 0.2, 0.8),
        dt=0.004,
        substeps=3,
    ),
    "multi-sine": dict(scenario="tracking", episode_seconds=0.5, reference=flexjoint_gym.references.RandomMultiSine()),
}


def _actions(n, steps, seed=0, low=-1.0, high=2.0):
    rng = np.random.default_rng(seed)
    return rng.uniform(low, high, size=(steps, n, 1)).astype(np.float32)


def _compare(kwargs, n, steps=None, seeds=11, low=-1.0, high=2.0, **torch_kwargs):
    """Step a numpy and a torch env with the same actions; return the largest deviations and counts."""
    ref = FlexibleJointVectorEnv(n, **kwargs)
    env = FlexibleJointVectorEnv(n, backend="torch", **{"compile": False, **torch_kwargs}, **kwargs)
    steps = steps or ref.scenario.n_steps + 1
    seed = seeds if isinstance(seeds, int) else list(seeds)
    (obs_r, info_r), (obs_t, info_t) = ref.reset(seed=seed), env.reset(seed=seed)
    np.testing.assert_allclose(obs_t, obs_r, atol=1e-6)
    np.testing.assert_allclose(info_t["state"], info_r["state"], rtol=0, atol=TOL)
    dev = {"state": 0.0, "reward": 0.0, "obs": 0.0}
    ends = 0
    for k, a in enumerate(_actions(n, steps, low=low, high=high)):
        o_r, r_r, te_r, tr_r, i_r = ref.step(a)
        o_t, r_t, te_t, tr_t, i_t = env.step(a)
        assert sorted(i_t) == sorted(i_r), f"step {k}: info keys"
        np.testing.assert_array_equal(te_t, te_r, err_msg=f"step {k}: terminated")
        np.testing.assert_array_equal(tr_t, tr_r, err_msg=f"step {k}: truncated")
        for key in ("_state", "_torque", "_termination", "termination", "time"):
            if key in i_r:
                np.testing.assert_array_equal(i_t[key], i_r[key], err_msg=f"step {k}: {key}")
        finite = np.isfinite(i_r["state"]).all(axis=1)
        dev["state"] = max(dev["state"], float(np.abs(i_t["state"][finite] - i_r["state"][finite]).max(initial=0)))
        dev["reward"] = max(dev["reward"], float(np.abs(r_t - r_r).max()))
        dev["obs"] = max(dev["obs"], float(np.abs(o_t - o_r).max()))
        for key in ("reference", "disturbance", "torque"):
            if key in i_r:
                np.testing.assert_allclose(i_t[key], i_r[key], rtol=0, atol=TOL, err_msg=f"step {k}: {key}")
        if "params" in i_r:
            for name in i_r["params"]:
                np.testing.assert_array_equal(i_t["params"][name], i_r["params"][name])
        ends += int((te_r | tr_r).sum())
    return dev, ends


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_float64_episodes_equal_the_numpy_ones(name):
    """Same seeds, same actions: every step's state and reward within 1e-9, the same ends and info."""
    kwargs = CONFIGS[name]
    whole = name in ("tracking", "paper-regulation")
    dev, ends = _compare(kwargs, n=6 if whole else 5, low=-0.2 if whole else -1.0, high=0.2 if whole else 2.0)
    assert dev["state"] <= TOL and dev["reward"] <= TOL, dev
    assert dev["obs"] <= 1e-5, dev  # float32 observations of the states: one float32 rounding at most
    assert ends >= 5  # the episodes really ended (whole episodes: truncated at 10 s)


def test_termination_steps_equal_the_numpy_ones():
    """Runaways end on the same step in both backends (and not all on one step)."""
    kwargs = CONFIGS["runaway"]
    ref = FlexibleJointVectorEnv(6, **kwargs)
    env = FlexibleJointVectorEnv(6, backend="torch", compile=False, **kwargs)
    ref.reset(seed=3), env.reset(seed=3)
    steps = set()
    for k, a in enumerate(_actions(6, 120, seed=5)):
        te_r, te_t = ref.step(a)[2], env.step(a)[2]
        np.testing.assert_array_equal(te_t, te_r)
        if te_r.any():
            steps.add(k)
    assert len(steps) >= 3


def test_resets_without_a_seed_continue_the_streams_as_the_numpy_env_does():
    """The torch env draws each copy's next episode ahead; a reset without a seed (or with some copies'
    seeds None) still starts the episodes the numpy env starts, autoresets before it included."""
    kwargs = dict(CONFIGS["runaway"], observation_noise=[0.01, 0.05, 0.01, 0.05], initial_state=None)
    ref = FlexibleJointVectorEnv(4, **kwargs)
    env = FlexibleJointVectorEnv(4, backend="torch", compile=False, **kwargs)
    x0 = {"initial_state": [0.1, 0.0, 0.1, 0.0]}
    for seed, options in ((3, None), (None, None), ([None, 8, None, None], x0), (None, None)):
        (o_r, i_r), (o_t, i_t) = ref.reset(seed=seed, options=options), env.reset(seed=seed, options=options)
        np.testing.assert_allclose(i_t["state"], i_r["state"], rtol=0, atol=TOL)
        np.testing.assert_allclose(o_t, o_r, atol=1e-5)
        for a in _actions(4, 40, seed=7):
            o_r, r_r, te_r, tr_r, i_r = ref.step(a)
            o_t, r_t, te_t, tr_t, i_t = env.step(a)
            np.testing.assert_array_equal(te_t, te_r)
            np.testing.assert_allclose(i_t["state"], i_r["state"], rtol=0, atol=TOL)
            np.testing.assert_allclose(o_t, o_r, atol=1e-5)


def test_float32_drift_over_a_whole_episode_is_small():
    """float32 state arithmetic follows the float64 episode closely over 10 s (the drift is measured
    by scripts/benchmark_env.py; this bounds it generously)."""
    n = 4
    ref = FlexibleJointVectorEnv(n, "tracking")
    env = FlexibleJointVectorEnv(n, "tracking", backend="torch", dtype="float32", compile=False)
    ref.reset(seed=0), env.reset(seed=0)
    drift = 0.0
    for a in _actions(n, ref.scenario.n_steps, low=-0.2, high=0.2):
        s_r, s_t = ref.step(a)[4]["state"], env.step(a)[4]["state"]
        drift = max(drift, float(np.abs(s_t.astype(np.float64) - s_r).max()))
    assert env.step(_actions(n, 1)[0])[4]["state"].dtype == np.float32
    assert 0.0 < drift < 1e-2


def _random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (4, n)), rng.uniform(-50, 50, n), rng.uniform(-0.4, 0.4, (5, n))


@pytest.mark.parametrize("damped", [False, True])
@pytest.mark.parametrize("randomized", [False, True])
def test_integrate_is_one_source_for_numpy_and_torch(damped, randomized):
    """dynamics.integrate on numpy arrays and on float64 tensors: the same arithmetic, to rounding.

    Fails when the two backends drift apart (a numpy-only or torch-only branch of the physics).
    """
    params = FlexibleJointParams(link_damping=0.01, motor_damping=0.02) if damped else FlexibleJointParams()
    x, u, d = _random_states(257)
    coeffs = params.coefficients()
    if randomized:
        scale = np.random.default_rng(1).uniform(0.8, 1.2, 257)
        coeffs = PlantCoefficients(*(c * scale for c in coeffs))
    t_coeffs = PlantCoefficients(*(torch.as_tensor(c) if isinstance(c, np.ndarray) else c for c in coeffs))
    x_np, x_t = tuple(x), tuple(torch.as_tensor(r) for r in x)
    for _ in range(100):
        x_np = dynamics.integrate(x_np, u, list(d), 0.01, 2, coeffs, np.sin)
        x_t = dynamics.integrate(x_t, torch.as_tensor(u), [torch.as_tensor(r) for r in d], 0.01, 2, t_coeffs)
    for a, b in zip(x_np, x_t, strict=True):
        assert isinstance(b, torch.Tensor) and b.dtype == torch.float64
        np.testing.assert_allclose(b.numpy(), a, rtol=0, atol=1e-12)
    f_np = dynamics.accelerations(*x_np, u, d[0], coeffs)
    f_t = dynamics.accelerations(*x_t, torch.as_tensor(u), torch.as_tensor(d[0]), t_coeffs)
    for a, b in zip(f_np, f_t, strict=True):
        np.testing.assert_allclose(b.numpy(), a, rtol=1e-14, atol=1e-12)


def test_reward_is_one_source_for_numpy_and_torch():
    weights = RewardWeights(log_error=2.0, abs_error=1.0, action_change=0.3).as_tuple()
    rng = np.random.default_rng(2)
    e1, e2, a, ap = rng.normal(0, 1, (4, 100))
    expected = reward(e1, e2, a, ap, weights, np.minimum)
    got = reward(*(torch.as_tensor(v) for v in (e1, e2, a, ap)), weights, lambda x, c: torch.clamp(x, max=c))
    np.testing.assert_allclose(got.numpy(), expected, rtol=1e-15, atol=0)


def test_make_vec_builds_the_torch_backend_and_reset_takes_per_copy_seeds():
    env = gym.make_vec("FlexibleJoint-v0", num_envs=3, vectorization_mode="vector_entry_point", backend="torch")
    assert isinstance(env.unwrapped, tve.FlexibleJointTorchVectorEnv)
    assert isinstance(env.unwrapped, FlexibleJointVectorEnv)  # a drop-in for the numpy class
    ref = FlexibleJointVectorEnv(3)
    obs_t, info_t = env.reset(seed=[5, 9, 2])
    obs_r, info_r = ref.reset(seed=[5, 9, 2])
    assert obs_t.dtype == np.float32 and obs_t.shape == (3, 9)
    np.testing.assert_allclose(obs_t, obs_r, atol=1e-6)
    np.testing.assert_allclose(info_t["state"], info_r["state"], atol=TOL)
    assert env.observation_space == ref.observation_space and env.action_space == ref.action_space


def test_backend_and_dtype_are_validated():
    with pytest.raises(ValueError, match=r"backend must be a Backend or one of 'numpy', 'torch', got 'troch'"):
        FlexibleJointVectorEnv(2, backend="troch")
    with pytest.raises(ValueError, match=r"dtype must be a DType or one of 'float64', 'float32', got 'float16'"):
        FlexibleJointVectorEnv(2, backend="torch", dtype="float16")
    with pytest.raises(ValueError, match="device is an option of backend='torch'"):
        FlexibleJointVectorEnv(2, device="cpu")
    with pytest.raises(ValueError, match="autoreset_mode"):
        FlexibleJointVectorEnv(2, backend="torch", autoreset_mode="same-step")
    env = FlexibleJointVectorEnv(2, backend="torch", dtype=torch.float32, compile=False)
    assert env.dtype == torch.float32
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 1\)"):
        env.step(np.zeros((2,), np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([[np.nan], [0.0]], np.float32))


def test_tensor_interface_keeps_everything_on_the_device():
    n = 4
    env = FlexibleJointVectorEnv(n, backend="torch", tensors=True, compile=False, episode_seconds=0.05)
    ref = FlexibleJointVectorEnv(n, episode_seconds=0.05)
    obs, info = env.reset(seed=1)
    ref.reset(seed=1)
    assert isinstance(obs, torch.Tensor) and obs.dtype == torch.float32 and obs.shape == (n, 9)
    for k in range(8):
        a = _actions(n, 1, seed=k)[0]
        obs, r, te, tr, info = env.step(torch.as_tensor(a))
        o_r, r_r, te_r, tr_r, i_r = ref.step(a)
        for t in (obs, r, te, tr, *info.values()):
            assert isinstance(t, torch.Tensor) and t.device == env.device
        assert te.dtype == torch.bool and r.dtype == torch.float64
        np.testing.assert_allclose(r.numpy(), r_r, atol=TOL)
        np.testing.assert_array_equal(tr.numpy(), tr_r)
        np.testing.assert_allclose(info["state"].numpy(), i_r["state"], atol=TOL)
        np.testing.assert_allclose(info["torque"].numpy(), i_r.get("torque", np.zeros(n)), atol=TOL)


def _assert_info_close(got, want, where):
    assert sorted(got) == sorted(want), f"{where}: info keys"
    for key, w in want.items():
        g = got[key]
        if isinstance(w, dict):
            _assert_info_close(g, w, f"{where}: {key}")
        elif w.dtype == object or w.dtype == bool:
            assert list(g) == list(w), f"{where}: {key}"
        else:
            finite = np.isfinite(w)  # a runaway's final state may overflow
            np.testing.assert_allclose(g[finite], w[finite], rtol=0, atol=TOL, err_msg=f"{where}: {key}")


@pytest.mark.parametrize("name", ["runaway", "randomized-noisy"])
def test_same_step_autoreset_equals_the_numpy_one(name):
    """SAME_STEP (what SB3VecEnv and skrl step): a copy that ends is restarted within the step, in the
    kernel; observations, rewards, ends, info, final_obs and final_info as the numpy env gives them."""
    kwargs = dict(CONFIGS[name], autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    n = 6
    ref = FlexibleJointVectorEnv(n, **kwargs)
    env = FlexibleJointVectorEnv(n, backend="torch", compile=False, **kwargs)
    ref.reset(seed=3), env.reset(seed=3)
    ends = 0
    for k, a in enumerate(_actions(n, 200, seed=4)):
        o_r, r_r, te_r, tr_r, i_r = ref.step(a)
        o_t, r_t, te_t, tr_t, i_t = env.step(a)
        np.testing.assert_array_equal(te_t, te_r, err_msg=f"step {k}: terminated")
        np.testing.assert_array_equal(tr_t, tr_r, err_msg=f"step {k}: truncated")
        np.testing.assert_allclose(r_t, r_r, rtol=0, atol=TOL, err_msg=f"step {k}: reward")
        np.testing.assert_allclose(o_t, o_r, atol=1e-5, err_msg=f"step {k}: obs")
        _assert_info_close({k_: v for k_, v in i_t.items() if k_ != "final_obs"},
                           {k_: v for k_, v in i_r.items() if k_ != "final_obs"}, f"step {k}")  # fmt: skip
        if "final_obs" in i_r:
            for i in np.flatnonzero(i_r["_final_obs"]):
                np.testing.assert_allclose(i_t["final_obs"][i], i_r["final_obs"][i], atol=1e-5)
            ends += int(i_r["_final_obs"].sum())
    assert ends >= 10


def test_same_step_tensor_interface_gives_the_final_observations():
    n = 4
    kwargs = dict(episode_seconds=0.05, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    env = FlexibleJointVectorEnv(n, backend="torch", tensors=True, compile=False, **kwargs)
    ref = FlexibleJointVectorEnv(n, **kwargs)
    env.reset(seed=1), ref.reset(seed=1)
    for k in range(12):
        a = _actions(n, 1, seed=k)[0]
        obs, r, te, tr, info = env.step(torch.as_tensor(a))
        o_r, r_r, te_r, tr_r, i_r = ref.step(a)
        np.testing.assert_allclose(obs.numpy(), o_r, atol=1e-5)
        assert ("final_obs" in info) == ("final_obs" in i_r)
        if "final_obs" in i_r:
            assert isinstance(info["final_obs"], torch.Tensor) and info["final_obs"].shape == (n, 9)
            np.testing.assert_array_equal(info["_final_obs"].numpy(), i_r["_final_obs"])
            np.testing.assert_allclose(info["final_obs"].numpy(), np.stack(i_r["final_obs"]), atol=1e-5)
            np.testing.assert_allclose(info["final_info"]["state"].numpy(), i_r["final_info"]["state"], atol=TOL)


def test_sb3_vec_env_and_the_training_env_take_the_torch_backend():
    """SB3VecEnv(..., backend="torch") steps as the numpy one (terminal observations included), and a
    recipe's ``backend`` key (``flexjoint train --backend torch``) builds its training env on it."""
    sb3 = pytest.importorskip("flexjoint_gym.sb3")
    n, kwargs = 5, dict(CONFIGS["runaway"])
    ref = sb3.SB3VecEnv(n, **kwargs)
    env = sb3.SB3VecEnv(n, backend="torch", compile=False, **kwargs)
    assert isinstance(env.venv, tve.FlexibleJointTorchVectorEnv)
    ref.seed(7), env.seed(7)
    np.testing.assert_allclose(env.reset(), ref.reset(), atol=1e-6)
    dones = 0
    for a in _actions(n, 150, seed=2):
        ref.step_async(a), env.step_async(a)
        (o_r, r_r, d_r, i_r), (o_t, r_t, d_t, i_t) = ref.step_wait(), env.step_wait()
        np.testing.assert_array_equal(d_t, d_r)
        np.testing.assert_allclose(r_t, r_r, rtol=1e-6, atol=1e-6)  # float32, as SB3 takes them
        np.testing.assert_allclose(o_t, o_r, atol=1e-5)
        for i in np.flatnonzero(d_r):
            np.testing.assert_allclose(i_t[i]["terminal_observation"], i_r[i]["terminal_observation"], atol=1e-5)
            assert i_t[i]["TimeLimit.truncated"] == i_r[i]["TimeLimit.truncated"]
        dones += int(d_r.sum())
    assert dones >= 5
    # a NEXT_STEP torch env, or one of the tensor interface, is rebuilt in SAME_STEP on its backend
    given = FlexibleJointVectorEnv(3, backend="torch", tensors=True, compile=False, dtype="float32")
    rebuilt = sb3.SB3VecEnv(given).venv
    assert isinstance(rebuilt, tve.FlexibleJointTorchVectorEnv) and rebuilt.dtype == torch.float32
    assert not rebuilt.tensors and rebuilt.autoreset_mode is gym.vector.AutoresetMode.SAME_STEP

    from baselines.training.hyperparams import HyperParams
    from baselines.training.vec_env import make_training_env

    block = {
        "n_envs": 2,
        "env_wrapper": [{"baselines.training.wrappers.FeatureWrapper": {"action": {"design": "direct"}}}],
    }
    venv = make_training_env(HyperParams.parse({**block, "backend": "torch"}), "tracking", 0)
    assert isinstance(venv.unwrapped.venv, tve.FlexibleJointTorchVectorEnv)
    with pytest.raises(Exception, match=r"backend must be a Backend or one of 'numpy', 'torch', got 'gpu'"):
        HyperParams.parse({**block, "backend": "gpu"})


def test_a_batch_whose_two_noise_tables_would_not_fit_is_refused():
    """The torch backend holds two episodes of noise per copy: it refuses a batch the numpy env still takes."""
    noisy = dict(observation_noise=[0.01, 0.05, 0.01, 0.05])
    FlexibleJointVectorEnv(300_000, **noisy)  # within the numpy env's limit
    with pytest.raises(ValueError, match=r"num_envs must be <= \d+ for this scenario with observation noise"):
        FlexibleJointVectorEnv(300_000, backend="torch", compile=False, **noisy)


def test_custom_signals_are_refused_with_the_way_out():
    class Ramp(flexjoint_gym.references.Constant):
        pass

    with pytest.raises(ValueError, match="backend='numpy'"):
        FlexibleJointVectorEnv(2, backend="torch", reference=Ramp(0.1))


def test_fallback_warns_once_naming_why_and_steps_eagerly(monkeypatch):
    """A build failure inside torch.compile (here: a compiler that raises) falls back to eager with one warning."""
    monkeypatch.setattr(tve, "_STATUS", {"compiled": None, "reason": None, "build_s": None, "load_s": None})
    monkeypatch.setattr(tve, "_WARNED", set())
    monkeypatch.setattr(tve, "_no_compiler_reason", lambda: None)

    def broken(*args):
        raise RuntimeError("C++ compile error: simulated\nmore lines")

    monkeypatch.setattr(tve, "compiled", broken)
    n = 3
    env = FlexibleJointVectorEnv(n, backend="torch", episode_seconds=0.1)
    ref = FlexibleJointVectorEnv(n, episode_seconds=0.1)
    env.reset(seed=4), ref.reset(seed=4)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for a in _actions(n, 15):
            s_t, s_r = env.step(a)[4]["state"], ref.step(a)[4]["state"]
            np.testing.assert_allclose(s_t, s_r, atol=TOL)
        FlexibleJointVectorEnv(n, backend="torch", episode_seconds=0.1).reset(seed=0)
    fallbacks = [w for w in caught if issubclass(w.category, tve.CompileFallbackWarning)]
    assert len(fallbacks) == 1
    assert "simulated" in str(fallbacks[0].message) and "eager" in str(fallbacks[0].message)
    assert tve.compile_status()["compiled"] is False


FALLBACK_SCRIPT = """
import warnings, numpy as np, torch
import torch._inductor.config as config
config.cpp.cxx = ("/nonexistent/c++",)
from flexjoint_gym.vector_env import FlexibleJointVectorEnv
from flexjoint_gym import torch_vector_env as tve
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    env = FlexibleJointVectorEnv(2, backend="torch", episode_seconds=0.05)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros((2, 1), np.float32))
messages = [str(w.message) for w in caught if issubclass(w.category, tve.CompileFallbackWarning)]
print(len(messages), tve.compile_status()["compiled"])
print(messages[0] if messages else "")
"""


def test_fallback_without_a_cpp_compiler(tmp_path):
    """With no C++ compiler, the env says so once and steps eagerly (a fresh process and cache)."""
    env = {
        "TORCHINDUCTOR_CACHE_DIR": str(tmp_path / "inductor"),
        "FLEXJOINT_KERNEL_CACHE": str(tmp_path / "kernels"),
        "PATH": "/usr/bin:/bin",
        "PYTHONPATH": ":".join(sys.path),
    }
    out = subprocess.run([sys.executable, "-c", FALLBACK_SCRIPT], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    first, _, message = out.stdout.partition("\n")
    count, compiled = first.split()
    assert (count, compiled) == ("1", "False")
    assert "C++ compiler" in message and "eager" in message


@pytest.mark.slow
def test_compiled_kernel_equals_the_eager_one_for_two_batch_sizes():
    """The compiled step (one build serves every num_envs) gives the eager step's episodes to 1e-9,
    autoresets, plant randomization and observation noise included.

    One RK4 substep per period keeps the kernel's graph (and its first build) small; the kernel is
    the same function of the scenario as for two substeps.
    """
    if tve._no_compiler_reason() is not None:
        pytest.skip("no C++ compiler for torch.compile")
    kwargs = dict(CONFIGS["randomized-noisy"], substeps=1)
    runners = set()
    for n in (5, 7):
        eager = FlexibleJointVectorEnv(n, backend="torch", compile=False, **kwargs)
        comp = FlexibleJointVectorEnv(n, backend="torch", **kwargs)
        eager.reset(seed=2), comp.reset(seed=2)
        ends = 0
        for a in _actions(n, 60):
            o_e, r_e, te_e, tr_e, i_e = eager.step(a)
            o_c, r_c, te_c, tr_c, i_c = comp.step(a)
            np.testing.assert_array_equal(te_c, te_e)
            np.testing.assert_array_equal(tr_c, tr_e)
            np.testing.assert_allclose(r_c, r_e, atol=TOL)
            np.testing.assert_allclose(i_c["state"], i_e["state"], atol=TOL)
            np.testing.assert_allclose(o_c, o_e, atol=1e-5)
            ends += int((te_e | tr_e).sum())
        assert ends >= n  # every copy restarted at least once
        assert tve.compile_status()["compiled"] is True
        runners.add(id(comp._runner_fn))
    assert len(runners) == 1  # both sizes ran the one build


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
@pytest.mark.parametrize("mode", [gym.vector.AutoresetMode.NEXT_STEP, gym.vector.AutoresetMode.SAME_STEP])
def test_cuda_episode_equals_the_cpu_one(mode):
    kwargs = dict(CONFIGS["randomized-noisy"], autoreset_mode=mode)
    cpu = FlexibleJointVectorEnv(4, backend="torch", compile=False, **kwargs)
    gpu = FlexibleJointVectorEnv(4, backend="torch", device="cuda", **kwargs)
    tensors = FlexibleJointVectorEnv(4, backend="torch", device="cuda", tensors=True, **kwargs)
    cpu.reset(seed=0), gpu.reset(seed=0), tensors.reset(seed=0)
    for a in _actions(4, 40):
        want = cpu.step(a)
        np.testing.assert_allclose(gpu.step(a)[4]["state"], want[4]["state"], atol=TOL)
        obs, r, *_ = tensors.step(torch.as_tensor(a, device="cuda"))
        assert obs.device.type == "cuda"
        np.testing.assert_allclose(r.cpu().numpy(), want[1], atol=TOL)
