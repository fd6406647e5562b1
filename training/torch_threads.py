"""Run a block of torch work on one intra-op thread.

The factor networks are tiny (at most a few thousand weights, a few hundred rows): a
second intra-op thread gives them no speed, and its spin-waiting between operations cost
9-16x the CPU of one thread for fig5's sequential cross-validation on the loaded 2-core
machine (docs/training.md, "Batched cross-validation and the CPU cost of a fit"). The
results did not depend on the count there (cv_loglik tables bit for bit equal,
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
