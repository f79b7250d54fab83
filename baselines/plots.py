"""Figures of the benchmark: a bar chart per metric and a trajectory overlay (matplotlib, Agg)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.results import save_figure


def _pyplot():
    try:
        import matplotlib
    except ImportError as err:  # pragma: no cover
        raise ImportError('plots need matplotlib: pip install "flexjoint-gym[plot]"') from err
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    save_figure(fig, path)


def bar_charts(summary: dict[str, Any], metrics: Sequence[tuple[str, str]], out: Path) -> None:
    """``bars_<metric>.png``: per condition, one bar per policy (IQM) with its 95% CI."""
    plt = _pyplot()
    conditions = list(summary)
    policies = list(dict.fromkeys(p for c in conditions for p in summary[c] if not p.startswith("_")))
    width = 0.8 / max(1, len(policies))
    for key, label in metrics:
        fig, ax = plt.subplots(figsize=(max(8, 1.1 * len(conditions)), 4))
        for j, pol in enumerate(policies):
            xs, ys, lo, hi = [], [], [], []
            for i, cond in enumerate(conditions):
                entry = summary[cond].get(pol)
                if entry is None or not entry[key]["n"] or not math.isfinite(entry[key]["iqm"]):
                    continue
                m = entry[key]
                xs.append(i + (j - (len(policies) - 1) / 2) * width)
                ys.append(m["iqm"])
                lo.append(max(0.0, m["iqm"] - m["ci95"][0]))
                hi.append(max(0.0, m["ci95"][1] - m["iqm"]))
            ax.bar(xs, ys, width, yerr=[lo, hi], capsize=2, label=pol)
        ax.set_xticks(range(len(conditions)), conditions, rotation=30, ha="right")
        ax.set_ylabel(label)
        if key not in ("episode_return", "saturation_fraction", "settling_time"):
            ax.set_yscale("log")
        ax.set_title(f"{label}: IQM over seeds, 95% bootstrap CI (diverged episodes excluded)")
        ax.legend(fontsize=8, ncol=min(4, len(policies)))
        ax.grid(axis="y", alpha=0.3)
        _save(fig, out / f"bars_{key}.png")
        plt.close(fig)


def trajectory_overlay(trajectories: dict[str, Any], path: Path) -> None:
    """Link angle, tracking error and torque of every policy on one episode."""
    if not trajectories:
        return
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    first = next(iter(trajectories.values()))
    axes[0].plot(first.t, first.reference[:, 0], "k--", lw=1.5, label="reference xd")
    for name, tr in trajectories.items():
        axes[0].plot(tr.t, tr.state[:, 0], lw=1, label=name)
        axes[1].plot(tr.t, np.abs(tr.e1), lw=1, label=name)
        axes[2].plot(tr.t[:-1], tr.torque, lw=0.8, label=name)
    axes[0].set_ylabel("link angle x1 [rad]")
    axes[1].set_ylabel("|e1| = |x1 − xd| [rad]")
    axes[1].set_yscale("log")
    axes[2].set_ylabel("torque u [N·m]")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(fontsize=8, ncol=4)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("nominal tracking scenario, seed 0: every policy on the same episode")
    _save(fig, path)
    plt.close(fig)
