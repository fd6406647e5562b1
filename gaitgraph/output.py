"""Printing results: human-readable text, or one JSON object on stdout with ``--json``."""

from __future__ import annotations

import json
import math
from typing import Any

import click

__all__ = ["emit_json", "json_option", "progress_bar", "to_jsonable"]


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


def progress_bar(**options: Any):
    """A tqdm bar for a command's progress (``options`` are tqdm's), drawn in this process.

    tqdm's default lock is a ``multiprocessing.RLock``: a named semaphore that an
    interrupted command, which leaves with ``os._exit`` (``gaitgraph.interrupts.exit_now``),
    never unlinks, so the resource tracker warned of a "leaked semaphore" after a Ctrl-C.
    The bars are only drawn by the main process (workers never print one), so a thread
    lock does the same job. (An interrupted ``train rl`` can still get that warning for
    the process pool's own queues, once an update has finished: harmless, the tracker
    unlinks them.)
    """
    import threading

    from tqdm import tqdm

    tqdm.set_lock(threading.RLock())
    return tqdm(**options)
