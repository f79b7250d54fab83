"""Atomic result files: a reader sees the old file or the new one, never half of one."""

import os
from pathlib import Path

import pytest

from baselines import results


def temporary_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if ".tmp" in p.name]


def test_write_atomic_replaces_or_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "sub" / "state.json"
    results.write_atomic(path, "old")
    results.write_atomic(path, b"new")
    assert path.read_bytes() == b"new" and os.stat(path).st_mode & 0o777 == 0o644

    def failing_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(results.os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        results.write_atomic(path, "newer")
    assert path.read_bytes() == b"new" and temporary_files(tmp_path) == []
    monkeypatch.undo()

    def interrupted_save(tmp: Path) -> None:  # an SB3 saver killed half-way through its file
        Path(tmp).write_bytes(b"half a zip")
        raise KeyboardInterrupt

    target = tmp_path / "model.zip"
    target.write_bytes(b"the last good checkpoint")
    with pytest.raises(KeyboardInterrupt):
        results.replace_atomic(target, interrupted_save)
    assert target.read_bytes() == b"the last good checkpoint" and temporary_files(tmp_path) == []
    results.replace_atomic(target, lambda tmp: Path(tmp).write_bytes(b"next"))
    assert target.read_bytes() == b"next" and temporary_files(tmp_path) == []


def test_json_is_strict_and_numpy_safe(tmp_path):
    import json
    import math

    import numpy as np

    path = tmp_path / "r.json"
    results.write_json(path, {"a": np.float64(1.5), "b": [math.inf, np.int64(3)], "c": math.nan, "d": np.bool_(True)})
    assert json.loads(path.read_text()) == {"a": 1.5, "b": [None, 3], "c": None, "d": True}
