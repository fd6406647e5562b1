"""The process settings a contraction runs under, set for the call and restored after.

Two settings of the process change how fast the contraction kernels run, neither what
they compute:

- **BLAS threads: one** (``threadpoolctl``). On a shared machine a multi-threaded BLAS
  on small matrices was up to 80× slower in our measurements (spinning threads
  descheduled), and one thread makes the sums' rounding the same on every machine.
- **No transparent huge pages for new arrays.** numpy asks the kernel
  (``madvise(MADV_HUGEPAGE)``) to back every array of 4 MB or more with 2 MB pages.
  Where the kernel's THP ``defrag`` setting is ``madvise`` (a common default) each such
  page fault may stall on direct memory compaction, and inside a virtual machine the
  host backs it besides. On the development machine (2 cores, a Firecracker VM) a cold
  DBN_12 marginals pass spent 3.0–5.2 s in the kernel with huge pages and 0.3 s
  without, for the same 0.9 s of user time (docs/pgm.md, "Exact MAR against pyAgrum").
  The contraction writes each intermediate once and walks it sequentially, so the
  larger pages buy no measurable TLB saving (user time equal within 5 %).

:func:`kernel_scope` sets both and puts back what it found, so code outside the call is
unaffected. numpy's switch (``numpy._core.multiarray._set_madvise_hugepage``, numpy ≥ 1.21;
``numpy.core`` before 2.0) is process-wide: another thread allocating during the call
also gets small pages (slower or faster, never different values).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["BLAS_THREADING_MIN", "kernel_scope"]


def _hugepage_switch():
    """numpy's huge-page switch (returns the previous setting), or None where absent."""
    try:
        from numpy._core import multiarray
    except ImportError:  # numpy < 2
        from numpy.core import multiarray  # type: ignore[no-redef]
    return getattr(multiarray, "_set_madvise_hugepage", None)


#: OpenBLAS runs a matrix product on one thread whatever its setting when m·n·k is below
#: 65,536 × 4 (its ``SMP_THRESHOLD_MIN`` × ``GEMM_MULTITHREAD_THRESHOLD``); a contraction
#: whose every step has fewer multiply-adds per batch entry skips the thread limit
BLAS_THREADING_MIN = 1 << 18


@contextmanager
def kernel_scope(limit_blas: bool = True) -> Iterator[None]:
    """Single-threaded BLAS (unless not ``limit_blas``) and no huge pages for new arrays,
    inside the ``with`` only. Limiting BLAS costs 0.5–3 ms a call (threadpoolctl reads
    every loaded library; the first call in a process is the slowest): pass
    ``limit_blas=False`` where no product reaches :data:`BLAS_THREADING_MIN`."""
    from threadpoolctl import threadpool_limits

    switch = _hugepage_switch()
    previous = switch(False) if switch is not None else None
    try:
        if limit_blas:
            with threadpool_limits(limits=1, user_api="blas"):
                yield
        else:
            yield
    finally:
        if switch is not None:
            switch(previous)
