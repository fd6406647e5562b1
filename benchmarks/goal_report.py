"""The one way a benchmark reports a goal of SPEC §9 to ``make bench``'s closing table.

A bench script measures, then calls, once per goal it measures::

    from goal_report import record_goal

    record_goal("T_P for 1,000 candidates x 6 oscillators, 2 s horizon, one core",
                measured=7.9, unit="ms", limit=10.0, comparison="<=")

A timed goal also names a reference measured in the same run (SPEC §9: machines differ,
ratios travel)::

    record_goal("T_P ...", measured=33.0, unit="ms", limit=10.0, comparison="<=",
                reference=1650.0, reference_name="numpy float64 reference",
                ratio_limit=0.025)

Each call writes one JSON file ``<out>/<slug of name>.json`` holding ``goal``,
``measured``, ``unit``, ``limit``, ``comparison``, ``met_absolute`` (``measured`` against
``limit``), ``reference``, ``reference_name``, ``ratio`` (``measured / reference``),
``ratio_limit``, ``met_ratio`` (``ratio`` against ``ratio_limit``, the same comparison;
``None`` without a reference), ``met`` (the ratio's verdict when there is a reference,
else the absolute one) and ``source`` (the script), where ``<out>`` is
``$GAITGRAPH_BENCH_OUT`` or ``benchmarks/out/`` (gitignored).
``benchmarks/goals.py`` prints every recorded goal as one table and exits 1 when one is
missed. Rules (docs/testing.md): the figure is measured in this run (memory by
tracemalloc or the process's RSS, never from a formula), and both sides of a ratio are
measured in the same run. Re-running one script replaces its own goals' files.

The scripts import this file as a sibling (``python benchmarks/bench_x.py`` puts
``benchmarks/`` first on ``sys.path``).
"""

from __future__ import annotations

import json
import math
import os
import re
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "COMPARISONS",
    "goal_met",
    "machine_speed",
    "output_dir",
    "peak_memory_mb",
    "record_goal",
]

#: comparison -> whether ``measured`` meets ``limit``
COMPARISONS = {
    "<=": lambda measured, limit: measured <= limit,
    ">=": lambda measured, limit: measured >= limit,
}
OUT_VARIABLE = "GAITGRAPH_BENCH_OUT"


def output_dir() -> Path:
    """Where goal files go: ``$GAITGRAPH_BENCH_OUT`` or ``benchmarks/out``."""
    default = Path(__file__).resolve().parent / "out"
    return Path(os.environ.get(OUT_VARIABLE, default))


def goal_met(measured: float, limit: float, comparison: str) -> bool:
    """Whether ``measured`` meets the goal; a NaN measurement never does."""
    if comparison not in COMPARISONS:
        raise ValueError(f"comparison must be one of {sorted(COMPARISONS)}, got {comparison!r}")
    return math.isfinite(measured) and bool(COMPARISONS[comparison](measured, limit))


