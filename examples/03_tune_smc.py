"""03 · Tuning the sliding mode controller: α, ε, δ, Γ, and the control period.

What this teaches
-----------------
* **α sets the sliding surface.** With α = (p³, 3p², 3p), the error obeys (s + p)³ e1 = σ on
  the surface. Inside the boundary layer, σ' = −K σ + C d with K = Γ/ε + δ and C = k/I, so
  for d = D sin ωt the steady errors are predictable before any simulation:

      |σ| = C D / |K + jω|,        |e1| = |σ| / |(jω + p)³| = |σ| / (ω² + p²)^{3/2}.

  A faster surface (larger p) divides the error by (ω² + p²)^{3/2}; it costs a larger
  initial σ, a longer reaching phase and a larger transient torque.
* **ε and δ set the layer's rate K, and the control period limits it.** Sampled every Ts,
  the layer is σ_{k+1} ≈ (1 − K Ts) σ_k: it is stable only while K·Ts < 2. A thin layer
  (small ε) at 10 ms makes the SMC chatter.
* **Γ = βD + ρ must exceed C·D** (the disturbance's push on σ), or the reaching condition
  fails; the paper's β = k/I + 0.1 gives Γ = 41.04 > C·D = 40, with ρ = 1 of margin.

Run::

    python examples/03_tune_smc.py          # ~3 s
    python examples/03_tune_smc.py --fast   # ~2 s

Output in ``--out``: ``tune_smc.png`` (steady error against p: predicted and measured; the
layer against K·Ts).
"""

from __future__ import annotations

import argparse

import numpy as np
from example_cli import example_parser  # noqa: E402 - examples/example_cli.py, beside this script

from baselines.benchmark.conditions import get_condition
from baselines.benchmark.evaluation import evaluate
from baselines.controllers.smc import PAPER_GAINS, TUNED_10MS_GAINS, SlidingModeController
from baselines.reporting import pyplot, save_figure

OMEGA_D, D = 3.0, 0.4  # the paper's disturbance d = 0.4 sin 3t [rad/s²]


def parse_args() -> argparse.Namespace:
    p = example_parser(__doc__, "03_tune_smc")
    return p.parse_args()


