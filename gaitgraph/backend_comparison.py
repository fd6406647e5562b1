"""Inference backends measured against exact inference: the library behind
``gaitgraph compare-backends`` (and the timing of ``gaitgraph infer``).

Over N contexts drawn uniformly from per-input ranges (seeded), each backend's top-k is
compared with the exact top-k of the same context and evidence: top-1 agreement (the
same best assignment), top-k overlap (|backend's set ∩ exact's| / |exact's set|), the
top-1 regret (exact's best log-potential minus the backend's best, nats; mean and
largest), the median latency of one call (ms) and the fallbacks: contexts where the
backend found no assignment of positive probability and ``pgm.infer`` answered with
exact's (``stats["fallback"]``). Agreement, overlap and regret cover only the contexts
the backend answered itself (None when it answered none): crediting exact's answer to
the backend would hide that it found nothing; the latency covers all. A backend that
refuses the graph (ValueError, e.g. too large for its memory budget) gets its reason
instead of figures.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from gaitgraph.errors import UserError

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
    exact_options: Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """One row per ``(backend name, its options)`` of ``backends``, in order (see the
    module): ``backend``, ``options`` and either top1_agreement, topk_overlap
    (fractions), top1_regret, top1_regret_max (nats), median_ms (ms per call) and
    fallbacks (contexts), or ``error``. ``contexts``: input name → value, one dict per
    context; ``exact_options``: the reference's options (e.g. its memory budget).
    Raises :class:`UserError` when the reference itself cannot serve the graph.
    """
    import pgm

    evidence = dict(evidence or {})
    exact = pgm.make_backend("exact", **dict(exact_options or {}))
    try:
        references = [pgm.infer(graph, c, top_k, exact, evidence=evidence) for c in contexts]
    except pgm.MemoryBudgetError as exc:
        raise UserError(f"compare-backends: the reference (exact) cannot serve: {exc}") from None
    return [
        _compare_one(graph, name, options, contexts, references, top_k, evidence)
        for name, options in backends
    ]


def _compare_one(graph, name, options, contexts, references, top_k, evidence) -> dict[str, Any]:
    """The row of backend ``name`` against the references, context by context."""
    import numpy as np

    import pgm

    be = pgm.make_backend(name, **options)
    agree, overlap, regret, times = [], [], [], []
    fallbacks = 0
    row: dict[str, Any] = {"backend": name, "options": options}
    for c, ref in zip(contexts, references, strict=True):
        try:
            t0 = time.perf_counter()
            res = pgm.infer(graph, c, top_k, be, evidence=evidence)
            times.append((time.perf_counter() - t0) * 1e3)
        except ValueError as exc:
            row["error"] = " ".join(str(exc).split())
            return row
        if res.stats.get("fallback") is not None:
            fallbacks += 1
            continue
        agree.append(bool(np.array_equal(res.indices[0], ref.indices[0])))
        ref_set = {tuple(r) for r in ref.indices}
        overlap.append(len(ref_set & {tuple(r) for r in res.indices}) / len(ref_set))
        regret.append(float(ref.log_potentials[0] - res.log_potentials[0]))
    own = bool(agree)
    row.update(
        top1_agreement=float(np.mean(agree)) if own else None,
        topk_overlap=float(np.mean(overlap)) if own else None,
        top1_regret=float(np.mean(regret)) if own else None,
        top1_regret_max=float(np.max(regret)) if own else None,
        median_ms=float(np.median(times)),
        fallbacks=fallbacks,
    )
    return row
