"""Fixtures of the CLI tests."""

from __future__ import annotations

import contextlib
import io

import pytest


def _run_main(*args: str) -> tuple[int, str, str]:
    from gaitgraph.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(list(args))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        else:
            code = 0
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="session")
def cli_main():
    """``cli_main(*args) -> (exit code, stdout, stderr)``: the console script's ``main`` run
    in this process (no seconds of importing torch per call, as a subprocess pays)."""
    return _run_main
