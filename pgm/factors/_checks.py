"""Checks shared by the factor kinds."""

from __future__ import annotations

from collections.abc import Sequence

from pgm.errors import SpecError

__all__ = ["check_names"]


def check_names(kind: str, name: object, scope: object, context: object) -> tuple:
    """Validate a factor's name, scope and context lists; return them as tuples."""
    if not isinstance(name, str) or not name:
        raise SpecError(f"{kind} factor: name must be a non-empty string, got {name!r}")
    for field, items in (("scope", scope), ("context", context)):
        if isinstance(items, (str, bytes)) or not isinstance(items, Sequence):
            raise SpecError(f"factor {name!r}: {field} must be a list of names, got {items!r}")
        if not all(isinstance(x, str) and x for x in items):
            raise SpecError(f"factor {name!r}: {field} must hold non-empty strings, got {items!r}")
        if len(set(items)) != len(items):
            raise SpecError(f"factor {name!r}: duplicate names in {field} {list(items)}")
    if not scope:
        raise SpecError(f"factor {name!r}: empty scope (needs at least one variable)")
    return name, tuple(scope), tuple(context)
