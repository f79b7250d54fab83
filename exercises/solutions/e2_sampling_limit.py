"""Exercise 2 (solution): predict the control period at which σ leaves the boundary layer.

Task: sampled every Ts with u held, the layer's dynamics σ' = −K σ (K = Γ/ε + δ) become
σ_{k+1} ≈ (1 − K Ts) σ_k. Predict the largest Ts for which σ stays in the layer on
``paper-regulation`` with the paper's gains and with the gains tuned for 10 ms, then find it by
sweeping the env's ``dt``.

Prediction: |1 − K Ts| < 1, i.e. Ts < 2/K.

Run::

    python exercises/solutions/e2_sampling_limit.py          # ~5 s
    python exercises/solutions/e2_sampling_limit.py --fast   # ~2 s
"""

from __future__ import annotations

import argparse
import os

from baselines.benchmark.conditions import get_condition
from baselines.benchmark.evaluation import evaluate
from baselines.controllers.smc import PAPER_GAINS, TUNED_10MS_GAINS, SlidingModeController


def stays(dt: float, gains) -> tuple[bool, float]:
    """Whether σ stays in the layer on paper-regulation at period ``dt``, and the fraction it is inside."""
    condition = get_condition("paper-regulation").with_env(dt=dt)
    m = evaluate(lambda env: SlidingModeController.for_env(env, **gains), condition, [0])[0].metrics
    return bool(m.sigma_stays), m.sigma_inside_fraction


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fast", action="store_true", default=os.environ.get("FLEXJOINT_FAST") == "1")
    args = p.parse_args()
    periods_ms = (10, 20, 22, 26) if args.fast else (10, 14, 16, 18, 19, 20, 21, 22, 23, 24, 26)
    for name, gains in (("paper", PAPER_GAINS), ("tuned for 10 ms", TUNED_10MS_GAINS)):
        smc = SlidingModeController(**gains)
        k_layer = smc.gamma / smc.epsilon + smc.delta
        print(f"{name}: K = {k_layer:.1f} /s, predicted limit 2/K = {2e3 / k_layer:.1f} ms")
        cells = []
        for ms in periods_ms:
            ok, frac = stays(ms / 1e3, gains)
            cells.append(f"{ms} ms: {'stays' if ok else f'leaves ({frac:.0%} in)'}")
        print("   " + "; ".join(cells))


if __name__ == "__main__":
    main()
