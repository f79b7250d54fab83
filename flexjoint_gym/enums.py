"""String-valued enums that turn their values into members with a clear error."""

from __future__ import annotations

from enum import Enum
from typing import TypeVar

from flexjoint_gym.validation import check_enum

__all__ = ["ChoiceEnum"]

_E = TypeVar("_E", bound="ChoiceEnum")


class ChoiceEnum(str, Enum):
    """An enum of string choices: ``coerce`` accepts a member or its value, and a typo raises.

    The error (:func:`flexjoint_gym.validation.check_enum`) names the parameter, the valid
    values and the value given; it never picks another branch. The parameter is
    ``owner.name`` when both are given, else the class name in lower case.
    """

    @classmethod
    def coerce(cls: type[_E], value: _E | str, owner: str | None = None, name: str | None = None) -> _E:
        return check_enum(owner, name or cls.__name__.lower(), value, cls)
