"""Data safety of ``flexjoint train``'s run folder: the marker, the lock, validation before any
write, resume flags, unreadable files named, checkpoints swapped whole and checked by sha256."""

from __future__ import annotations

import hashlib
import json
import pickle
import shutil
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

from _training import ROLLOUT, finished_run, run_tiny, temporary_files, tiny_yaml  # noqa: E402, F401

import baselines.training.train as tr  # noqa: E402
from baselines import cli  # noqa: E402
from baselines.training.hyperparams import RunError  # noqa: E402
from baselines.training.run_folder import MARKER, RunFolder  # noqa: E402


def fingerprint(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.rglob("*") if p.is_file()
    }


@pytest.fixture
def unfinished(finished_run, tmp_path) -> Path:
    """A copy of the finished run with its end files removed: its checkpoint holds every step."""
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    for name in ("manifest.json", "model.zip", "policy.npz"):
        (run / name).unlink()
    return run


def _mkdir(path: Path) -> Path:
    path.mkdir()
    return path


def _thesis(tmp_path: Path) -> Path:
    folder = tmp_path / "thesis"
    (folder / "data").mkdir(parents=True)
    (folder / "thesis.tex").write_text("\\chapter{mine}")
    (folder / "data" / "x.csv").write_text("1,2\n")
    return folder


def test_force_never_deletes_a_folder_without_the_run_marker(tmp_path, capsys):
    folder = _thesis(tmp_path)
    before = fingerprint(folder)
    argv = ["train", "--algo", "ppo", "--out", str(folder), "--force", "--no-progress"]
    assert cli.main(argv) == 2
    assert (
        f"{folder} is not empty and is not a run folder of flexjoint train (it has no {MARKER}"
        in capsys.readouterr().err
    )
    assert fingerprint(folder) == before


@pytest.mark.slow
def test_force_checks_every_input_before_deleting_a_run(finished_run, tmp_path, capsys):
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    before = fingerprint(run)
    bad = [
        (["--hyperparams", str(tmp_path / "missing.yml")], "--hyperparams: no such file"),
        (["--hyperparams", str(tiny_yaml(_mkdir(tmp_path / "a"), "ppo", n_stepz=3))], "unexpected keyword argument"),
        (["--hyperparams", str(tiny_yaml(_mkdir(tmp_path / "b"), "ppo", env_kwargs={"dtt": 0.1}))], "env_kwargs"),
        (["--seed", "-1"], "--seed must be an integer"),
    ]
    for extra, message in bad:
        assert cli.main(["train", "--algo", "ppo", "--out", str(run), "--force", "--no-progress", *extra]) == 2
        assert message in capsys.readouterr().err
        assert fingerprint(run) == before


@pytest.mark.parametrize("changes", [{"n_stepz": 3}, {"env_kwargs": {"dtt": 0.1}}, {"env_kwargs": {"dt": -1.0}}])
def test_a_bad_key_or_env_kwargs_leaves_no_folder(tmp_path, changes):
    with pytest.raises(RunError):
        run_tiny(tmp_path, "ppo", ROLLOUT, changes=changes)
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_a_second_writer_is_refused_at_once(finished_run, tmp_path):
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    holder = RunFolder(run)
    holder.lock(create=False)
    before = fingerprint(run)
    try:
        with pytest.raises(RunError, match="is in use by another flexjoint train; one writer at a time"):
            run_tiny(tmp_path, "ppo", ROLLOUT, force=True)
        (run / "manifest.json").unlink()
        before = fingerprint(run)
        with pytest.raises(RunError, match="in use by another flexjoint train"):
            tr.train(out=run, resume=True, progress_bar=False)
        assert fingerprint(run) == before
    finally:
        holder.unlock()
    RunFolder(run).lock(create=False)  # released: it can be taken again


