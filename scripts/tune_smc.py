"""Tune the SMC's gains for the environment's 10 ms control period, by a documented search.

Why: the paper's gains are designed in continuous time. Held over a 10 ms period, the torque
lags the equivalent control by half a period, σ drifts out of the boundary layer, and at 1 Hz
the steady error grows ~30-fold (ERRATA.md, "Sampled data"; docs/paper_reproduction.md).

What is searched (the law itself is unchanged: baselines.controllers.smc.SlidingModeController, sat):

* p, the triple pole of the sliding surface: α = (p³, 3p², 3p), so that on σ = 0 the error
  obeys (s + p)³ e1 = 0 (the paper: p = 3);
* ε, the boundary-layer width; δ, the proportional reaching gain; ρ, the reaching margin in
  Γ = βD + ρ (β and D are SlidingModeController's defaults: β = k/I + 0.1, D = 0.4 as in the
  paper). Inside the layer σ' = −K σ + C d with
  K = Γ/ε + δ; the discrete-time analysis of ERRATA.md keeps σ in the layer only while
  K·Ts < 2, so the grid spans K·Ts from ~0.1 to beyond 2.

Stage 1 is a full grid; stage 2 a random search (log-uniform perturbations) around the
best feasible grid points. Every candidate runs through the one evaluation
(:func:`baselines.benchmark.evaluation.evaluate`, the env at dt = 10 ms) on paper-regulation,
paper-tracking-0.5hz, paper-tracking-1hz and three seeds of the default ``tracking`` scenario.
The paper gains are ``baselines.controllers.smc.PAPER_GAINS``.

Objective (lower is better): the geometric mean over those episodes of
RMSE(e1, t ≥ 2 s) / the same for the paper gains. This window is the objective's own
(:data:`OBJECTIVE_FROM`): it counts the end of the transient as well as the steady error.
Constraints on every episode, relative to the paper gains on the same episode: no
termination; the steady RMSE (``e1_rmse_after``, over the package's steady window
t ≥ STEADY_FROM = 5 s) not larger (a gain set must not buy a fast transient with steady accuracy); RMS torque
≤ 1.2×; total variation of u per second (chattering) ≤ 2×; fraction of steps at the torque
limit ≤ the paper's + 0.01. (Ranking by the steady RMSE alone, tried first, picks a steep
surface, p ≈ 12, whose σ(x0) is so large that reaching takes seconds: its RMSE after 2 s is
worse than the paper's on regulation.)

The winner is then checked on held-out episodes (`tracking` seeds 100-119, the A = 0.5 rad
paper references) and at a 1 ms period.

Usage::

    python scripts/tune_smc.py --out docs/results           # ~1-2 min on 2 cores
    python scripts/tune_smc.py --out /tmp/tune --quick       # a coarse grid, seconds

Writes ``smc_tuning.json`` and ``smc_tuning.md`` in ``--out`` and prints the winning gains,
to be pasted into ``baselines.controllers.smc.TUNED_10MS_GAINS``.
"""

from __future__ import annotations

import argparse
import itertools
import math
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from baselines import results as result_files
from baselines.benchmark.conditions import Condition
from baselines.benchmark.evaluation import STEADY_FROM, evaluate
from baselines.benchmark.metrics import time_rms
from baselines.controllers.smc import PAPER_GAINS, SlidingModeController
from baselines.reporting import format_number
from flexjoint_gym.scenarios import paper_tracking

#: The paper's gains (PAPER_GAINS) as a candidate: α = (27, 27, 9) = (s + 3)³.
PAPER = {
    "p": PAPER_GAINS["alpha"][2] / 3.0,
    "epsilon": PAPER_GAINS["epsilon"],
    "delta": PAPER_GAINS["delta"],
    "rho": PAPER_GAINS["rho"],
}

GRID = {
    "p": [2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0],
    "epsilon": [0.25, 0.5, 1.0, 2.0, 4.0],
    "delta": [0.0, 1.0, 5.0, 10.0, 20.0, 40.0, 60.0, 80.0, 100.0, 130.0],
    "rho": [1.0, 20.0],
}
QUICK_GRID = {"p": [3.0, 5.0, 7.0], "epsilon": [0.5, 2.0], "delta": [1.0, 40.0, 80.0], "rho": [1.0]}

#: The objective's window [s]: the RMSE of e1 over t ≥ this (the end of the transient counts).
OBJECTIVE_FROM = 2.0
RMS_FACTOR = 1.2
TV_FACTOR = 2.0
SATURATION_SLACK = 0.01


