"""Exact ancestral sampling, returning the most probable distinct samples.

The graph is turned into a chain of conditionals along the elimination order by
sum-product variable elimination (log-space), then ``num_samples`` joint samples are
drawn backwards from those conditionals with the Gumbel-max trick (numpy Generator,
seeded). The distinct samples are ranked by their total log-potential. At
``temperature`` T the samples follow p(x)^(1/T).

Guarantee: every returned assignment is exact-scored; the MAP is found with probability
1 − (1 − p(MAP))^num_samples. Cost: one sum-product pass (like ``exact`` with k = 1) plus
O(num_samples · n) for the draws.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from pgm.errors import SpecError
from pgm.graph import FactorGraph
from pgm.tables import LogTables, expand

__all__ = ["Sampler", "draw_samples"]


@dataclass(frozen=True)
class Sampler:
    """Seeded exact sampling.

    | option      | default | meaning                                      |
    |-------------|---------|----------------------------------------------|
    | num_samples | 1000    | joint samples drawn                          |
    | seed        | 0       | seeds numpy's Generator                      |
    | temperature | 1.0     | samples follow p^(1/T); > 0                  |
    """

    name: ClassVar[str] = "sample"
    num_samples: int = 1000
    seed: int = 0
    temperature: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.num_samples, int) or self.num_samples < 1:
            raise SpecError(f"backend 'sample': num_samples must be ≥ 1, got {self.num_samples!r}")
        if not self.temperature > 0:
            raise SpecError(f"backend 'sample': temperature must be > 0, got {self.temperature!r}")

    def search(
        self, graph: FactorGraph, tables: LogTables, top_k: int
    ) -> tuple[np.ndarray, dict[str, Any]]:
        rng = np.random.default_rng(self.seed)
        samples = draw_samples(
            tables, graph.elimination_order(), self.num_samples, rng, self.temperature
        )
        distinct = np.unique(samples, axis=0)
        return distinct, {"num_samples": self.num_samples, "distinct": int(distinct.shape[0])}


def draw_samples(
    tables: LogTables,
    order: tuple[int, ...],
    num: int,
    rng: np.random.Generator,
    temperature: float = 1.0,
) -> np.ndarray:
    """``num`` joint samples (value indices ``(num, n)``) from p(x)^(1/T) ∝ exp(Σ φ / T)."""
    n = len(tables.sizes)
    live: list[tuple[tuple[int, ...], np.ndarray]] = [
        (axes, t / temperature) for axes, t in zip(tables.axes, tables.tables)
    ]
    conditionals: list[tuple[int, tuple[int, ...], np.ndarray]] = []
    for v in order:
        bucket = [(a, t) for a, t in live if v in a]
        live = [(a, t) for a, t in live if v not in a]
        if not bucket:
            bucket = [((v,), np.zeros(tables.sizes[v]))]
        axes = tuple(sorted({i for a, _ in bucket for i in a}))
        combined = expand(bucket[0][1], bucket[0][0], axes)
        for a, t in bucket[1:]:
            combined = combined + expand(t, a, axes)
        j = axes.index(v)
        m = combined.max(axis=j, keepdims=True)
        message = (m + np.log(np.exp(combined - m).sum(axis=j, keepdims=True))).squeeze(j)
        others = axes[:j] + axes[j + 1 :]
        conditionals.append((v, others, np.moveaxis(combined, j, -1)))
        live.append((others, message))
    cfg = np.zeros((num, n), dtype=np.intp)
    for v, others, cond in reversed(conditionals):
        logits = cond[tuple(cfg[:, a] for a in others) + (slice(None),)]
        logits = np.broadcast_to(logits, (num, tables.sizes[v]))
        gumbel = -np.log(-np.log(rng.uniform(1e-300, 1.0, size=logits.shape)))
        cfg[:, v] = np.argmax(logits + gumbel, axis=1)
    return cfg
