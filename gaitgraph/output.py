"""Printing results: human-readable text, or one JSON object on stdout with ``--json``."""

from __future__ import annotations

import json
import math
from typing import Any

import click

__all__ = ["emit_json", "json_option", "to_jsonable"]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and non-finite floats to plain JSON values."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):  # numpy arrays and scalars, torch tensors
        return to_jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def emit_json(obj: Any) -> None:
    """Write ``obj`` as exactly one JSON object (one line) on stdout."""
    click.echo(json.dumps(to_jsonable(obj), allow_nan=False))


json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print the result as one JSON object on stdout."
)
