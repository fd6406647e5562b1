"""Variable orders of a factor graph: min-fill elimination and maximum-cardinality expansion.

Both are greedy and incremental: after each step only the scores of the nodes whose
neighbourhood changed are recomputed, and the next node comes from a heap with lazy
invalidation (an entry is used only if its key is still the node's current key). The
choices are the same as a full rescan's at every step (same keys, same tie-breaks).
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Sequence

__all__ = ["adjacency", "max_cardinality_order", "min_fill_order"]

# Where the compiled min-fill takes over from the Python loop (the same order either
# way): from this many nodes at once, or once the loop has ANDed this many machine
# words (0.15–0.6 s of Python on UAI problems). Loading the compiled kernel from
# numba's cache costs ~0.4 s once per process, so small graphs stay in Python.
_KERNEL_NODES = 4096
_KERNEL_WORK = 20_000_000
# The kernel sums weighted fills in int64: it is used only where the largest possible
# sum (every pair of neighbours missing, at the largest size) stays below this.
_INT64_HEADROOM = 2**62


def _fits_kernel(n: int, sizes: Sequence[int] | None) -> bool:
    largest = 1 if sizes is None else max((int(s) for s in sizes), default=1)
    return n * n * largest**4 < _INT64_HEADROOM


def _kernel_order(n, scopes, keep, sizes) -> list[int]:
    # imported here: numba's import and cache load (~0.4 s) only where it pays
    from pgm.min_fill_kernel import min_fill_kernel

    return min_fill_kernel(n, scopes, sorted(keep), sizes)


def adjacency(n: int, scopes: Iterable[Sequence[int]]) -> list[set[int]]:
    """Neighbour sets of the interaction (moral) graph over variables ``0..n-1``."""
    adj: list[set[int]] = [set() for _ in range(n)]
    for scope in scopes:
        for i in scope:
            adj[i].update(scope)
    for i in range(n):
        adj[i].discard(i)
    return adj


def _members(mask: int) -> list[int]:
    """The indices of the set bits of ``mask``, ascending."""
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


class _Fill:
    """Fill-in of eliminating a node, over neighbour sets held as integer bit masks.

    A dense neighbourhood of d nodes costs d AND-and-popcount operations on n-bit
    integers (C loops over machine words), not d hashed set intersections: on
    relational_4's 500 variables (degrees near 100) that is ~10× faster. With domain
    ``sizes`` the variables are grouped by size, so Σ sizes over a mask is a popcount
    per distinct size.
    """

    def __init__(self, bits: list[int], sizes: Sequence[int] | None, words: int) -> None:
        self.bits = bits
        self.groups: list[tuple[int, int]] = []
        self.sizes = sizes
        self.words = words
        self.work = 0  # machine words ANDed so far (the kernel's switch-over measure)
        # one domain size for all: the weighted fill is size² × the plain one, same order
        if sizes is not None and len({int(s) for s in sizes}) > 1:
            by_size: dict[int, int] = {}
            for i, s in enumerate(sizes):
                by_size[int(s)] = by_size.get(int(s), 0) | (1 << i)
            self.groups = sorted(by_size.items())

    def of(self, v: int) -> int:
        bits = self.bits
        nbrs = bits[v]
        d = nbrs.bit_count()
        self.work += d * self.words * max(1, len(self.groups))
        if not self.groups:
            linked = 0  # each edge among the neighbours counted from both ends
            for a in _members(nbrs):
                linked += (bits[a] & nbrs).bit_count()
            return (d * (d - 1) - linked) // 2
        total = 0
        for a in _members(nbrs):
            missing = nbrs & ~bits[a] & ~(1 << a)
            if missing:
                total += self.sizes[a] * sum(s * (missing & m).bit_count() for s, m in self.groups)
        return total // 2


def min_fill_order(
    n: int,
    scopes: Iterable[Sequence[int]],
    nodes: Iterable[int],
    sizes: Sequence[int] | None = None,
) -> list[int]:
    """Greedy min-fill order of ``nodes`` (ties: fewer neighbours, then smaller index).

    ``scopes`` are the factors' variable indices (only ``nodes`` among them count). With
    ``sizes`` (each variable's domain size) the fill is *weighted*: each missing edge
    (a, b) counts ``sizes[a]·sizes[b]`` (Kjærulff's weighted min-fill), which tells a
    fill-in edge between two large domains from one between two binary ones.
    Cost per step: the fill of the eliminated node's neighbours, and of their
    neighbours when fill-in edges were added.
    """
    keep = set(nodes)
    scopes = list(scopes)
    if len(keep) >= _KERNEL_NODES and _fits_kernel(n, sizes):
        return _kernel_order(n, scopes, keep, sizes)
    order = _python_min_fill(n, scopes, keep, sizes, _KERNEL_WORK)
    if order is None:  # too much work for Python: the compiled loop, same choices
        return _kernel_order(n, scopes, keep, sizes)
    return order


def _python_min_fill(n, scopes, keep, sizes, work_limit):
    """The Python loop of :func:`min_fill_order`; None once it has ANDed more than
    ``work_limit`` machine words and the kernel may take over (None: never)."""
    keep_mask = 0
    for v in keep:
        keep_mask |= 1 << v
    bits = [0] * n
    for scope in scopes:
        mask = 0
        for i in scope:
            mask |= 1 << i
        mask &= keep_mask
        if mask & (mask - 1):  # two or more kept variables: they are joined
            for i in _members(mask):
                bits[i] |= mask
    for i in range(n):
        bits[i] &= ~(1 << i)
    fill = _Fill(bits, sizes, n // 64 + 1)
    key = {v: (fill.of(v), bits[v].bit_count()) for v in keep}
    heap = [(*key[v], v) for v in keep]
    heapq.heapify(heap)
    order: list[int] = []
    while heap:
        f, degree, v = heapq.heappop(heap)
        if key.get(v) != (f, degree):
            continue
        del key[v]
        nbrs = bits[v]
        members = _members(nbrs)
        added = False
        touched = nbrs
        for a in members:
            joined = (bits[a] | nbrs) & ~(1 << a)
            if joined != bits[a]:
                bits[a] = joined
                added = True
            bits[a] &= ~(1 << v)
        order.append(v)
        bits[v] = 0
        if added:
            for a in members:
                touched |= bits[a]
        for u in _members(touched):
            if u == v or u not in key:
                continue
            k = (fill.of(u), bits[u].bit_count())
            if k != key[u]:
                key[u] = k
                heapq.heappush(heap, (*k, u))
        if work_limit is not None and fill.work > work_limit and _fits_kernel(n, sizes):
            return None
    return order


def max_cardinality_order(
    n: int, scopes: Sequence[Sequence[int]], components: Sequence[Sequence[int]]
) -> list[int]:
    """Maximum-cardinality order over ``components`` (each a sorted list, given in order).

    Within a component the next variable is the one that completes the most scopes
    (all its other variables already assigned), then the one with most assigned
    neighbours, then the smaller index. Both counts only grow, so a max-heap with lazy
    invalidation finds it.
    """
    adj = adjacency(n, scopes)
    scope_sets = [set(s) for s in scopes]
    of_var: list[list[int]] = [[] for _ in range(n)]
    for j, s in enumerate(scope_sets):
        for i in s:
            of_var[i].append(j)
    remaining = [len(s) for s in scope_sets]
    completes = [0] * n
    for s in scope_sets:
        if len(s) == 1:
            completes[next(iter(s))] += 1
    assigned = [0] * n
    seen = [False] * n
    order: list[int] = []
    for component in components:
        heap = [(-completes[v], -assigned[v], v) for v in component]
        heapq.heapify(heap)
        while heap:
            c, a, v = heapq.heappop(heap)
            if seen[v] or (-c, -a) != (completes[v], assigned[v]):
                continue
            seen[v] = True
            order.append(v)
            changed: set[int] = set()
            for j in of_var[v]:
                remaining[j] -= 1
                if remaining[j] == 1:
                    (last,) = (u for u in scope_sets[j] if not seen[u])
                    completes[last] += 1
                    changed.add(last)
            for u in adj[v]:
                if not seen[u]:
                    assigned[u] += 1
                    changed.add(u)
            for u in changed:
                heapq.heappush(heap, (-completes[u], -assigned[u], u))
    return order