def alpha_of(p: float) -> tuple[float, float, float]:
    """α = (p³, 3p², 3p): the surface polynomial (s + p)³."""
    return (p**3, 3.0 * p**2, 3.0 * p)


def gains_of(c: dict) -> dict:
    """Keyword arguments of SlidingModeController for a candidate {p, epsilon, delta, rho}."""
    return {"alpha": alpha_of(c["p"]), "epsilon": c["epsilon"], "delta": c["delta"], "rho": c["rho"]}


@dataclass(frozen=True)
class EpisodeSpec:
    """One tuning episode: a scenario (name or Scenario), a seed, and a label."""

    label: str
    scenario: object
    seed: int


def tuning_episodes(tracking_seeds: list[int]) -> list[EpisodeSpec]:
    eps = [
        EpisodeSpec("paper-regulation", "paper-regulation", 0),
        EpisodeSpec("paper-tracking-0.5hz", "paper-tracking-0.5hz", 0),
        EpisodeSpec("paper-tracking-1hz", "paper-tracking-1hz", 0),
    ]
    return eps + [EpisodeSpec(f"tracking/seed={s}", "tracking", s) for s in tracking_seeds]


def validation_episodes() -> list[EpisodeSpec]:
    eps = [
        EpisodeSpec("paper-tracking-0.5hz-A0.5", paper_tracking(0.5, amplitude=0.5), 0),
        EpisodeSpec("paper-tracking-1hz-A0.5", paper_tracking(1.0, amplitude=0.5), 0),
    ]
    return eps + [EpisodeSpec(f"tracking/seed={s}", "tracking", s) for s in range(100, 120)]


def _finite_or_inf(v: float) -> float:
    return v if math.isfinite(v) else math.inf


def episode_row(label: str, episode) -> dict:
    """The figures of one scored episode that the search and its report use."""
    m, traj = episode.metrics, episode.trajectory
    with np.errstate(all="ignore"):
        objective_rmse = time_rms(traj.t, traj.e1, OBJECTIVE_FROM)
    return {
        "episode": label,
        "e1_rmse_after": _finite_or_inf(m.e1_rmse_after),
        "objective_rmse": _finite_or_inf(objective_rmse),
        "steady_amplitude": m.steady_amplitude,
        "settling_time": m.settling_time,
        "torque_rms": m.torque_rms,
        "torque_peak": m.torque_peak,
        "torque_tv_rate": m.torque_tv_rate,
        "saturation_fraction": m.saturation_fraction,
        "terminated": episode.diverged,
        "sigma_stays": m.sigma_stays,
        "sigma_inside_fraction": m.sigma_inside_fraction,
    }


class Evaluator:
    """Scores a candidate on a fixed list of episodes at control period ``dt``, through evaluate."""

    def __init__(self, episodes: list[EpisodeSpec], dt: float):
        self.episodes = episodes
        self.dt = dt
        groups: dict[int, tuple[Condition, list[int]]] = {}
        for i, ep in enumerate(episodes):
            key = hash(ep.scenario) if isinstance(ep.scenario, str) else id(ep.scenario)
            if key not in groups:
                groups[key] = (Condition(ep.label, ep.scenario).with_env(ep.label, dt=dt), [])
            groups[key][1].append(i)
        self._groups = list(groups.values())

    def run(self, candidate: dict) -> list[dict]:
        rows: list[dict | None] = [None] * len(self.episodes)
        gains = gains_of(candidate)
        for condition, indices in self._groups:
            seeds = [self.episodes[i].seed for i in indices]
            scored = evaluate(lambda env: SlidingModeController.for_env(env, **gains), condition, seeds, record=True)
            for i, episode in zip(indices, scored, strict=True):
                rows[i] = episode_row(self.episodes[i].label, episode)
        return rows


