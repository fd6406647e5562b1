"""Tables whose scope another table covers, multiplied into it before contraction.

A table f over a subset of another table g's variables adds no edge to the network: the
product f·g (a broadcast sum of log-tables) is one table over g's scope, and contracting
it is exactly contracting f and g. Absorbing every such table before planning removes a
pairwise contraction per absorbed table from the forward pass and two from the backward
pass (on Grids_12, 100 of its 280 tables are unary, covered by a pairwise one: 279 steps
become 179), where each step costs tens of microseconds of Python on a small network
and a pass over a tensor on a large one.

:func:`absorption` decides from the scopes alone (so the contraction tree, planned on
the kept scopes, is the same for any values); :func:`absorb` applies it to the arrays.
Each table is absorbed into the first table after it in (entries, position) order whose
scope covers it; tables are processed in that order, so a host has received everything
absorbed into it before it is absorbed itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["absorb", "absorption"]


def absorption(
    sizes: Sequence[int], leaves: Sequence[Sequence[int]]
) -> tuple[list[int], list[int]]:
    """``(kept, host)``: the positions of the tables that stay, in their order, and per
    table the position of the table it is absorbed into (itself when kept)."""
    n = len(leaves)
    rank = sorted(range(n), key=lambda i: (math.prod([sizes[a] for a in leaves[i]]), i))
    place = [0] * n
    for r, i in enumerate(rank):
        place[i] = r
    scopes = [frozenset(leaf) for leaf in leaves]
    holders: dict[int, list[int]] = {}
    for i, scope in enumerate(scopes):
        for a in scope:
            holders.setdefault(a, []).append(i)
    host = list(range(n))
    for i in rank:
        scope = scopes[i]
        if not scope:
            continue
        pool = min((holders[a] for a in scope), key=len)
        covering = [j for j in pool if place[j] > place[i] and scope <= scopes[j]]
        if covering:
            host[i] = min(covering, key=place.__getitem__)
    return [i for i in range(n) if host[i] == i], host


def _laid_over(t: np.ndarray, axes: Sequence[int], target: Sequence[int]) -> np.ndarray:
    """``t`` (over ``axes``, a subset of ``target``) as a view broadcastable over
    ``target``: its axes put in ``target``'s order, a length-1 axis for each missing one."""
    order = sorted(range(len(axes)), key=lambda k: target.index(axes[k]))
    held = {axes[k] for k in order}
    shape = [t.shape[axes.index(a)] if a in held else 1 for a in target]
    return np.transpose(t, order).reshape(shape)


def absorb(
    sizes: Sequence[int],
    leaves: Sequence[Sequence[int]],
    arrays: Sequence[np.ndarray],
    decision: tuple[list[int], list[int]] | None = None,
) -> tuple[list[tuple[int, ...]], list[np.ndarray]]:
    """The kept tables' scopes and log-tables, each the sum of its own and of every
    table absorbed into it (``decision``: :func:`absorption`'s, computed when not
    given); the input arrays are not modified."""
    kept, host = absorption(sizes, leaves) if decision is None else decision
    if len(kept) == len(leaves):
        return [tuple(leaf) for leaf in leaves], list(arrays)
    n = len(leaves)
    rank = sorted(range(n), key=lambda i: (math.prod([sizes[a] for a in leaves[i]]), i))
    merged: list[np.ndarray] = [np.asarray(a, dtype=np.float64) for a in arrays]
    for i in rank:  # smallest first: a table is complete before it is absorbed itself
        h = host[i]
        if h != i:
            merged[h] = merged[h] + _laid_over(merged[i], tuple(leaves[i]), tuple(leaves[h]))
    return [tuple(leaves[i]) for i in kept], [merged[i] for i in kept]