@pytest.mark.slow
def test_resume_refuses_contradicting_flags_and_saves_the_honoured_ones(unfinished, tmp_path, capsys):
    before = fingerprint(unfinished)
    for extra, message in [
        (["--algo", "sac"], "has algo 'ppo'; --algo sac contradicts it"),
        (["--seed", "3"], "has seed 0; --seed 3 contradicts it"),
        (["--scenario", "tracking"], "has scenario 'paper-regulation'; --scenario tracking contradicts it"),
        (["--hyperparams", str(tiny_yaml(tmp_path, "ppo", n_steps=32))], "has hyperparams"),
        (["--timesteps", str(ROLLOUT)], f"--timesteps {ROLLOUT} is fewer than the {2 * ROLLOUT} steps"),
        (["--backend", "torch"], "trains on the numpy backend; --backend torch contradicts it"),
    ]:
        assert cli.main(["train", "--resume", str(unfinished), "--no-progress", *extra]) == 2
        assert message in capsys.readouterr().err, extra
        assert fingerprint(unfinished) == before
    # the same values are no contradiction; a larger --timesteps extends the run; --eval-seeds is saved
    argv = ["--algo", "ppo", "--seed", "0", "--timesteps", str(3 * ROLLOUT), "--eval-seeds", "1"]
    assert cli.main(["train", "--resume", str(unfinished), "--no-progress", *argv, "--checkpoint-every", "64"]) == 0
    config = json.loads((unfinished / "config.json").read_text())
    assert (config["timesteps"], config["eval_seeds"], config["checkpoint_every"]) == (3 * ROLLOUT, 1, 64)
    manifest = json.loads((unfinished / "manifest.json").read_text())
    assert manifest["timesteps"] == 3 * ROLLOUT and len(manifest["evaluation"]["seeds"]) == 1
    change = manifest["resumed"][-1]
    assert change["from_step"] == 2 * ROLLOUT
    assert change["changed"] == {"timesteps": 3 * ROLLOUT, "eval_seeds": 1, "checkpoint_every": 64}


@pytest.mark.slow
def test_resume_without_a_checkpoint_says_it_starts_from_zero(tmp_path, capsys):
    run_tiny(tmp_path, "ppo", ROLLOUT)
    run = tmp_path / "run"
    for name in ("manifest.json", "model.zip", "policy.npz"):
        (run / name).unlink()
    shutil.rmtree(run / "checkpoint")
    manifest = tr.train(out=run, resume=True, progress_bar=False, evaluate_seeds=0)
    assert "has no checkpoint yet: the run starts again from step 0" in capsys.readouterr().err
    assert manifest["timesteps"] == ROLLOUT


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[:50])