def record_goal(
    name: str,
    measured: float,
    unit: str,
    limit: float,
    comparison: str,
    *,
    reference: float | None = None,
    reference_name: str | None = None,
    ratio_limit: float | None = None,
) -> dict:
    """Write the goal ``name`` with its measured figure; returns the record written.

    ``name`` names the goal as SPEC §9 does (a row and column of its table); ``unit`` is
    the unit of both ``measured`` and ``limit`` (e.g. ``"ms"``, ``"MB"``, ``"x real
    time"``, ``"%"``); ``comparison`` is ``"<="`` (at most) or ``">="`` (at least).
    ``reference`` is the figure of ``reference_name`` measured in the same run, in
    ``unit``; ``ratio_limit`` is what ``measured / reference`` must meet under the same
    ``comparison`` (what ``limit`` meant on the reference machine, docs/testing.md). All
    three come together; with them the ratio decides ``met``.
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    measured, limit = float(measured), float(limit)
    if not math.isfinite(limit):
        raise ValueError(f"limit must be finite, got {limit!r}")
    given = [reference is not None, reference_name is not None, ratio_limit is not None]
    if any(given) and not all(given):
        raise ValueError(
            "reference, reference_name and ratio_limit must be given together, got "
            f"reference={reference!r}, reference_name={reference_name!r}, "
            f"ratio_limit={ratio_limit!r}"
        )
    met_absolute = goal_met(measured, limit, comparison)
    ratio = met_ratio = None
    if reference is not None:
        reference, ratio_limit = float(reference), float(ratio_limit)
        if not (math.isfinite(ratio_limit) and ratio_limit > 0):
            raise ValueError(f"ratio_limit must be a positive finite number, got {ratio_limit!r}")
        if not str(reference_name).strip():
            raise ValueError(f"reference_name must be a non-empty string, got {reference_name!r}")
        # a reference that is zero, negative or NaN gives no ratio: the goal is not met
        ratio = measured / reference if math.isfinite(reference) and reference > 0 else math.nan
        met_ratio = goal_met(ratio, ratio_limit, comparison)
    record = {
        "goal": name,
        "measured": measured if math.isfinite(measured) else None,
        "unit": str(unit),
        "limit": limit,
        "comparison": comparison,
        "met_absolute": met_absolute,
        "reference": reference if reference is None or math.isfinite(reference) else None,
        "reference_name": None if reference_name is None else str(reference_name),
        "ratio": ratio if ratio is None or math.isfinite(ratio) else None,
        "ratio_limit": ratio_limit,
        "met_ratio": met_ratio,
        "met": met_absolute if met_ratio is None else met_ratio,
        "source": Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python",
    }
    out = output_dir()
    out.mkdir(parents=True, exist_ok=True)
    slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:80]
    tmp = out / f".{slug}.json.tmp"
    tmp.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    tmp.replace(out / f"{slug}.json")
    return record


def _status_kb(field: str) -> float:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith(field + ":"):
                return float(line.split()[1])
    return math.nan


def peak_memory_mb(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """``(fn(), traced MB, RSS growth MB)``: the memory one call of ``fn`` needed.

    Traced: the peak of Python and numpy allocations during the call (tracemalloc).
    RSS growth: the process's peak resident set during the call above its resident set
    before it (Linux: the peak is reset through ``/proc/self/clear_refs``), which also
    sees allocations tracemalloc cannot (compiled kernels, torch); NaN where the peak
    cannot be reset. Call ``fn`` once before, so that one-time costs (JIT, caches) are
    not counted.
    """
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as f:
            f.write("5")  # reset VmHWM to the current RSS
        rss_before = _status_kb("VmRSS")
    except OSError:
        rss_before = math.nan
    tracemalloc.start()
    try:
        result = fn()
        _, traced = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    growth_kb = _status_kb("VmHWM") - rss_before
    return result, traced / 1e6, max(growth_kb, 0.0) * 1024 / 1e6


def _median_s(fn: Callable[[], Any], repeats: int) -> tuple[float, float]:
    cpus, walls = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        fn()
        cpus.append(time.thread_time() - c0)
        walls.append(time.perf_counter() - w0)
    return statistics.median(cpus), statistics.median(walls)


def _python_workload() -> int:
    # integer arithmetic, a dict and a list: the interpreter's own speed
    counts: dict[int, int] = {}
    for i in range(300_000):
        key = (i * 7919) % 1013
        counts[key] = counts.get(key, 0) + 1
    return sum(sorted(counts.values()))


def _numpy_workload() -> float:
    import numpy as np

    # one core's numpy: sort, elementwise maths and a reduction (no BLAS, whose threads vary)
    x = np.random.default_rng(0).random(1_000_000)
    return float(np.sort(x)[::1000].sum() + np.sqrt(np.exp(-x)).sum())


def machine_speed(repeats: int = 5) -> dict[str, float]:
    """Seconds of two fixed workloads in this process, median of ``repeats``: ``python``
    (pure Python) and ``numpy`` (one core), the thread's CPU time (as the speed goals are
    timed), and ``python_wall`` / ``numpy_wall``. Smaller is faster; two machines' goal
    tables compare through these."""
    python_cpu, python_wall = _median_s(_python_workload, repeats)
    numpy_cpu, numpy_wall = _median_s(_numpy_workload, repeats)
    return {
        "python": python_cpu,
        "numpy": numpy_cpu,
        "python_wall": python_wall,
        "numpy_wall": numpy_wall,
        "repeats": repeats,
    }
