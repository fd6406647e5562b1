"""Min-fill elimination order compiled with numba, for graphs too large for Python.

The same algorithm and the same choices as :func:`pgm.orders.min_fill_order`'s Python
loop (keys ``(fill, degree, index)``, a heap with lazy invalidation, the same nodes
rescored after each step), over neighbour sets held as rows of 64-bit words: the fill
of a node with d neighbours is d row ANDs counted by the CPU's popcount. On
relational_1 (500 variables, 62,500 tables, induced width 241) and relational_4
(10,200 variables) the Python loop takes seconds to minutes; this takes a fraction of
a second. :func:`pgm.orders.min_fill_order` calls it when the graph is large.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

__all__ = ["min_fill_kernel"]


@intrinsic
def _popcount(typingctx, word):
    """The number of set bits of a uint64 (LLVM's ctpop: one instruction on x86-64)."""
    if word != types.uint64:
        return None

    def codegen(context, builder, signature, args):
        return builder.ctpop(args[0])

    return types.uint64(types.uint64), codegen


@numba.njit(cache=True)
def _members(row, out):
    """Write the indices of the set bits of ``row`` into ``out``; return how many."""
    k = 0
    for w in range(row.shape[0]):
        word = row[w]
        while word:
            low = word & (~word + np.uint64(1))
            out[k] = w * 64 + int(_popcount(low - np.uint64(1)))
            k += 1
            word ^= low
    return k


@numba.njit(cache=True)
def _degree(row):
    total = 0
    for w in range(row.shape[0]):
        total += int(_popcount(row[w]))
    return total


@numba.njit(cache=True)
def _fill(bits, v, group_masks, group_sizes, sizes, weighted, scratch):
    """Fill-in of eliminating ``v``: missing edges among its neighbours (weighted: Σ of
    sizes[a]·sizes[b] over them)."""
    row = bits[v]
    words = row.shape[0]
    d = _members(row, scratch)
    if not weighted:
        linked = 0
        for j in range(d):
            other = bits[scratch[j]]
            for w in range(words):
                linked += int(_popcount(other[w] & row[w]))
        return (d * (d - 1) - linked) // 2
    total = 0
    for j in range(d):
        a = scratch[j]
        other = bits[a]
        mine = np.uint64(1) << np.uint64(a % 64)
        spread = 0
        for g in range(group_sizes.shape[0]):
            count = 0
            for w in range(words):
                missing = row[w] & ~other[w]
                if w == a // 64:
                    missing &= ~mine
                count += int(_popcount(missing & group_masks[g, w]))
            spread += group_sizes[g] * count
        total += sizes[a] * spread
    return total // 2


@numba.njit(cache=True)
def _order(bits, keep, group_masks, group_sizes, sizes, weighted):
    n, words = bits.shape
    scratch = np.empty(n, dtype=np.int64)
    members = np.empty(n, dtype=np.int64)
    inner = np.empty(n, dtype=np.int64)
    touched = np.empty(words, dtype=np.uint64)
    fills = np.zeros(n, dtype=np.int64)
    degrees = np.zeros(n, dtype=np.int64)
    live = np.zeros(n, dtype=np.bool_)
    heap = [(np.int64(0), np.int64(0), np.int64(0))]
    heap.pop()
    for v in keep:
        live[v] = True
        fills[v] = _fill(bits, v, group_masks, group_sizes, sizes, weighted, scratch)
        degrees[v] = _degree(bits[v])
        heap.append((fills[v], degrees[v], np.int64(v)))
    heapq.heapify(heap)
    order = np.empty(len(keep), dtype=np.int64)
    placed = 0
    while len(heap):
        fill, degree, v = heapq.heappop(heap)
        if not live[v] or fills[v] != fill or degrees[v] != degree:
            continue
        live[v] = False
        order[placed] = v
        placed += 1
        row = bits[v]
        d = _members(row, members)
        added = False
        vword, vbit = v // 64, np.uint64(1) << np.uint64(v % 64)
        for j in range(d):
            a = members[j]
            other = bits[a]
            aword, abit = a // 64, np.uint64(1) << np.uint64(a % 64)
            for w in range(words):
                joined = other[w] | row[w]
                if w == aword:
                    joined &= ~abit
                if joined != other[w]:
                    other[w] = joined
                    added = True
            other[vword] &= ~vbit
        for w in range(words):
            touched[w] = row[w]
        if added:
            for j in range(d):
                other = bits[members[j]]
                for w in range(words):
                    touched[w] |= other[w]
        for w in range(words):
            row[w] = 0
        count = _members(touched, scratch)
        for j in range(count):
            u = scratch[j]
            if not live[u]:
                continue
            f = _fill(bits, u, group_masks, group_sizes, sizes, weighted, inner)
            g = _degree(bits[u])
            if f != fills[u] or g != degrees[u]:
                fills[u] = f
                degrees[u] = g
                heapq.heappush(heap, (f, g, u))
    return order


def min_fill_kernel(
    n: int, scopes: Sequence[Sequence[int]], keep: Sequence[int], sizes: Sequence[int] | None
) -> list[int]:
    """Min-fill order of ``keep`` (see :func:`pgm.orders.min_fill_order`), compiled.

    ``n`` variables ``0..n-1``; ``scopes`` the factors' variable indices; ``sizes``
    each variable's domain size for the weighted fill, or None. Memory: n²/8 bytes for
    the neighbour rows.
    """
    words = (n + 63) // 64
    kept = np.zeros(n, dtype=np.bool_)
    kept[np.asarray(list(keep), dtype=np.int64)] = True
    bits = np.zeros((n, words), dtype=np.uint64)
    for scope in scopes:
        inside = [i for i in scope if kept[i]]
        if len(inside) < 2:
            continue
        idx = np.asarray(inside, dtype=np.int64)
        row = np.zeros(words, dtype=np.uint64)
        np.bitwise_or.at(row, idx // 64, np.left_shift(np.uint64(1), (idx % 64).astype(np.uint64)))
        bits[idx] |= row
    diagonal = np.arange(n)
    bits[diagonal, diagonal // 64] &= ~np.left_shift(
        np.uint64(1), (diagonal % 64).astype(np.uint64)
    )
    weighted = sizes is not None and len({int(s) for s in sizes}) > 1
    size_array = np.asarray(sizes if sizes is not None else [1] * n, dtype=np.int64)
    distinct = np.unique(size_array) if weighted else np.zeros(0, dtype=np.int64)
    group_masks = np.zeros((len(distinct), words), dtype=np.uint64)
    for g, s in enumerate(distinct):
        idx = np.flatnonzero(size_array == s)
        np.bitwise_or.at(
            group_masks[g], idx // 64, np.left_shift(np.uint64(1), (idx % 64).astype(np.uint64))
        )
    keep_array = np.asarray(sorted(int(v) for v in keep), dtype=np.int64)
    order = _order(bits, keep_array, group_masks, distinct.astype(np.int64), size_array, weighted)
    return [int(v) for v in order]
