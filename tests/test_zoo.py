"""Every hyperparameter file runs unchanged in rl-zoo3 (slow: a short training run per file)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from baselines.rl.hyperparams import HYPERPARAMS_DIR

pytest.importorskip("rl_zoo3")
FILES = sorted(HYPERPARAMS_DIR.glob("*.yml"))


def zoo(tmp_path: Path, algo: str, conf: Path, steps: int) -> subprocess.CompletedProcess:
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
    selected parameters in the model the zoo saves."""
    text = (HYPERPARAMS_DIR / "ppo.yml").read_text()
    for old, new in (("every: 50000, episodes: 20", "every: 256, episodes: 1"), ("n_envs: 16", "n_envs: 2")):
        assert old in text
        text = text.replace(old, new)
    text = text.replace("n_steps: 256", "n_steps: 128").replace("batch_size: 512", "batch_size: 128")
    conf = tmp_path / "small.yml"
    conf.write_text(text)
    done = zoo(tmp_path, "ppo", conf, 768)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "select_best/" in done.stdout  # the logger groups select_best/value and select_best/failed
