"""A training run's folder: the marker, the manifest and the checkpoints.

::

    config.json        the run's arguments and hyperparameters (written first: it marks a run)
    checkpoint/        the last checkpoint: model.zip, replay_buffer.pkl (off-policy),
                       vecnormalize.pkl (with normalize), state.json (steps done, wall time);
                       every file replaced atomically, state.json last
    tb/                TensorBoard logs, if tensorboard is installed
    model.zip          the final model, or with SelectBest the selected one
    best/, selection.json, final_model.zip
                       with SelectBest: the best checkpoint so far, the validation history,
                       and the final model
    resumed.json       one line per ``--resume``: its command and the step it went on from
    manifest.json      written last: its presence marks a finished run

A finished run is never overwritten unless asked (``force``); an unfinished one is continued
with ``resume``.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from baselines.results import replace_atomic, write_atomic
from baselines.rl.hyperparams import RunError

__all__ = ["RunConfig", "RunFolder"]


@dataclass(frozen=True)
class RunConfig:
    """What a run was asked to do (``config.json``)."""

    algo: str
    scenario: str
    seed: int
    timesteps: int
    checkpoint_every: int
    hyperparams: dict
    command: str = ""  # the command that started the run


class RunFolder:
    """The files of one run in ``path``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.checkpoint = self.path / "checkpoint"

    # -- the marker and the manifest ---------------------------------------------------------
    @property
    def finished(self) -> bool:
        return (self.path / "manifest.json").is_file()

    def start(self, config: RunConfig, *, force: bool = False) -> None:
        """Begin a new run: refuse a run in the way (unless ``force``), then write ``config.json``."""
        if self.path.exists() and not self.path.is_dir():
            raise RunError(f"{self.path} is a file, not a run folder")
        if self.path.exists() and any(self.path.iterdir()):
            if not force:
                what = "a finished run" if self.finished else "an unfinished run (continue it with --resume)"
                raise RunError(f"{self.path} already holds {what}; pass --force to replace it")
            shutil.rmtree(self.path)
        write_atomic(self.path / "config.json", json.dumps(asdict(config), indent=2))

    def resume(self) -> RunConfig:
        """The config of the unfinished run to continue."""
        if not (self.path / "config.json").is_file():
            raise RunError(f"--resume: {self.path} holds no run (no config.json)")
        if self.finished:
            raise RunError(f"--resume: the run in {self.path} is already finished (manifest.json exists)")
        return RunConfig(**json.loads((self.path / "config.json").read_text()))

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        write_atomic(self.path / "manifest.json", json.dumps(manifest, indent=2))

    def resumed(self) -> list[dict[str, Any]]:
        path = self.path / "resumed.json"
        return json.loads(path.read_text()) if path.is_file() else []

    def note_resumed(self, command: str, from_step: int) -> None:
        log = [*self.resumed(), {"command": command, "from_step": int(from_step)}]
        write_atomic(self.path / "resumed.json", json.dumps(log, indent=2))

    # -- models and checkpoints --------------------------------------------------------------
    @property
    def tensorboard(self) -> str | None:
        try:
            import tensorboard  # noqa: F401
        except ImportError:
            return None
        return str(self.path / "tb")

    def save_model(self, model: Any) -> None:
        replace_atomic(self.path / "model.zip", model.save)

    def save_checkpoint(self, model: Any, wall_seconds: float) -> None:
        """Replace the checkpoint's files one by one, ``state.json`` last."""
        from stable_baselines3.common.vec_env import VecNormalize

        replace_atomic(self.checkpoint / "model.zip", model.save)
        if getattr(model, "replay_buffer", None) is not None:
            replace_atomic(self.checkpoint / "replay_buffer.pkl", model.save_replay_buffer)
        env = model.get_env()
        if isinstance(env, VecNormalize):
            replace_atomic(self.checkpoint / "vecnormalize.pkl", env.save)
        state = {"num_timesteps": int(model.num_timesteps), "wall_seconds": wall_seconds}
        write_atomic(self.checkpoint / "state.json", json.dumps(state))

    @property
    def has_checkpoint(self) -> bool:
        return (self.checkpoint / "state.json").is_file()

    def load_checkpoint(self, model_class: type, venv: Any) -> tuple[Any, Any, float]:
        """The checkpointed model on ``venv`` (its normalization statistics restored), the env, and
        the wall time so far. The model's own step count is the truth: state.json may lag it."""
        from stable_baselines3.common.vec_env import VecNormalize

        state = json.loads((self.checkpoint / "state.json").read_text())
        if (self.checkpoint / "vecnormalize.pkl").is_file() and isinstance(venv, VecNormalize):
            venv = VecNormalize.load(str(self.checkpoint / "vecnormalize.pkl"), venv.venv)
        model = model_class.load(
            self.checkpoint / "model.zip", env=venv, device="cpu", tensorboard_log=self.tensorboard
        )
        if (self.checkpoint / "replay_buffer.pkl").is_file():
            model.load_replay_buffer(self.checkpoint / "replay_buffer.pkl")
        return model, venv, float(state["wall_seconds"])
