"""Tests of baselines.reporting: the one number formatter and the one figure saver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.reporting import MISSING, format_estimate, format_interval, format_number, save_figure


def test_format_number():
    assert format_number(0.000720293059789408) == "0.00072"
    assert format_number(18.494907976697675) == "18.5" and format_number(18.494907976697675, 5) == "18.495"
    assert format_number(np.float64(1234567.0)) == "1.23e+06"
    assert format_number(None) == format_number(math.nan) == MISSING == "–"
    assert format_number(True) == "yes" and format_number(np.bool_(False)) == "no"
    assert format_number(7) == "7" and format_number(np.int64(1000)) == "1000"
    assert format_number(math.inf) == "∞" and format_number(-math.inf) == "−∞"
    assert format_number(math.inf, infinite="never") == "never"


def test_format_interval():
    assert format_interval(0.25, 0.1, 0.4) == "0.25 [0.1, 0.4]"
    assert format_interval(math.nan, math.nan, math.nan) == format_interval(None, None, None) == MISSING


@pytest.mark.slow
def test_format_estimate_is_the_interval_or_the_iqm_alone():
    assert format_estimate({"iqm": 0.92912, "ci95": [0.90431, 0.95412]}) == "0.929 [0.904, 0.954]"
    assert format_estimate({"iqm": 0.0701, "ci95": None}) == "0.0701"  # a deterministic condition
    assert format_estimate({"iqm": float("nan"), "ci95": [0.1, 0.2]}) == MISSING


def test_save_figure_is_atomic_and_closes(tmp_path):
    plt = pytest.importorskip("matplotlib.pyplot")
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    path = save_figure(fig, tmp_path / "sub" / "f.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not plt.fignum_exists(fig.number)
    assert [p.name for p in path.parent.iterdir()] == ["f.png"]  # no temporary file left
