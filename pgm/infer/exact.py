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
from pgm.tables import LogTables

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
            "largest_table": largest,
        }


class _Node:
    """An intermediate factor: values ``(n-dim broadcast..., K)`` plus how it was made."""

    __slots__ = ("values", "scope", "kind", "children", "bp", "var")

    def __init__(self, values, scope, kind="leaf", children=(), bp=None, var=-1):
        self.values = values
        self.scope = scope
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
    scope = a.scope | b.scope
    if ka == 1 or kb == 1:
        return _Node(a.values + b.values, scope, "add", (a, b))
    s = a.values[..., :, None] + b.values[..., None, :]
    s = s.reshape(*s.shape[:-2], ka * kb)
    vals, pos = _top(s, k)
    return _Node(vals, scope, "product", (a, b), (pos // kb, pos % kb))


def _maxout(c: _Node, v: int, k: int) -> _Node:
    shape = c.values.shape
    kc = shape[-1]
    nd = len(shape) - 1
    # bring axis v next to the list axis, merge them, keep the k best
    perm = [i for i in range(nd) if i != v] + [v, nd]
    m = c.values.transpose(perm).reshape(*[shape[i] for i in perm[:-2]], shape[v] * kc)
    vals, pos = _top(m, k)
    out_shape = list(shape)
    out_shape[v] = 1
    out_shape[-1] = vals.shape[-1]
    vals = vals.reshape(out_shape)
    pos = pos.reshape(out_shape)
    return _Node(vals, c.scope - {v}, "max", (c,), (pos // kc, pos % kc), v)


def _key(arr: np.ndarray, cfg: np.ndarray, slots: np.ndarray) -> tuple:
    n = cfg.shape[1]
    return tuple(cfg[:, i] if arr.shape[i] > 1 else 0 for i in range(n)) + (slots,)


def _trace(node: _Node, cfg: np.ndarray, slots: np.ndarray) -> None:
    """Fill ``cfg`` ``(K, n)`` with the assignments behind ``slots`` of ``node``."""
    stack = [(node, slots)]
    while stack:
        node, slots = stack.pop()
        if node.kind == "leaf":
            continue
        if node.kind == "add":
            a, b = node.children
            sa = slots if a.values.shape[-1] > 1 else np.zeros_like(slots)
            sb = slots if b.values.shape[-1] > 1 else np.zeros_like(slots)
            stack.append((a, sa))
            stack.append((b, sb))
        elif node.kind == "product":
            a, b = node.children
            key = _key(node.bp[0], cfg, slots)
            stack.append((a, node.bp[0][key]))
            stack.append((b, node.bp[1][key]))
        else:
            key = _key(node.bp[0], cfg, slots)
            cfg[:, node.var] = node.bp[0][key]
            stack.append((node.children[0], node.bp[1][key]))


def kbest_max_product(tables: LogTables, order: tuple[int, ...], k: int) -> tuple[np.ndarray, int]:
    """The ``k`` best joint assignments (value indices ``(≤k, n)``) and the largest table size."""
    n = len(tables.sizes)
    live: list[_Node] = [
        _Node(t[..., None], frozenset(axes)) for axes, t in zip(tables.axes, tables.tables)
    ]
    covered = set().union(*(node.scope for node in live)) if live else set()
    for i in range(n):
        if i not in covered:
            shape = [1] * n
            shape[i] = tables.sizes[i]
            live.append(_Node(np.zeros((*shape, 1)), frozenset([i])))
    largest = max(node.values.size for node in live)
    for v in order:
        bucket = [node for node in live if v in node.scope]
        live = [node for node in live if v not in node.scope]
        bucket.sort(key=lambda node: node.values.size)
        cur = bucket[0]
        for other in bucket[1:]:
            cur = _product(cur, other, k)
            largest = max(largest, cur.values.size)
        cur = _maxout(cur, v, k)
        live.append(cur)
    root = live[0]
    for other in live[1:]:
        root = _product(root, other, k)
    scores = root.values.reshape(-1)
    slots = np.flatnonzero(np.isfinite(scores))
    cfg = np.zeros((slots.size, n), dtype=np.intp)
    _trace(root, cfg, slots)
    return cfg, int(largest)
