"""Exercise 1 (solution): design α for a faster surface and predict the steady error.

Task: keep the paper's ε = 0.5, δ = 1, ρ = 1, D = 0.4 and choose the sliding surface
α = (p³, 3p², 3p) so that the steady |e1| on ``paper-regulation`` (d = 0.4 sin 3t) is below
1e-3 rad. Predict the error first, then measure it at 1 ms and at the env's 10 ms.

Prediction. Inside the layer σ' = −K σ + C d, K = Γ/ε + δ, C = k/I, so |σ| = C D / |K + 3j|;
on the surface (s + p)³ e1 = σ, so |e1| = |σ| / (9 + p²)^{3/2}. |e1| < 1e-3 needs
(9 + p²)^{3/2} > 1000 |σ|, i.e. p > √((1000 |σ|)^{2/3} − 9).

Run::

    python exercises/solutions/e1_faster_surface.py          # ~3 s
"""

from __future__ import annotations

import argparse
import math

from baselines.benchmark.conditions import get_condition
from baselines.benchmark.evaluation import evaluate
from baselines.controllers.smc import SlidingModeController

TARGET = 1e-3  # rad
OMEGA, D = 3.0, 0.4


def measure(p: float, dt: float):
    """The SMC with the surface (s + p)³ and the metrics (σ included) of paper-regulation at ``dt``."""
    alpha = (p**3, 3 * p**2, 3 * p)
    condition = get_condition("paper-regulation").with_env(dt=dt)
    episodes = evaluate(lambda env: SlidingModeController.for_env(env, alpha=alpha), condition, [0])
    return episodes.policy, episodes[0].metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="accepted for uniformity; the solution is already fast")
    parser.parse_args()
    smc = SlidingModeController()
    k_layer = smc.gamma / smc.epsilon + smc.delta
    sigma = (smc.params.k / smc.params.I) * D / abs(complex(k_layer, OMEGA))
    p_min = math.sqrt((sigma / TARGET) ** (2.0 / 3.0) - OMEGA**2)
    p = math.ceil(p_min * 2) / 2  # the next half-integer: a little margin
    print(f"K = Γ/ε + δ = {k_layer:.2f} /s, predicted |σ| = {sigma:.4f}")
    print(f"|e1| < {TARGET:g} rad needs p > {p_min:.3f} /s; choose p = {p:g}: α = ({p**3:g}, {3 * p**2:g}, {3 * p:g})")
    print(
        f"{'p':>5} {'dt [ms]':>8} {'|e1| predicted':>15} {'|e1| measured':>14} {'σ entry [s]':>12} "
        f"{'settling [s]':>13} {'peak |u|':>9}"
    )
    for pole in (3.0, p):
        e1_pred = sigma / (OMEGA**2 + pole**2) ** 1.5
        x0 = [0.3, 0.5, 0.3, 0.5]  # the paper's initial state
        sigma0 = float(SlidingModeController(alpha=(pole**3, 3 * pole**2, 3 * pole)).sliding_variable(x0, [0.0] * 5))
        print(f"p = {pole:g}: σ at the paper's x0 = {sigma0:.2f}")
        for dt in (0.001, 0.01):
            _, m = measure(pole, dt)
            print(
                f"{pole:>5g} {dt * 1e3:>8g} {e1_pred:>15.2e} {m.steady_amplitude:>14.2e} {m.sigma_entry_time:>12.2f} "
                f"{m.settling_time:>13.2f} {m.torque_peak:>9.2f}"
            )


if __name__ == "__main__":
    main()
