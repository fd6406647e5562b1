"""``--option`` values of the command line, read one way by every command.

``infer --option KEY=VALUE``, ``compare-backends --option BACKEND.KEY=VALUE`` and
``evaluate --option CONTROLLER.KEY=VALUE`` all read VALUE with :func:`parse_option_value`
and split the scoped form with :func:`split_scoped_option`.
"""

from __future__ import annotations

import json
from typing import Any

from gaitgraph.errors import UserError

__all__ = ["parse_option_value", "split_scoped_option"]


def parse_option_value(text: str) -> Any:
    """An int, else a float, else JSON (true/false, lists, tables, quoted strings), else
    the text itself."""
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def split_scoped_option(item: str, scope: str) -> tuple[str, str, str]:
    """``"NAME.KEY=VALUE"`` -> (NAME, KEY, VALUE text); ``scope`` names NAME in the error."""
    lhs, sep, text = item.partition("=")
    name, dot, key = lhs.partition(".")
    name, key = name.strip(), key.strip()
    if not sep or not dot or not name or not key:
        raise UserError(f"--option: expected {scope}.KEY=VALUE, got {item!r}")
    return name, key, text
