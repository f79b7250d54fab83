"""Tests of flexjoint_gym.enums: a string choice becomes its member, a typo raises."""

from __future__ import annotations

import pytest

from flexjoint_gym.enums import ChoiceEnum


class Mode(ChoiceEnum):
    FAST = "fast"
    EXACT = "exact"


class Algo(ChoiceEnum):
    PPO = "ppo"


def test_coerce_accepts_members_and_values():
    assert Mode.coerce(Mode.FAST) is Mode.FAST
    assert Mode.coerce("exact") is Mode.EXACT
    assert Mode.EXACT == "exact" and isinstance(Mode.EXACT, str)


@pytest.mark.parametrize("typo", ["Fast", "fastt", "", None, 1])
def test_a_typo_raises_listing_the_values(typo):
    with pytest.raises(ValueError) as info:
        Mode.coerce(typo)
    assert str(info.value) == f"mode must be a Mode or one of 'fast', 'exact', got {typo!r}"


def test_the_message_names_the_owner_and_the_article_fits():
    with pytest.raises(ValueError, match=r"^Solver.mode must be a Mode or one of 'fast', 'exact', got 'x'$"):
        Mode.coerce("x", "Solver", "mode")
    with pytest.raises(ValueError, match=r"^algo must be an Algo or one of 'ppo', got 'a2c'$"):
        Algo.coerce("a2c")
