"""Reading one top-level table of a TOML config file, with the CLI's errors.

The GA and RL configs (``[ga]``, ``[rl]``) are each one table in a file; a missing file,
a TOML syntax error and any other top-level table are refused with one line naming the
file (:class:`gaitgraph.errors.UserError`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gaitgraph.errors import UserError

__all__ = ["read_table"]


def read_table(path: str | Path, name: str) -> dict[str, Any]:
    """The table ``[name]`` of the TOML file ``path`` ({} when the file has none)."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    file = Path(path)
    if not file.is_file():
        raise UserError(f"--config: no such file: {file}")
    try:
        data = tomllib.loads(file.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise UserError(f"--config {file}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - {name})
    if unknown:
        raise UserError(f"--config {file}: unknown table [{unknown[0]}] (expected [{name}])")
    return dict(data.get(name, {}))