def score(rows: list[dict], baseline: list[dict]) -> dict:
    """Objective and constraint checks of a candidate's rows against the paper gains' rows."""
    ratios, worst_rms, worst_tv, violations = [], 0.0, 0.0, []
    for r, b in zip(rows, baseline, strict=True):
        ratio = r["objective_rmse"] / b["objective_rmse"]
        ratios.append(ratio if math.isfinite(ratio) else 1e12)
        if not r["e1_rmse_after"] <= b["e1_rmse_after"]:
            violations.append(f"{r['episode']}: steady RMSE ×{r['e1_rmse_after'] / b['e1_rmse_after']:.2f}")
        rms_ratio = r["torque_rms"] / b["torque_rms"]
        tv_ratio = r["torque_tv_rate"] / b["torque_tv_rate"]
        rms_ratio = rms_ratio if math.isfinite(rms_ratio) else math.inf
        tv_ratio = tv_ratio if math.isfinite(tv_ratio) else math.inf
        worst_rms, worst_tv = max(worst_rms, rms_ratio), max(worst_tv, tv_ratio)
        if r["terminated"]:
            violations.append(f"{r['episode']}: terminated")
        if rms_ratio > RMS_FACTOR:
            violations.append(f"{r['episode']}: RMS torque ×{rms_ratio:.2f}")
        if tv_ratio > TV_FACTOR:
            violations.append(f"{r['episode']}: TV ×{tv_ratio:.2f}")
        if r["saturation_fraction"] > b["saturation_fraction"] + SATURATION_SLACK:
            violations.append(f"{r['episode']}: at the torque limit {100 * r['saturation_fraction']:.1f}% of steps")
    objective = float(np.exp(np.mean(np.log(np.maximum(ratios, 1e-300)))))
    return {
        "objective": objective,
        "worst_rms_ratio": worst_rms,
        "worst_tv_ratio": worst_tv,
        "feasible": not violations,
        "violations": violations,
    }


def describe(c: dict, dt: float) -> dict:
    """The candidate with its derived gains: α, Γ, K = Γ/ε + δ and K·Ts."""
    smc = SlidingModeController(**gains_of(c))  # β and D: the controller's defaults (Table 1)
    k = smc.gamma / smc.epsilon + smc.delta
    return {**c, "alpha": list(smc.alpha), "Gamma": smc.gamma, "K": k, "K_Ts": k * dt}


def _round(c: dict) -> dict:
    """Gains rounded to 3 significant digits, so that the preset is short and exact."""
    return {k: float(f"{v:.3g}") for k, v in c.items()}


def random_neighbours(best: list[dict], n: int, rng: np.random.Generator) -> list[dict]:
    """n log-uniform perturbations (×/÷ 1.5; δ also ± 5) of the given candidates."""
    out = []
    for i in range(n):
        c = best[i % len(best)]
        new = {
            "p": c["p"] * math.exp(rng.uniform(-1, 1) * math.log(1.5)),
            "epsilon": c["epsilon"] * math.exp(rng.uniform(-1, 1) * math.log(1.5)),
            "delta": max(0.0, c["delta"] * math.exp(rng.uniform(-1, 1) * math.log(1.5)) + rng.uniform(-5, 5)),
            "rho": max(0.1, c["rho"] * math.exp(rng.uniform(-1, 1) * math.log(1.5))),
        }
        out.append(_round(new))
    return out


def _fmt(v: float, digits: int = 3) -> str:
    return format_number(v, digits)


def _summary(rows: list[dict]) -> dict:
    return {
        "mean_objective_rmse": float(np.mean([r["objective_rmse"] for r in rows])),
        "mean_steady_rmse": float(np.mean([r["e1_rmse_after"] for r in rows])),
        "max_steady_rmse": float(np.max([r["e1_rmse_after"] for r in rows])),
        "mean_torque_rms": float(np.mean([r["torque_rms"] for r in rows])),
        "mean_tv_rate": float(np.mean([r["torque_tv_rate"] for r in rows])),
        "terminated": int(sum(r["terminated"] for r in rows)),
    }


