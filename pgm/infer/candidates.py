"""The result every backend returns: candidate assignments, best first."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pgm.graph import FactorGraph
from pgm.tables import LogTables
from pgm.variables import Value

__all__ = ["Candidates", "impossible_message", "rank"]


@dataclass(frozen=True, eq=False)
class Candidates:
    """Assignments best first.

    | field          | shape / type        | meaning                                       |
    |----------------|---------------------|-----------------------------------------------|
    | backend        | str                 | registry name of the backend                  |
    | assignments    | k dicts             | name → value of the unobserved variables,     |
    |                |                     | best first                                    |
    | indices        | (k, n) int          | value indices of all variables (observed ones |
    |                |                     | at their evidence), in declaration order      |
    | log_potentials | (k,)                | total log-potential (nats), non-increasing    |
    | probs          | (k,)                | softmax of log_potentials: normalised over    |
    |                |                     | the returned set only                         |
    | stats          | mapping             | backend statistics (times in ms, counts)      |
    | evidence       | mapping             | the observed variables, name → value          |
    """

    backend: str
    assignments: tuple[dict[str, Value], ...]
    indices: np.ndarray
    log_potentials: np.ndarray
    probs: np.ndarray
    stats: Mapping[str, Any] = field(default_factory=dict)
    evidence: Mapping[str, Value] = field(default_factory=dict)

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
    Assignments of probability zero (a ``-inf`` total) are dropped here, whatever the
    backend. ``tables`` may be conditioned on evidence (:meth:`LogTables.observe`): the
    observed columns of ``indices`` are then ignored and set to the evidence.
    """
    idx = np.array(indices, dtype=np.intp).reshape(-1, len(graph.variables))
    observed = tables.observed_set
    for v in observed:
        idx[:, v] = 0
    if idx.shape[0] <= 1:  # nothing to deduplicate or sort (exact's MAP)
        scores = tables.score(idx)
        keep = np.isfinite(scores)
        idx, scores = idx[keep], scores[keep]
        order = np.arange(idx.shape[0])[:top_k]
    elif tables.joint_size < 2**62:
        # C-order flat index: unique, and sorted exactly like the index tuples
        flat = np.ravel_multi_index(tuple(idx.T), tables.sizes) if idx.size else np.zeros(0, int)
        flat, first = np.unique(flat, return_index=True)
        idx = idx[first]
        scores = tables.score(idx)
        keep = np.isfinite(scores)
        idx, scores, flat = idx[keep], scores[keep], flat[keep]
        order = np.lexsort((flat, -scores))[:top_k]
    else:
        idx = np.unique(idx, axis=0)  # rows come back sorted like the index tuples
        scores = tables.score(idx)
        keep = np.isfinite(scores)
        idx, scores = idx[keep], scores[keep]
        # stable: equal scores keep the tuples' order (a lexsort over n keys costs ~n² memory)
        order = np.argsort(-scores, kind="stable")[:top_k]
    idx, scores = tables.full_indices(idx[order]), scores[order]
    if scores.size:
        z = np.exp(scores - scores[0])
        probs = z / z.sum()
    else:
        probs = scores.copy()
    free = [i for i in range(len(graph.variables)) if i not in observed]
    variables = graph.variables
    evidence = {variables[v].name: variables[v].values[i] for v, i in tables.observed}
    return Candidates(
        backend=backend,
        assignments=tuple(
            {variables[i].name: variables[i].values[int(row[i])] for i in free} for row in idx
        ),
        indices=idx,
        log_potentials=scores,
        probs=probs,
        stats=dict(stats),
        evidence=evidence,
    )


def impossible_message(graph: FactorGraph, tables: LogTables) -> str:
    """Why there is no answer: the evidence (or the graph) has probability zero."""
    if tables.observed:
        ev = {graph.variables[v].name: graph.variables[v].values[i] for v, i in tables.observed}
        return (
            f"the evidence {ev} has probability zero: every assignment of the other "
            f"variables meets a hard zero (a -inf log-potential)"
        )
    return (
        "the graph has no assignment of positive probability: every assignment meets "
        "a hard zero (a -inf log-potential)"
    )
