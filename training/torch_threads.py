"""Run a block of torch work on one intra-op thread.

The factor networks are tiny (at most a few thousand weights, a few hundred rows): a
second intra-op thread gives them no speed, and its spin-waiting between operations cost
18x the CPU of one thread for a sequential cross-validation on the loaded 2-core machine
(docs/training.md, "CPU cost of a fit"). Results do not depend on the count (the
per-row sums of these sizes are not split between threads; tested bit for bit in
``benchmarks/bench_fit.py``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch

__all__ = ["one_thread"]


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Torch on one intra-op thread inside the block; the caller's count restored after
    (``torch.set_num_threads`` is process-wide)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)