def run(scenario: str, dt: float, seconds: float, **gains):
    """The SMC with the given gains and the metrics (σ included) of its episode, seed 0."""
    condition = get_condition(scenario).with_env(dt=dt, episode_seconds=seconds)
    episodes = evaluate(lambda env: SlidingModeController.for_env(env, **gains), condition, [0])
    return episodes.policy, episodes[0].metrics


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    seconds = 6.0 if args.fast else 10.0

    # A. The surface: α = (p³, 3p², 3p), paper ε, δ, ρ; regulation under d = 0.4 sin 3t at 1 ms.
    poles = (3.0, 6.0) if args.fast else (2.0, 3.0, 4.0, 6.0, 8.0, 10.0)
    print("A. surface (s + p)³, paper ε = 0.5, δ = 1, ρ = 1; paper-regulation at 1 ms")
    print(
        f"{'p':>5} {'α':>22} {'|σ| pred':>9} {'|σ| meas':>9} {'|e1| pred':>10} {'|e1| meas':>10} "
        f"{'settle [s]':>10} {'peak u':>7}"
    )
    rows_a = []
    for p in poles:
        alpha = (p**3, 3 * p**2, 3 * p)
        smc, m = run("paper-regulation", 0.001, seconds, alpha=alpha)
        k_layer = smc.gamma / smc.epsilon + smc.delta
        sigma_pred = (smc.params.k / smc.params.I) * D / abs(complex(k_layer, OMEGA_D))
        e1_pred = sigma_pred / (OMEGA_D**2 + p**2) ** 1.5
        rows_a.append((p, e1_pred, m.steady_amplitude))
        alpha_text = "(" + ", ".join(f"{a:.4g}" for a in alpha) + ")"
        print(
            f"{p:>5g} {alpha_text:>22} {sigma_pred:>9.3f} {m.sigma_steady_amplitude:>9.3f} {e1_pred:>10.2e} "
            f"{m.steady_amplitude:>10.2e} {m.settling_time:>10.2f} {m.torque_peak:>7.2f}"
        )

    # B. The layer: K = Γ/ε + δ against the control period; paper α, δ, ρ, ε varied, at 10 ms.
    dt = 0.01
    epsilons = (0.5, 0.15) if args.fast else (1.0, 0.5, 0.3, 0.22, 0.18, 0.15, 0.1)
    print(f"\nB. boundary layer ε at dt = {dt * 1e3:g} ms (paper α, δ, ρ): stable while K·Ts < 2")
    print(
        f"{'ε':>5} {'K [1/s]':>8} {'K·Ts':>6} {'σ stays':>8} {'in layer':>9} {'|e1| steady':>12} {'TV u [N·m/s]':>13}"
    )
    rows_b = []
    for eps in epsilons:
        smc, m = run("paper-regulation", dt, seconds, epsilon=eps)
        k_layer = smc.gamma / smc.epsilon + smc.delta
        rows_b.append((k_layer * dt, m.sigma_inside_fraction, m.torque_tv_rate))
        print(
            f"{eps:>5g} {k_layer:>8.1f} {k_layer * dt:>6.2f} {m.sigma_stays!s:>8} {m.sigma_inside_fraction:>9.2f} "
            f"{m.steady_amplitude:>12.2e} {m.torque_tv_rate:>13.1f}"
        )

    # C. Paper gains against the gains tuned for 10 ms (scripts/tune_smc.py), tracking 1 Hz.
    print("\nC. paper-tracking-1hz at 10 ms: the paper's gains and the gains tuned for 10 ms")
    for name, gains in (("paper", PAPER_GAINS), ("tuned for 10 ms", TUNED_10MS_GAINS)):
        smc, m = run("paper-tracking-1hz", dt, seconds, **gains)
        k_layer = smc.gamma / smc.epsilon + smc.delta
        print(
            f"  {name:>16}: Γ = {smc.gamma:.2f}, K·Ts = {k_layer * dt:.2f}, "
            f"steady |e1| = {m.steady_amplitude:.4f} rad, "
            f"σ in the layer {m.sigma_inside_fraction:.0%} of the time, RMS u = {m.torque_rms:.1f} N·m"
        )

    plt = pyplot()
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    p, pred, meas = np.array(rows_a).T
    ax_a.semilogy(p, pred, "k--", label="predicted: |σ| / (ω² + p²)$^{3/2}$, ω = 3 rad/s")
    ax_a.semilogy(p, meas, "o", label="measured, 1 ms")
    ax_a.set(
        xlabel="surface pole p [1/s]  (α = (p³, 3p², 3p))",
        ylabel="steady |e1| [rad]",
        title="A. a faster surface, a smaller error",
    )
    ax_a.legend()
    kts, inside, tv = np.array(rows_b).T
    ax_b.plot(kts, inside, "o-", label="fraction of time with |σ| < ε")
    ax_b.axvline(2.0, color="k", ls="--", label="K·Ts = 2")
    ax_b.set(
        xlabel="K·Ts  (K = Γ/ε + δ, Ts = 10 ms)",
        ylabel="fraction",
        ylim=(0, 1.45),
        title="B. a thin layer at 10 ms chatters",
    )
    ax_b.set_yticks(np.linspace(0.0, 1.0, 6))
    ax_tv = ax_b.twinx()
    ax_tv.semilogy(kts, tv, "s:", color="C3", label="total variation of u [N·m/s]")
    ax_tv.set_ylabel("total variation of u [N·m/s]", color="C3")
    ax_tv.set_ylim(0.5, 1000)
    handles = ax_b.get_legend_handles_labels()[0] + ax_tv.get_legend_handles_labels()[0]
    ax_tv.legend(handles=handles, loc="upper center", fontsize=8)
    save_figure(fig, args.out / "tune_smc.png")
    print(f"\nwrote {args.out}/tune_smc.png")


if __name__ == "__main__":
    main()
