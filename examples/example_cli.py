"""The command line every example shares: ``--fast`` and ``--out``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent


def example_parser(doc: str, name: str) -> argparse.ArgumentParser:
    """A parser with ``--fast`` (also ``FLEXJOINT_FAST=1``) and ``--out`` (default ``examples/out/<name>``)."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--fast",
        action="store_true",
        default=os.environ.get("FLEXJOINT_FAST") == "1",
        help="a few seconds (also FLEXJOINT_FAST=1)",
    )
    p.add_argument("--out", type=Path, default=EXAMPLES / "out" / name, help="output folder")
    return p
