"""Weighted mini-bucket elimination: upper bounds on log Z and on the MAP value.

Variables are eliminated along the graph's min-fill order, as in exact elimination,
but a bucket whose tables would make a clique of more than ``ibound + 1`` variables (or
more than ``max_entries`` states) is split into *mini-buckets* (first fit, largest
scopes first), each eliminated on its own:

- sum (log Z): mini-bucket ``j`` of ``m`` sends ``w · log Σ_v exp(B_j / w)`` with the
  weight ``w = 1/m`` (a power sum). By Hölder's inequality
  ``Σ_v Π_j f_j ≤ Π_j (Σ_v f_j^{1/w_j})^{w_j}`` when ``Σ_j w_j = 1``, so every message
  bounds the exact one from above and the final constant is an **upper bound on log Z**
  (weights are uniform, not optimised);
- max (MAP): each mini-bucket sends ``max_v B_j``; ``max_v Σ_j B_j ≤ Σ_j max_v B_j`` makes
  the result an **upper bound on the MAP value** (the best total log-potential), and
  decoding backwards (each variable set to the best value of the sum of its mini-buckets
  given the variables decoded before it) gives an assignment whose score is a lower
  bound.

When no bucket is split (``ibound`` ≥ the induced width of the order, and the cliques
within ``max_entries``) both are exact and ``exact`` says so. Cost: time and memory
O(Π sizes of the largest mini-bucket) per bucket; with ``ibound = None`` only
``max_entries`` limits a mini-bucket, so the bound is exact whenever the exact
elimination fits in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pgm.errors import SpecError
from pgm.tables import LogTables, expand, logsumexp

__all__ = ["KINDS", "MiniBucketResult", "mini_bucket", "partition_bucket"]

KINDS = ("sum", "max")


@dataclass(frozen=True, eq=False)
class MiniBucketResult:
    """A mini-bucket bound.

    | field         | type             | meaning                                         |
    |---------------|------------------|-------------------------------------------------|
    | kind          | "sum" or "max"   | bound on log Z, or on max_x Σ_f φ_f(x)          |
    | upper         | float            | the upper bound (nats)                          |
    | assignment    | (n,) int or None | max: the decoded assignment (value indices)     |
    | lower         | float or None    | max: its total log-potential (a lower bound)    |
    | exact         | bool             | no bucket was split: ``upper`` is exact         |
    | ibound        | int or None      | the i-bound used (None: entries limit only)     |
    | splits        | int              | buckets split into more than one mini-bucket    |
    | largest_table | int              | entries of the largest mini-bucket table        |
    """

    kind: str
    upper: float
    assignment: np.ndarray | None
    lower: float | None
    exact: bool
    ibound: int | None
    splits: int
    largest_table: int


def partition_bucket(
    bucket: list[tuple[tuple[int, ...], Any]],
    sizes: tuple[int, ...],
    ibound: int | None,
    max_entries: int,
) -> list[list[tuple[tuple[int, ...], Any]]]:
    """First fit of a bucket's items ``(axes, payload)`` (largest scope first, ties by
    axes) into mini-buckets of at most ``ibound + 1`` variables and ``max_entries``
    states; the payloads ride along (tables here, table or message ids in
    :mod:`pgm.infer.wmb`)."""
    groups: list[tuple[set[int], list]] = []
    for item in sorted(bucket, key=lambda it: (-len(it[0]), it[0])):
        for scope, members in groups:
            union = scope | set(item[0])
            fits = ibound is None or len(union) <= ibound + 1
            if fits and math.prod(sizes[a] for a in union) <= max_entries:
                scope |= set(item[0])
                members.append(item)
                break
        else:
            groups.append((set(item[0]), [item]))
    return [members for _, members in groups]


def mini_bucket(
    tables: LogTables,
    order: tuple[int, ...],
    *,
    kind: str = "sum",
    ibound: int | None = None,
    max_entries: int = 250_000_000,
) -> MiniBucketResult:
    """Weighted mini-bucket elimination of ``tables`` along ``order`` (all variables).

    ``ibound``: a mini-bucket spans at most ``ibound + 1`` variables (None: no limit but
    ``max_entries``, the states a mini-bucket table may have; 250 M ≈ 2 GB of float64).
    """
    if kind not in KINDS:
        raise SpecError(f"mini_bucket: kind must be one of {list(KINDS)}, got {kind!r}")
    if ibound is not None and (
        isinstance(ibound, bool) or not isinstance(ibound, int) or ibound < 1
    ):
        raise SpecError(f"mini_bucket: ibound must be a positive integer or None, got {ibound!r}")
    if isinstance(max_entries, bool) or not isinstance(max_entries, int) or max_entries < 1:
        raise SpecError(f"mini_bucket: max_entries must be a positive integer, got {max_entries!r}")
    sizes = tables.sizes
    live: list[tuple[tuple[int, ...], np.ndarray]] = []
    upper = 0.0
    for axes, t in zip(tables.axes, tables.tables):
        if axes:
            live.append((axes, np.asarray(t)))
        else:
            upper += float(t)
    kept: list[tuple[int, list[tuple[tuple[int, ...], np.ndarray]]]] = []  # for decoding
    splits, largest = 0, 1
    for v in order:
        bucket = [item for item in live if v in item[0]]
        live = [item for item in live if v not in item[0]]
        if not bucket:
            if kind == "sum":
                upper += math.log(sizes[v])
            kept.append((v, []))
            continue
        groups = partition_bucket(bucket, sizes, ibound, max_entries)
        splits += len(groups) > 1
        w = 1.0 / len(groups)
        combos = []
        for members in groups:
            axes = tuple(sorted(set().union(*(a for a, _ in members))))
            combined = np.zeros([sizes[a] for a in axes])
            for a, t in members:
                combined = combined + expand(t, a, axes)
            largest = max(largest, combined.size)
            j = axes.index(v)
            if kind == "sum":
                msg = w * logsumexp(combined / w, axis=j) if w != 1.0 else logsumexp(combined, j)
            else:
                msg = combined.max(axis=j)
            sep = axes[:j] + axes[j + 1 :]
            if sep:
                live.append((sep, msg))
            else:
                upper += float(msg)
            combos.append((axes, combined))
        kept.append((v, combos))
    for _axes, t in live:  # variables missing from the order: summed / maximised whole
        upper += float(logsumexp(t, axis=tuple(range(t.ndim))) if kind == "sum" else t.max())
    assignment = lower = None
    if kind == "max":
        assignment = _decode(kept, len(sizes))
        lower = float(tables.score(assignment[None])[0])
    return MiniBucketResult(
        kind, float(upper), assignment, lower, splits == 0, ibound, splits, int(largest)
    )


def _decode(kept: list, n: int) -> np.ndarray:
    """Backwards along the order: each variable to the best value of the sum of its
    mini-bucket tables at the values decoded so far (all their other variables come
    later in the order, so are decoded already)."""
    x = np.zeros(n, dtype=np.intp)
    for v, combos in reversed(kept):
        if not combos:
            continue
        local = 0.0
        for axes, combined in combos:
            idx = tuple(slice(None) if a == v else x[a] for a in axes)
            local = local + combined[idx]
        x[v] = int(np.argmax(local))
    return x