def _edit_config(run: Path, **changes) -> None:
    (run / "config.json").write_text(json.dumps({**json.loads((run / "config.json").read_text()), **changes}))


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda r: _truncate(r / "checkpoint/vecnormalize.pkl"), "checkpoint/vecnormalize.pkl: its sha256 differs"),
        (lambda r: (r / "checkpoint/model.zip").unlink(), "checkpoint/model.zip: missing"),
        (lambda r: (r / "checkpoint/state.json").write_text("{"), "checkpoint/state.json: not a checkpoint state"),
        (lambda r: _edit_config(r, x=1), "config.json: a run config has exactly the keys"),
        (lambda r: (r / "config.json").write_text('{"algo": "ppo"}'), "config.json: a run config has exactly"),
        (lambda r: (r / "config.json").write_text("not json"), "config.json: cannot be read as JSON"),
    ],
)  # fmt: skip
def test_unreadable_run_files_give_one_line_naming_the_file(unfinished, capsys, damage, message):
    damage(unfinished)
    assert cli.main(["train", "--resume", str(unfinished), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


class _Payload:
    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


@pytest.mark.parametrize("name", ["vecnormalize.pkl", "model.zip"])
def test_a_crafted_checkpoint_file_is_refused_and_never_runs(unfinished, tmp_path, name):
    marker = tmp_path / "PWNED"
    (unfinished / "checkpoint" / name).write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(RunError, match=f"checkpoint/{name}: its sha256 differs.*not unpickled"):
        tr.train(out=unfinished, resume=True, progress_bar=False)
    assert not marker.exists()


def test_a_kill_during_the_checkpoint_swap_loses_nothing(unfinished):
    """Killed after the old checkpoint was moved aside and before the new one was renamed into
    place, or while the new one was written: the next start recovers a whole checkpoint and
    removes the leftovers and temporary files."""
    folder = RunFolder(unfinished)
    shutil.copytree(folder.checkpoint, unfinished / "checkpoint.new")
    folder.checkpoint.rename(unfinished / "checkpoint.old")
    (unfinished / ".selection.abc123.tmp.json").write_text("{")
    removed = folder.clean()
    assert folder.checkpoint_state()["num_timesteps"] == 2 * ROLLOUT
    assert {p.name for p in removed} == {"checkpoint.old", ".selection.abc123.tmp.json"}
    assert temporary_files(unfinished) == [] and not (unfinished / "checkpoint.new").exists()
    (unfinished / "checkpoint.new").mkdir()  # a half-written new one: the old one stays
    (unfinished / "checkpoint.new" / "model.zip").write_bytes(b"half")
    # a kill in the middle of an atomic write inside it leaves a temporary file there too
    (unfinished / "checkpoint.new" / ".state.xptq8_qh.tmp.json").write_text("{")
    removed = folder.clean()
    assert [p.name for p in removed] == ["checkpoint.new"]
    assert not (unfinished / "checkpoint.new").exists() and folder.checkpoint_state()["num_timesteps"] == 2 * ROLLOUT


@pytest.mark.slow
def test_on_checkpoint_reports_each_checkpoint(tmp_path):
    seen = []
    run_tiny(tmp_path, "ppo", 3 * ROLLOUT, checkpoint_every=ROLLOUT, on_checkpoint=lambda n, p: seen.append((n, p)))
    assert [n for n, _ in seen] == [ROLLOUT, 2 * ROLLOUT, 3 * ROLLOUT]
    assert all(p == tmp_path / "run" / "checkpoint" for _, p in seen)


# -- subprocesses: Ctrl-C, SIGKILL, two writers ----------------------------------------------------
def _start(tmp_path: Path, run: Path, timesteps: int, algo: str = "ppo", every: int = ROLLOUT):
    import os
    import subprocess
    import sys

    yml = tmp_path / f"tiny_{algo}.yml"
    if not yml.exists():
        tiny_yaml(tmp_path, algo)
    argv = ["--algo", algo, "--hyperparams", str(yml), "--scenario", "paper-regulation", "--out", str(run)]
    argv += ["--timesteps", str(timesteps), "--checkpoint-every", str(every), "--eval-seeds", "0", "--no-progress"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "baselines.cli", "train", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _resume(run: Path):
    import subprocess
    import sys

    argv = [sys.executable, "-m", "baselines.cli", "train", "--resume", str(run), "--no-progress"]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(path: Path, proc, timeout: float = 300.0) -> None:
    import time

    end = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"{path} never appeared"
        time.sleep(0.05)


@pytest.mark.slow
def test_ctrl_c_writes_a_checkpoint_and_exits_130_with_the_resume_command(tmp_path):
    import re
    import signal
    import time

    run = tmp_path / "run"
    proc = _start(tmp_path, run, 10**7)
    _wait_for(run / "checkpoint" / "state.json", proc)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert time.monotonic() - sent < 20.0  # it stops at the next step, not at the end of 10^7 steps
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    found = re.search(r"interrupted at step (\d+); continue with: flexjoint train --resume (\S+)", err)
    assert found and Path(found.group(2)) == run, err
    state = json.loads((run / "checkpoint" / "state.json").read_text())
    assert state["num_timesteps"] == int(found.group(1)) > 0
    assert not (run / "manifest.json").exists() and temporary_files(run) == []


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_sigkill_at_random_times_then_resume_finishes_the_run(tmp_path, algo):
    import random
    import signal
    import time

    rng = random.Random(12)  # seeded: the same kill times every run
    run, total = tmp_path / "run", (40 if algo == "ppo" else 12) * ROLLOUT
    proc = _start(tmp_path, run, total, algo=algo, every=ROLLOUT // 2)
    steps_seen = []
    for _ in range(6):
        _wait_for(run / "config.json", proc)
        time.sleep(rng.uniform(0.2, 1.5))
        if proc.poll() is not None:
            break
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        if (run / "checkpoint" / "state.json").exists():
            steps_seen.append(json.loads((run / "checkpoint" / "state.json").read_text())["num_timesteps"])
        if (run / "manifest.json").exists():  # killed while exiting, after the end
            proc = None
            break
        proc = _resume(run)
    if proc is not None:
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
    assert len(steps_seen) >= 2  # it was killed at least twice
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["timesteps"] == total and steps_seen == sorted(steps_seen)
    assert temporary_files(run) == [] and not (run / "checkpoint.new").exists()
    assert RunFolder(run).checkpoint_state()["num_timesteps"] == total


@pytest.mark.slow
def test_two_trains_into_one_folder_one_is_refused(tmp_path):
    run = tmp_path / "run"
    first = _start(tmp_path, run, 40 * ROLLOUT)
    _wait_for(run / "config.json", first)
    second = _start(tmp_path, run, 4 * ROLLOUT)
    _, err2 = second.communicate(timeout=300)
    _, err1 = first.communicate(timeout=600)
    assert first.returncode == 0, err1
    assert second.returncode == 2 and "Traceback" not in err2
    assert "in use by another flexjoint train" in err2 or "already holds" in err2, err2
    manifest = json.loads((run / "manifest.json").read_text())
    config = json.loads((run / "config.json").read_text())
    assert manifest["timesteps"] == config["timesteps"] == 40 * ROLLOUT  # one run's files only
