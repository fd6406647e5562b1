"""How the CLI reports a user's mistake: one line on stderr, exit code 2, no traceback."""

from __future__ import annotations

import click

__all__ = ["UserError", "USER_ERRORS"]


class UserError(click.ClickException):
    """A mistake in what the user asked for (bad option, bad file, bad value)."""

    exit_code = 2


# Exceptions raised by the libraries for bad input. The libraries raise ValueError (or a
# subclass) naming the field and what was expected; the CLI turns them into one line.
USER_ERRORS: tuple[type[BaseException], ...] = (
    ValueError,
    FileNotFoundError,
    IsADirectoryError,
    NotADirectoryError,
    PermissionError,
)
