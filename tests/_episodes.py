"""Hand-made scored episodes for the statistics and report tests (no env run)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from baselines.benchmark.compare import _episodes_csv
from baselines.benchmark.conditions import Condition
from baselines.benchmark.evaluation import Episode, Episodes
from baselines.benchmark.metrics import EpisodeMetrics

FIELDS = [f.name for f in dataclasses.fields(EpisodeMetrics)]


def episode(seed: int, e1_rmse: float, *, diverged: bool = False, lost: bool = False, **values) -> Episode:
    """An episode with every metric 1.0 (steady RMSE 0.01 rad) unless given; ``lost``: steady RMSE 0.5 rad."""
    fields = {name: 1.0 for name in FIELDS if not name.startswith("sigma")}
    fields.update(duration=10.0, n_steps=1000, terminated=diverged, e1_rmse=e1_rmse, e1_rmse_after=0.01)
    if lost:
        fields["e1_rmse_after"] = 0.5
    ret = values.pop("episode_return", -1.0)
    fields.update(values)
    return Episode(seed, EpisodeMetrics(**fields), ret)


def episodes(condition: str, *eps: Episode) -> Episodes:
    return Episodes(eps, Condition(condition))


def hand_results() -> dict[str, dict[str, list[Episodes]]]:
    """c1: "a" has the lowest RMSE but one diverged and one lost-track episode; b clearly beats c
    (each of b's episodes is 0.1 of c's on the same seed). c2: b and c, not separated (b is
    below c on some seeds and above on others). One run each."""
    a = [episode(s, e, settling_time=math.inf if s == 0 else 2.0 + s) for s, e in enumerate([0.1, 0.2, 0.3, 0.4])]
    a += [episode(4, 1e6, diverged=True, settling_time=math.inf), episode(5, 3.0, lost=True)]
    b1 = [episode(s, e, torque_rms=math.nan) for s, e in enumerate([0.5, 0.6, 0.7, 0.8, 0.9])]
    c1 = [episode(s, e) for s, e in enumerate([5.0, 6.0, 7.0, 8.0, 9.0])]
    b2 = [episode(s, e) for s, e in enumerate([1.0, 2.0, 3.0, 4.0, 5.0])]
    c2 = [episode(s, e) for s, e in enumerate([2.0, 1.0, 4.0, 3.0, 5.5])]
    return {
        "c1": {"a": [episodes("c1", *a)], "b": [episodes("c1", *b1)], "c": [episodes("c1", *c1)]},
        "c2": {"b": [episodes("c2", *b2)], "c": [episodes("c2", *c2)]},
    }


def write_csv(path: Path, rows: list[dict[str, str]]) -> Path:
    """Hand-made rows as an ``episodes.csv`` of ``flexjoint compare``, for the scripts that read one."""
    path.write_text(_episodes_csv(rows))
    return path
