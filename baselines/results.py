"""Writing results safely: every file through a temporary file and ``os.replace``.

A long run never leaves a half-written result: a reader sees the old file or the new
one, and an interrupted write leaves no temporary file behind. Figures go through the same
path (:func:`baselines.reporting.save_figure`).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def replace_atomic(path: Path, write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)``, then move the temporary file onto ``path``.

    The file gets the usual mode (0666 less the umask), not ``mkstemp``'s private 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` (text or bytes) to ``path`` atomically, synced to disk."""

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())

    replace_atomic(path, write)


def json_safe(obj: Any) -> Any:
    """``obj`` with numpy scalars made Python ones and non-finite floats made ``None``."""
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def write_json(path: Path, obj: Any, indent: int = 2) -> None:
    """``json_safe(obj)`` as strict JSON (no NaN tokens), written atomically."""
    write_atomic(path, json.dumps(json_safe(obj), indent=indent, allow_nan=False) + "\n")
