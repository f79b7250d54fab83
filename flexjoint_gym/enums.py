"""String-valued enums that turn their values into members with a clear error."""

from __future__ import annotations

from enum import Enum
from typing import TypeVar

_E = TypeVar("_E", bound="ChoiceEnum")


class ChoiceEnum(str, Enum):
    """An enum of string choices: ``coerce`` accepts a member or its value, and a typo raises.

    The error names the parameter (the class name in lower case, unless ``_param_name``
    says otherwise), the valid values and the value given; it never picks another branch.
    """

    @classmethod
    def coerce(cls: type[_E], value: _E | str) -> _E:
        if isinstance(value, cls):
            return value
        for member in cls:
            if value == member.value:
                return member
        valid = ", ".join(repr(m.value) for m in cls)
        article = "an" if cls.__name__[0] in "AEIOU" else "a"
        raise ValueError(f"{cls.__name__.lower()} must be {article} {cls.__name__} or one of {valid}, got {value!r}")
