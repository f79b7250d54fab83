"""The three disjoint sets of episode seeds, defined in one place.

==============  ===========================  =====================================================
set             seeds                        used by
==============  ===========================  =====================================================
benchmark       0 ≤ s < 1,000,000            ``flexjoint compare`` (default: the first 100)
validation      1,000,000 ≤ s < 2,000,000    every choice: ``select_best``, the manifest's
                                             evaluation, SMC gain tuning, recipe and sweep search
training        s ≥ 2,000,000                every episode a training run draws
==============  ===========================  =====================================================

**Nothing is chosen on benchmark seeds**: no recipe, gain, threshold or checkpoint. A claim
the benchmark makes must therefore hold on any other benchmark seeds, e.g.
``flexjoint compare --seeds 5000:5100``.

A training run with seed s and n copies seeds copy i with :func:`training_seed` (s, i), so no
two runs (s < 2**32, n ≤ :data:`MAX_TRAINING_COPIES`) share a first episode, and no training
episode is a benchmark or validation episode. (Later episodes of a copy continue its stream.)
"""

from __future__ import annotations

from collections.abc import Sequence

from flexjoint_gym.enums import ChoiceEnum

__all__ = [
    "BENCHMARK_END",
    "MAX_TRAINING_COPIES",
    "TRAINING_START",
    "VALIDATION_END",
    "VALIDATION_START",
    "SeedSet",
    "benchmark_seeds",
    "parse_seeds",
    "seed_set",
    "training_seed",
    "validation_seeds",
]

BENCHMARK_END = 1_000_000
VALIDATION_START = 1_000_000
VALIDATION_END = 2_000_000
TRAINING_START = 2_000_000
#: The most env copies a training run may have (the stride between runs' seeds).
MAX_TRAINING_COPIES = 4096
#: Seeds of :func:`validation_seeds` for the manifest's evaluation start here, apart from
#: those of ``select_best`` (which start at VALIDATION_START).
MANIFEST_VALIDATION_OFFSET = 500_000
#: ``scripts/tune_smc.py`` chooses ``TUNED_10MS_GAINS`` on ``validation_seeds(n, offset=SMC_TUNING_OFFSET)``
#: and checks the winner on the held-out block ``validation_seeds(100, offset=SMC_TUNING_OFFSET + 10_000)``.
SMC_TUNING_OFFSET = 100_000


class SeedSet(ChoiceEnum):
    """Which of the three sets a seed belongs to."""

    BENCHMARK = "benchmark"
    VALIDATION = "validation"
    TRAINING = "training"


def seed_set(seed: int) -> SeedSet:
    """The set ``seed`` belongs to; ValueError for a negative seed."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"a seed must be an integer >= 0, got {seed!r}")
    if seed < BENCHMARK_END:
        return SeedSet.BENCHMARK
    return SeedSet.VALIDATION if seed < VALIDATION_END else SeedSet.TRAINING


def benchmark_seeds(n: int, start: int = 0) -> list[int]:
    """``n`` benchmark seeds from ``start``."""
    return _block("benchmark", n, start, 0, BENCHMARK_END)


def validation_seeds(n: int, offset: int = 0) -> list[int]:
    """``n`` validation seeds, ``VALIDATION_START + offset + i``."""
    return _block("validation", n, VALIDATION_START + offset, VALIDATION_START, VALIDATION_END)


def training_seed(run_seed: int, copy: int = 0) -> int:
    """The reset seed of copy ``copy`` of the training run with seed ``run_seed``."""
    if isinstance(run_seed, bool) or not isinstance(run_seed, int) or not 0 <= run_seed < 2**32:
        raise ValueError(f"the training seed must be an integer in [0, 2**32), got {run_seed!r}")
    if isinstance(copy, bool) or not isinstance(copy, int) or not 0 <= copy < MAX_TRAINING_COPIES:
        raise ValueError(f"a training run has at most {MAX_TRAINING_COPIES} copies (n_envs); copy {copy!r}")
    return TRAINING_START + run_seed * MAX_TRAINING_COPIES + copy


def _block(name: str, n: int, start: int, low: int, high: int) -> list[int]:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"the number of {name} seeds must be an integer >= 1, got {n!r}")
    if not low <= start or start + n > high:
        raise ValueError(f"{name} seeds must lie in [{low}, {high}), got {start}..{start + n - 1}")
    return list(range(start, start + n))


def parse_seeds(text: str) -> list[int]:
    """Seeds from the command line: a count ``N`` (seeds 0..N-1), a range ``A:B`` (B excluded) or
    a comma-separated list ``a,b,c``. ValueError, naming the form, for anything else or an empty set."""
    text = str(text).strip()
    forms = "a count N, a range A:B (B excluded) or a list a,b,c of integers >= 0"
    try:
        if ":" in text:
            a, b = (int(part) for part in text.split(":"))
            seeds = list(range(a, b))
        elif "," in text:
            seeds = [int(part) for part in text.split(",")]
        else:
            seeds = list(range(int(text)))
    except ValueError:
        raise ValueError(f"--seeds must be {forms}, got {text!r}") from None
    if not seeds or min(seeds) < 0:
        raise ValueError(f"--seeds must be {forms} giving at least one seed, got {text!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds lists a seed twice: {text!r}")
    return seeds


def check_distinct(seeds: Sequence[int]) -> None:
    """ValueError if a seed repeats (an episode counted twice)."""
    if len(set(seeds)) != len(seeds):
        raise ValueError("a seed is listed twice; each episode must be counted once")
