"""Exact top-k by max-product variable elimination with k-best lists.

Each intermediate factor keeps, for every configuration of its scope, the ``k`` best
partial scores (a trailing axis of length ≤ k, sorted, ``-inf`` padded) and back-pointers
to the entries that produced them. Variables are eliminated in the graph's min-fill order
(:meth:`FactorGraph.elimination_order`); the factors of a bucket are combined two at a
time, each product truncated to the ``k`` best (valid: the k best sums over independent
choices are among the k best of any partial sum), then the variable is maximised out.
Back-pointers are followed for all ``k`` results at once.

Cost: time and memory O(k · Σ bucket sizes · Π domain sizes of the largest induced
clique); on trees and chains the largest intermediate table is the largest factor times
``k``; the joint is never built.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from pgm.graph import FactorGraph
from pgm.tables import LogTables, expand

__all__ = ["Exact", "kbest_max_product"]


@dataclass(frozen=True)
class Exact:
    """Exact joint MAP and top-k on any graph (no options)."""

    name: ClassVar[str] = "exact"

    def search(
        self, graph: FactorGraph, tables: LogTables, top_k: int
    ) -> tuple[np.ndarray, dict[str, Any]]:
        order = graph.elimination_order()
        indices, largest = kbest_max_product(tables, order, top_k)
        return indices, {
            "elimination_order": [graph.variables[i].name for i in order],
            "largest_table": largest,  # peak intermediate array, entries
        }


class _Node:
    """An intermediate factor: values ``(sizes of axes..., K)`` plus how it was made."""

    __slots__ = ("values", "axes", "kind", "children", "bp", "var", "peak")

    def __init__(self, values, axes, kind="leaf", children=(), bp=None, var=-1):
        self.peak = values.size  # largest array built to make this node (entries)
        self.values = values
        self.axes = axes
        self.kind = kind
        self.children = children
        self.bp = bp
        self.var = var


def _top(values: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` largest entries along the last axis, sorted (stable), and their positions."""
    shape = values.shape
    flat = values.reshape(-1, shape[-1])
    pos = np.argsort(-flat, axis=1, kind="stable")[:, :k]
    top = flat[np.arange(flat.shape[0])[:, None], pos]
    return top.reshape(*shape[:-1], pos.shape[1]), pos.reshape(*shape[:-1], pos.shape[1])


def _product(a: _Node, b: _Node, k: int) -> _Node:
    ka, kb = a.values.shape[-1], b.values.shape[-1]
    axes = tuple(sorted(set(a.axes) | set(b.axes)))
    va, vb = expand(a.values, a.axes, axes), expand(b.values, b.axes, axes)
    if ka == 1 or kb == 1:
        return _Node(va + vb, axes, "add", (a, b))
    s = va[..., :, None] + vb[..., None, :]
    s = s.reshape(*s.shape[:-2], ka * kb)
    vals, pos = _top(s, k)
    node = _Node(vals, axes, "product", (a, b), (pos // kb, pos % kb))
    node.peak = s.size
    return node


def _maxout(c: _Node, v: int, k: int) -> _Node:
    shape = c.values.shape
    kc = shape[-1]
    j = c.axes.index(v)
    nd = len(c.axes)
    # bring v's axis next to the list axis, merge them, keep the k best
    perm = [i for i in range(nd) if i != j] + [j, nd]
    m = c.values.transpose(perm).reshape(*[shape[i] for i in perm[:-2]], shape[j] * kc)
    vals, pos = _top(m, k)
    axes = c.axes[:j] + c.axes[j + 1 :]
    return _Node(vals, axes, "max", (c,), (pos // kc, pos % kc), v)


def _trace(root: _Node, cfg: np.ndarray, slots: np.ndarray) -> None:
    """Fill ``cfg`` ``(K, n)`` with the assignments behind ``slots`` of ``root``."""
    stack = [(root, slots)]
    while stack:
        node, slots = stack.pop()
        if node.kind == "leaf":
            continue
        if node.kind == "add":
            a, b = node.children
            stack.append((a, slots if a.values.shape[-1] > 1 else np.zeros_like(slots)))
            stack.append((b, slots if b.values.shape[-1] > 1 else np.zeros_like(slots)))
            continue
        key = tuple(cfg[:, a] for a in node.axes) + (slots,)
        if node.kind == "product":
            a, b = node.children
            stack.append((a, node.bp[0][key]))
            stack.append((b, node.bp[1][key]))
        else:
            cfg[:, node.var] = node.bp[0][key]
            stack.append((node.children[0], node.bp[1][key]))


def kbest_max_product(tables: LogTables, order: tuple[int, ...], k: int) -> tuple[np.ndarray, int]:
    """The ``k`` best joint assignments (value indices ``(≤k, n)``) and the peak array size.

    The peak counts the entries of the largest array built, including a pairwise
    product before its truncation to ``k``.
    """
    n = len(tables.sizes)
    live = [_Node(t[..., None], axes) for axes, t in zip(tables.axes, tables.tables)]
    covered = {a for node in live for a in node.axes}
    for i in range(n):
        if i not in covered:
            live.append(_Node(np.zeros((tables.sizes[i], 1)), (i,)))
    largest = max(node.values.size for node in live)
    for v in order:
        bucket = [node for node in live if v in node.axes]
        live = [node for node in live if v not in node.axes]
        bucket.sort(key=lambda node: node.values.size)
        cur = bucket[0]
        for other in bucket[1:]:
            cur = _product(cur, other, k)
            largest = max(largest, cur.peak)
        largest = max(largest, cur.values.size)
        cur = _maxout(cur, v, k)
        live.append(cur)
    root = live[0]
    for other in live[1:]:
        root = _product(root, other, k)
        largest = max(largest, root.peak)
    scores = root.values.reshape(-1)
    slots = np.flatnonzero(np.isfinite(scores))
    cfg = np.zeros((slots.size, n), dtype=np.intp)
    _trace(root, cfg, slots)
    return cfg, int(largest)
