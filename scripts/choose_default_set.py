"""Choose the default run's agents from a validation report (the rule of baselines/benchmark/selection.py).

flexjoint compare --policies all --seeds 1700000:1700100 --no-plots --out results/validation
python scripts/choose_default_set.py results/validation/summary.json --json docs/results/default_set.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from baselines.benchmark.selection import candidates, choose
from baselines.inference.agents import read_manifest, shipped, shipped_runs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "summary", type=Path, help="summary.json of flexjoint compare --policies all on validation seeds"
    )
    parser.add_argument("--json", type=Path, default=None, help="write the candidates and the choice here")
    args = parser.parse_args()
    summary = json.loads(args.summary.read_text())
    manifests = {name: read_manifest(shipped_runs(folder)[0]) for name, folder in shipped().items()}
    cands = candidates(summary, manifests)
    chosen = choose(cands)
    print(f"{'recipe':24} {'algo':5} {'family':24} {'failed':>12} {'RMSE / lqr':>10}")
    for name, c in sorted(cands.items(), key=lambda nc: nc[1]["score"]):
        mark = "  <- default" if name in chosen else ("  (trained under a real arm's effects)" if c["effects"] else "")
        print(
            f"{name:24} {c['algo']:5} {c['family']:24} {c['failed']:>5} / {c['episodes']:<5} {c['score']:10.3f}{mark}"
        )
    print("default agents:", ", ".join(chosen))
    if args.json:
        seeds = json.loads((args.summary.parent / "run.json").read_text()).get("seeds")
        args.json.write_text(json.dumps({"seeds": seeds, "candidates": cands, "chosen": chosen}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
