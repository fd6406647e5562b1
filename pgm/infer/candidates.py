"""The result every backend returns: candidate assignments, best first."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pgm.graph import FactorGraph
from pgm.tables import LogTables
from pgm.variables import Value

__all__ = ["Candidates", "rank"]


@dataclass(frozen=True, eq=False)
class Candidates:
    """Assignments best first.

    | field          | shape / type        | meaning                                       |
    |----------------|---------------------|-----------------------------------------------|
    | backend        | str                 | registry name of the backend                  |
    | assignments    | k dicts             | name → value, best first                      |
    | indices        | (k, n) int          | value indices, variables in declaration order |
    | log_potentials | (k,)                | total log-potential (nats), non-increasing    |
    | probs          | (k,)                | softmax of log_potentials: normalised over    |
    |                |                     | the returned set only                         |
    | stats          | mapping             | backend statistics (times in ms, counts)      |
    """

    backend: str
    assignments: tuple[dict[str, Value], ...]
    indices: np.ndarray
    log_potentials: np.ndarray
    probs: np.ndarray
    stats: Mapping[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.assignments)

    @property
    def best(self) -> dict[str, Value]:
        """The top-1 assignment."""
        return self.assignments[0]

    def with_stats(self, **extra: Any) -> Candidates:
        """A copy with ``extra`` added to ``stats``."""
        return replace(self, stats={**self.stats, **extra})

    def to_dict(self) -> dict[str, Any]:
        """Plain data: backend, candidates (assignment, log_potential, prob), stats."""
        return {
            "backend": self.backend,
            "candidates": [
                {"assignment": dict(a), "log_potential": float(lp), "prob": float(p)}
                for a, lp, p in zip(self.assignments, self.log_potentials, self.probs)
            ],
            "stats": dict(self.stats),
        }


def rank(
    graph: FactorGraph,
    tables: LogTables,
    indices: np.ndarray,
    top_k: int,
    backend: str,
    stats: Mapping[str, Any],
) -> Candidates:
    """Deduplicate, rescore in one fixed order, sort and keep ``top_k``.

    Every backend ends here, so totals are bitwise comparable across backends and ties
    are broken the same way everywhere: higher log-potential first, then the
    lexicographically smaller value-index tuple (variables in declaration order).
    """
    idx = np.asarray(indices, dtype=np.intp).reshape(-1, len(graph.variables))
    if graph.joint_size < 2**62:
        # C-order flat index: unique, and sorted exactly like the index tuples
        flat = np.ravel_multi_index(tuple(idx.T), graph.sizes) if idx.size else np.zeros(0, int)
        flat, first = np.unique(flat, return_index=True)
        idx = idx[first]
        scores = tables.score(idx)
        keep = np.isfinite(scores)
        idx, scores, flat = idx[keep], scores[keep], flat[keep]
        order = np.lexsort((flat, -scores))[:top_k]
    else:
        idx = np.unique(idx, axis=0)
        scores = tables.score(idx)
        keep = np.isfinite(scores)
        idx, scores = idx[keep], scores[keep]
        order = np.lexsort([idx[:, j] for j in range(idx.shape[1] - 1, -1, -1)] + [-scores])
        order = order[:top_k]
    idx, scores = idx[order], scores[order]
    if scores.size:
        z = np.exp(scores - scores[0])
        probs = z / z.sum()
    else:
        probs = scores.copy()
    return Candidates(
        backend=backend,
        assignments=tuple(graph.assignment_of(row) for row in idx),
        indices=idx,
        log_potentials=scores,
        probs=probs,
        stats=dict(stats),
    )