def markdown(report: dict) -> str:
    cfg = report["config"]
    lines = [
        "# SMC gains tuned for a 10 ms control period",
        "",
        f"Produced by `{cfg['command']}` ({cfg['n_candidates']} candidates, {cfg['seconds']:.0f} s).",
        "",
        f"Search: α = (p³, 3p², 3p), ε, δ, ρ (Γ = βD + ρ, β = {cfg['beta']:g}, D = {cfg['disturbance_bound']:g}); "
        "K = Γ/ε + δ is the decay rate of σ "
        f"inside the layer. Stage 1: the grid {cfg['grid']}; stage 2: {cfg['n_random']} random perturbations "
        f"of the best {cfg['n_seeds_for_random']} feasible grid points. Episodes (dt = {cfg['dt'] * 1e3:g} ms, through "
        f"`evaluate`): {', '.join(cfg['episodes'])}.",
        "",
        f"Objective: geometric mean over the episodes of RMSE(e1) over t ≥ {OBJECTIVE_FROM:g} s relative to the "
        f"paper gains (paper = 1). Constraints on every episode: no termination, steady RMSE(e1) over "
        f"t ≥ {STEADY_FROM:g} s not above the paper gains', RMS torque ≤ {RMS_FACTOR:g}× "
        f"and TV of u per second ≤ {TV_FACTOR:g}× the paper gains', torque-limit fraction ≤ paper's + "
        f"{SATURATION_SLACK:g}.",
        "",
        "## Paper gains and tuned gains",
        "",
        "| gains | α | ε | δ | ρ | Γ | K = Γ/ε + δ [1/s] | K·Ts | objective |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in ("paper", "tuned"):
        c = report[name]
        lines.append(
            f"| {name} | ({', '.join(_fmt(a, 4) for a in c['alpha'])}) | {_fmt(c['epsilon'])} | {_fmt(c['delta'])} "
            f"| {_fmt(c['rho'])} | {_fmt(c['Gamma'], 4)} | {_fmt(c['K'])} | {_fmt(c['K_Ts'])} "
            f"| {_fmt(c.get('objective', 1.0))} |"
        )
    lines += [
        "",
        "## Per episode, paper gains → tuned gains (dt = 10 ms)",
        "",
        f"| episode | steady RMSE e1, t ≥ {STEADY_FROM:g} s [rad] | RMSE e1, t ≥ {OBJECTIVE_FROM:g} s [rad] "
        "| steady amplitude [rad] | RMS torque [N·m] "
        "| TV of u [N·m/s] | σ stays in layer |",
        "|---|---|---|---|---|---|---|",
    ]
    for b, r in zip(report["paper"]["rows"], report["tuned"]["rows"], strict=True):
        lines.append(
            f"| {r['episode']} | {_fmt(b['e1_rmse_after'])} → {_fmt(r['e1_rmse_after'])} "
            f"| {_fmt(b['objective_rmse'])} → {_fmt(r['objective_rmse'])} "
            f"| {_fmt(b['steady_amplitude'])} → {_fmt(r['steady_amplitude'])} "
            f"| {_fmt(b['torque_rms'])} → {_fmt(r['torque_rms'])} "
            f"| {_fmt(b['torque_tv_rate'])} → {_fmt(r['torque_tv_rate'])} "
            f"| {b['sigma_stays']} → {r['sigma_stays']} |"
        )
    lines += [
        "",
        "## Held-out check",
        "",
        "Episodes not used in the search (`tracking` seeds 100-119 and the A = 0.5 rad paper references at "
        "0.5 and 1 Hz), and the same gains at a 1 ms period.",
        "",
        f"| set | gains | mean RMSE e1, t ≥ {OBJECTIVE_FROM:g} s [rad] | mean steady RMSE e1 [rad] "
        "| max steady RMSE e1 [rad] "
        "| mean RMS torque [N·m] | mean TV of u [N·m/s] | terminated |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for set_name, by_gains in report["validation"].items():
        for g, s in by_gains.items():
            lines.append(
                f"| {set_name} | {g} | {_fmt(s['mean_objective_rmse'])} | {_fmt(s['mean_steady_rmse'])} "
                f"| {_fmt(s['max_steady_rmse'])} "
                f"| {_fmt(s['mean_torque_rms'])} | {_fmt(s['mean_tv_rate'])} | {s['terminated']} |"
            )
    lines += [
        "",
        "## Search: the 25 best feasible candidates and the 10 best infeasible ones",
        "",
        "| rank | p | ε | δ | ρ | K·Ts | objective | worst RMS ratio | worst TV ratio | feasible |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    cands = report["candidates"]
    feasible = [c for c in cands if c["feasible"]][:25]
    infeasible = [c for c in cands if not c["feasible"]][:10]
    for i, c in enumerate(feasible + infeasible):
        rank = str(i + 1) if c["feasible"] else "–"
        lines.append(
            f"| {rank} | {_fmt(c['p'])} | {_fmt(c['epsilon'])} | {_fmt(c['delta'])} | {_fmt(c['rho'])} "
            f"| {_fmt(c['K_Ts'])} | {_fmt(c['objective'])} | {_fmt(c['worst_rms_ratio'])} "
            f"| {_fmt(c['worst_tv_ratio'])} | {'yes' if c['feasible'] else 'no: ' + '; '.join(c['violations'][:2])} |"
        )
    n_feasible = sum(c["feasible"] for c in cands)
    n_unstable = sum(any("terminated" in v for v in c["violations"]) for c in cands)
    lines += [
        "",
        f"{n_feasible} of {len(cands)} candidates are feasible; {n_unstable} terminate on some episode.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/results"), help="output directory")
    parser.add_argument("--dt", type=float, default=0.01, help="control period [s] (default 0.01)")
    parser.add_argument("--tracking-seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--n-random", type=int, default=160, help="stage-2 random candidates")
    parser.add_argument("--seed", type=int, default=0, help="seed of the stage-2 random search")
    parser.add_argument("--quick", action="store_true", help="coarse grid and few random candidates")
    args = parser.parse_args(argv)
    grid = QUICK_GRID if args.quick else GRID
    n_random = 8 if args.quick else args.n_random
    n_seeds_for_random = 5
    start = time.perf_counter()

    evaluator = Evaluator(tuning_episodes(args.tracking_seeds), args.dt)
    baseline = evaluator.run(PAPER)
    grid_cands = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    results: dict[tuple, dict] = {}

    def evaluate(cands: list[dict], desc: str) -> None:
        for c in tqdm(cands, desc=desc, unit="cand", file=sys.stderr, mininterval=1.0):
            key = tuple(sorted(c.items()))
            if key in results:
                continue
            rows = evaluator.run(c)
            results[key] = {**describe(c, args.dt), **score(rows, baseline), "rows": rows}

    evaluate(grid_cands, "grid")
    ranked = sorted(results.values(), key=lambda r: (not r["feasible"], r["objective"]))
    seeds = [{k: r[k] for k in ("p", "epsilon", "delta", "rho")} for r in ranked if r["feasible"]][:n_seeds_for_random]
    rng = np.random.default_rng(args.seed)
    if seeds:
        evaluate(random_neighbours(seeds, n_random, rng), "random")
    ranked = sorted(results.values(), key=lambda r: (not r["feasible"], r["objective"]))
    winner = ranked[0]
    if not winner["feasible"]:
        print("no feasible candidate; the paper gains stay", file=sys.stderr)
        winner = {**describe(PAPER, args.dt), **score(baseline, baseline), "rows": baseline}
    tuned = {k: winner[k] for k in ("p", "epsilon", "delta", "rho")}

    validation: dict[str, dict] = {}
    checks = [
        (f"held-out, dt = {args.dt * 1e3:g} ms", validation_episodes(), args.dt),
        ("tuning episodes, dt = 1 ms", tuning_episodes(args.tracking_seeds), 0.001),
        ("held-out, dt = 1 ms", validation_episodes(), 0.001),
    ]
    for name, episodes, dt in tqdm(checks, desc="validation", file=sys.stderr):
        ev = Evaluator(episodes, dt)
        validation[name] = {"paper": _summary(ev.run(PAPER)), "tuned": _summary(ev.run(tuned))}

    seconds = time.perf_counter() - start
    command = "python scripts/tune_smc.py" + (" " + " ".join(argv if argv is not None else sys.argv[1:])).rstrip()
    report = {
        "config": {
            "command": command,
            "dt": args.dt,
            "grid": grid,
            "n_random": n_random,
            "n_seeds_for_random": n_seeds_for_random,
            "random_seed": args.seed,
            "episodes": [ep.label for ep in evaluator.episodes],
            "objective_from": OBJECTIVE_FROM,
            "steady_from": STEADY_FROM,
            "beta": SlidingModeController().beta,
            "disturbance_bound": SlidingModeController().disturbance_bound,
            "constraints": {"rms_factor": RMS_FACTOR, "tv_factor": TV_FACTOR, "saturation_slack": SATURATION_SLACK},
            "n_candidates": len(results),
            "seconds": seconds,
            "python": platform.python_version(),
        },
        "paper": {**describe(PAPER, args.dt), "objective": 1.0, "rows": baseline},
        "tuned": {**describe(tuned, args.dt), "objective": winner["objective"], "rows": winner["rows"]},
        "validation": validation,
        # every candidate's gains and score; the per-episode rows only for the best 25
        "candidates": [c if i < 25 else {k: v for k, v in c.items() if k != "rows"} for i, c in enumerate(ranked)],
    }
    result_files.write_json(args.out / "smc_tuning.json", report, indent=1)
    result_files.write_atomic(args.out / "smc_tuning.md", markdown(report))
    print(f"wrote {args.out / 'smc_tuning.json'} and {args.out / 'smc_tuning.md'} in {seconds:.0f} s")
    print(f"objective {winner['objective']:.4g} (paper gains = 1)")
    print("TUNED_10MS_GAINS = dict(")
    print(f"    alpha={tuple(alpha_of(tuned['p']))},  # (s + {tuned['p']:g})³")
    for k in ("epsilon", "delta", "rho"):
        print(f"    {k}={tuned[k]!r},")
    print(")")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
