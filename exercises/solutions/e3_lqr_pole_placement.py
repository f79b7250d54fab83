"""Exercise 3 (solution): LQR and pole placement with python-control, predicted and measured.

Task: with ``flexjoint_gym.linearization.to_control_linear`` and python-control, design
(a) a continuous-time LQR, (b) a discrete-time LQR for the env's 10 ms (``c2d`` + ``dlqr``),
(c) pole placement at (s + 3)⁴ and (s + 6)⁴ (``acker``). Predict each design's steady |x1|
on ``paper-regulation`` from the linear closed loop's gain from d to x1 at 3 rad/s, then
measure it in the env, beside the SMC.

Prediction: x1 = G(s) d with G = C (sI − A + B K)⁻¹ E, E = [0, 0, 0, 1]ᵀ, so the steady
amplitude is 0.4 |G(3j)| (for the discrete design, |G_d(e^{3j Ts})|).

Run::

    python exercises/solutions/e3_lqr_pole_placement.py      # ~3 s
"""

from __future__ import annotations

import argparse

import control
import numpy as np

from baselines.benchmark.evaluation import evaluate
from baselines.controllers.policy import ObservationPolicy
from baselines.controllers.smc import TUNED_10MS_GAINS, SlidingModeController
from flexjoint_gym import FlexibleJointParams
from flexjoint_gym.linearization import to_control_linear

Q, R = np.diag([100.0, 1.0, 1.0, 0.1]), 0.01
TS, OMEGA, D = 0.01, 3.0, 0.4


class StateFeedback(ObservationPolicy):
    """u = −K x (regulation to the hanging equilibrium)."""

    def __init__(self, K, max_torque: float = 100.0):
        super().__init__(max_torque)
        self.K = np.asarray(K, dtype=float).reshape(4)

    def control(self, x, reference):
        return -np.asarray(x, dtype=float) @ self.K


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="accepted for uniformity; the solution is already fast")
    parser.parse_args()
    p = FlexibleJointParams()
    plant = to_control_linear(p, disturbance=True)  # inputs u, d; output x1
    A, B, E, C = plant.A, plant.B[:, :1], plant.B[:, 1:], plant.C
    plant_d = control.c2d(plant, TS)  # zero-order hold on u and d
    Ad, Bd, Ed = plant_d.A, plant_d.B[:, :1], plant_d.B[:, 1:]

    designs = {
        "LQR (continuous)": (control.lqr(A, B, Q, R)[0], False),
        "LQR (discrete, 10 ms)": (control.dlqr(Ad, Bd, Q, R)[0], True),
        "poles (s + 3)⁴": (control.acker(A, B, [-3.0] * 4), False),
        "poles (s + 6)⁴": (control.acker(A, B, [-6.0] * 4), False),
    }
    print(f"{'design':>24} {'K':>36} {'predicted |x1|':>15} {'measured':>10} {'peak |u|':>9}")
    for name, (K, discrete) in designs.items():
        K = np.asarray(K).reshape(1, 4)
        if discrete:
            g = control.ss(Ad - Bd @ K, Ed, C, 0, dt=TS)
            gain = abs(complex(g(np.exp(1j * OMEGA * TS))))
        else:
            gain = abs(complex(control.ss(A - B @ K, E, C, 0)(1j * OMEGA)))
        m = evaluate(StateFeedback(K), "paper-regulation", [0])[0].metrics
        print(
            f"{name:>24} {np.array2string(K[0], precision=1, suppress_small=True):>36} {D * gain:>15.2e} "
            f"{m.steady_amplitude:>10.2e} {m.torque_peak:>9.1f}"
        )
    for name, gains in (("SMC, paper gains", {}), ("SMC, tuned for 10 ms", TUNED_10MS_GAINS)):
        m = evaluate(SlidingModeController(p, **gains), "paper-regulation", [0])[0].metrics
        print(f"{name:>24} {'':>36} {'':>15} {m.steady_amplitude:>10.2e} {m.torque_peak:>9.1f}")


if __name__ == "__main__":
    main()
