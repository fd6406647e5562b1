"""The one exception type of the package: a graph, spec, context or weights file is wrong."""

from __future__ import annotations

__all__ = ["SpecError"]


class SpecError(ValueError):
    """Bad input to ``pgm``: the message names the offending variable, factor, field or file."""
