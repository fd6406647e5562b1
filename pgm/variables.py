"""Discrete variables: a name and an ordered tuple of values."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from pgm.errors import SpecError

__all__ = ["Value", "Variable"]

Value = int | float | str
"""A value a variable can take: a number or a string (kept as given, in order)."""


@dataclass(frozen=True)
class Variable:
    """A discrete variable.

    | field  | meaning                                               |
    |--------|-------------------------------------------------------|
    | name   | unique name in its graph (non-empty string)           |
    | values | ordered, distinct values; index ``i`` is value ``i``  |
    """

    name: str
    values: tuple[Value, ...]

    def __init__(self, name: str, values: Sequence[Value]) -> None:
        if not isinstance(name, str) or not name:
            raise SpecError(f"variable name must be a non-empty string, got {name!r}")
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
            raise SpecError(
                f"variable {name!r}: values must be a list, got {type(values).__name__}"
            )
        vals = tuple(values)
        if not vals:
            raise SpecError(f"variable {name!r}: empty domain (needs at least one value)")
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, (int, float, str)):
                raise SpecError(f"variable {name!r}: value {v!r} is not a number or string")
            if isinstance(v, float) and not math.isfinite(v):
                raise SpecError(f"variable {name!r}: value {v!r} is not finite")
        if len(set(vals)) != len(vals):
            raise SpecError(f"variable {name!r}: duplicate values in {list(vals)}")
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "values", vals)

    @property
    def size(self) -> int:
        """Number of values."""
        return len(self.values)

    def index(self, value: Value) -> int:
        """Index of ``value`` (numbers compare by value: ``2`` finds ``2.0``)."""
        for i, v in enumerate(self.values):
            if v == value and isinstance(v, str) == isinstance(value, str):
                return i
        raise SpecError(f"variable {self.name!r}: {value!r} is not one of {list(self.values)}")
