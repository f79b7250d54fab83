"""Copy a finished training run's model and manifest into ``baselines/agents/<name>/``.

    python scripts/ship_agent.py runs/sac sac

Only ``model.zip`` and ``manifest.json`` are shipped (a few hundred kB); the checkpoint, the
replay buffer and the TensorBoard logs stay in the run folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from baselines.rl.agents import SHIPPED_DIR, Algo


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path, help="a finished run folder (holding manifest.json and model.zip)")
    parser.add_argument("name", help="the shipped agent's name, e.g. sac")
    args = parser.parse_args()
    manifest_path = args.run / "manifest.json"
    if not manifest_path.is_file() or not (args.run / "model.zip").is_file():
        print(f"ship_agent: {args.run} is not a finished run (no manifest.json or model.zip)", file=sys.stderr)
        return 2
    manifest = json.loads(manifest_path.read_text())
    Algo.parse(manifest["algo"])
    target = SHIPPED_DIR / args.name
    target.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(args.run / "model.zip", target / "model.zip")
    manifest["name"] = args.name
    (target / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    print(f"shipped {args.run} as {target} ({(target / 'model.zip').stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
