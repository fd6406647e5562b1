"""Inference backends measured against exact inference: the library behind
``gaitgraph compare-backends`` (and the timing of ``gaitgraph infer``).

Over N contexts drawn uniformly from per-input ranges (seeded), each backend's top-k is
compared with the exact top-k of the same context and evidence: top-1 agreement (the
same best assignment), top-k overlap (|backend's set ∩ exact's| / |exact's set|), the
top-1 regret (exact's best log-potential minus the backend's best, nats; mean and
largest) and the median latency of one call (ms). A backend that refuses the graph
(ValueError, e.g. too large for its memory budget) gets its reason instead of figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["compare_with_exact", "random_contexts", "timed_ms"]


def timed_ms(call: Callable[[], Any]) -> tuple[Any, float]:
    """``call()`` once untimed (first-call costs: compiling, caches), then once timed:
    its result and the wall time of the timed call (ms)."""
    call()
    t0 = time.perf_counter()
    result = call()
    return result, (time.perf_counter() - t0) * 1e3


def random_contexts(
    bounds: Mapping[str, tuple[float, float]], count: int, seed: int
) -> list[dict[str, float]]:
    """``count`` contexts, each input drawn uniformly from its (lo, hi) range, from one
    ``numpy`` generator seeded with ``seed`` (inputs drawn in the order of ``bounds``)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    return [
        {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in bounds.items()}
        for _ in range(count)
    ]


def compare_with_exact(
    graph,
    backends: Sequence[tuple[str, Mapping[str, Any]]],
    contexts: Sequence[Mapping[str, float]],
    top_k: int,
    evidence: Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """One row per ``(backend name, its options)`` of ``backends``, in order: ``backend``,
    ``options`` and either top1_agreement, topk_overlap (fractions), top1_regret,
    top1_regret_max (nats) and median_ms (ms per call), or ``error`` (why the backend
    cannot serve the graph). ``contexts``: input name → value, one dict per context."""
    import numpy as np

    import pgm

    evidence = dict(evidence or {})
    exact = pgm.make_backend("exact")
    references = [pgm.infer(graph, c, top_k, exact, evidence=evidence) for c in contexts]
    rows = []
    for name, options in backends:
        be = pgm.make_backend(name, **options)
        agree, overlap, regret, times = [], [], [], []
        error = None
        for c, ref in zip(contexts, references, strict=True):
            try:
                t0 = time.perf_counter()
                res = pgm.infer(graph, c, top_k, be, evidence=evidence)
                times.append((time.perf_counter() - t0) * 1e3)
            except ValueError as exc:
                error = " ".join(str(exc).split())
                break
            agree.append(bool(np.array_equal(res.indices[0], ref.indices[0])))
            ref_set = {tuple(r) for r in ref.indices}
            overlap.append(len(ref_set & {tuple(r) for r in res.indices}) / len(ref_set))
            regret.append(float(ref.log_potentials[0] - res.log_potentials[0]))
        row: dict[str, Any] = {"backend": name, "options": dict(options)}
        if error is not None:
            row["error"] = error
        else:
            row.update(
                top1_agreement=float(np.mean(agree)),
                topk_overlap=float(np.mean(overlap)),
                top1_regret=float(np.mean(regret)),
                top1_regret_max=float(np.max(regret)),
                median_ms=float(np.median(times)),
            )
        rows.append(row)
    return rows
