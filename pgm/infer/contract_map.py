"""The MAP assignment by max-product contraction along a contraction tree, then trace-back.

The same tree as :mod:`pgm.infer.contract`, in the (max, +) semiring on log-potentials:
each pairwise step computes ``C[b, l, r] = max_s X[b, l, s] + Y[b, s, r]`` (indices a
table holds alone are maxed out first). No BLAS kernel exists for (max, +), so a step
adds the two in blocks over the summed indices (at most ``2**22`` entries at a time) and
keeps the running maximum: the work is the step's index union, like the sum-product's,
in numpy's vectorised loops. Log values never overflow, and hard zeros (−inf) are exact.

The trace-back walks the steps backwards: the root's value is the MAP value; for each
step, with the indices of its result already assigned, the summed indices get the
argmax of ``X + Y`` at that assignment, and a leaf's private indices the argmax of the
leaf. Ties go to the smallest index (numpy's argmax), so the answer is deterministic.
Nothing but the forward tensors is stored (no back-pointer tables).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pgm.infer.contract import pair_layout
from pgm.infer.contraction_plan import ContractionPlan

__all__ = ["MapResult", "contract_map"]

_BLOCK = 1 << 22  # entries of one block's sum


@dataclass(frozen=True, eq=False)
class MapResult:
    """``log_value`` (nats: the largest Σ tables; ``-inf`` when every assignment has a
    hard zero) and ``assignment`` (value index per variable; 0 for variables no table
    holds)."""

    log_value: float
    assignment: tuple[int, ...]


def _max_private(t: np.ndarray, axes: tuple[int, ...], keep: set[int]):
    drop = tuple(i for i, a in enumerate(axes) if a not in keep)
    if not drop:
        return t, axes
    return np.max(t, axis=drop), tuple(a for a in axes if a in keep)


def _prod(sizes, axes) -> int:
    out = 1
    for a in axes:
        out *= sizes[a]
    return out


def _to3(t, axes, g0, g1, g2, sizes):
    order = [axes.index(a) for a in g0 + g1 + g2]
    return np.transpose(t, order).reshape(_prod(sizes, g0), _prod(sizes, g1), _prod(sizes, g2))


def _max_plus(a3: np.ndarray, b3: np.ndarray) -> np.ndarray:
    """``max_s a3[n, i, s] + b3[n, s, k]``, in blocks over ``s``."""
    nb, nl, ns = a3.shape
    nr = b3.shape[2]
    per = max(1, _BLOCK // max(1, nb * nl * nr))
    out = np.full((nb, nl, nr), -np.inf)
    for s0 in range(0, ns, per):
        s1 = min(ns, s0 + per)
        block = a3[:, :, s0:s1, None] + b3[:, None, s0:s1, :]
        np.maximum(out, block.max(axis=2), out=out)
    return out


def contract_map(plan: ContractionPlan, tables: Sequence[np.ndarray]) -> MapResult:
    """The largest total log-potential over all assignments, and one assignment that
    reaches it (module doc)."""
    sizes = plan.sizes
    nodes: list[tuple[np.ndarray, tuple[int, ...]]] = [
        (np.asarray(t, dtype=np.float64), tuple(ax)) for t, ax in zip(tables, plan.leaves)
    ]
    prepared = []  # per step: both operands after their private indices are maxed out
    for step in plan.steps:
        (x, xa), (y, ya) = nodes[step.left], nodes[step.right]
        out = set(step.axes)
        x, xa = _max_private(x, xa, set(ya) | out)
        y, ya = _max_private(y, ya, set(xa) | out)
        lay = pair_layout(xa, ya, out)
        c = _max_plus(
            _to3(x, xa, lay.batch, lay.left, lay.summed, sizes),
            _to3(y, ya, lay.batch, lay.summed, lay.right, sizes),
        )
        c_axes = lay.batch + lay.left + lay.right
        nodes.append((c.reshape([sizes[a] for a in c_axes]), c_axes))
        prepared.append(((x, xa), (y, ya)))
    assignment = [0] * len(sizes)
    if not nodes:
        return MapResult(0.0, tuple(assignment))
    root, root_axes = nodes[-1]
    value = float(np.max(root)) if root.size else 0.0
    if not np.isfinite(value):
        return MapResult(value, tuple(assignment))
    known: dict[int, int] = {}
    if root_axes:  # a single table and no steps: its argmax
        flat = int(np.argmax(root))
        for a, i in zip(root_axes, np.unravel_index(flat, root.shape)):
            known[a] = int(i)
    n_leaves = len(plan.leaves)
    for s in range(len(plan.steps) - 1, -1, -1):
        step = plan.steps[s]
        (x, xa), (y, ya) = prepared[s]
        summed = [a for a in xa if a in set(ya) and a not in known]
        if summed:
            xs = _slice(x, xa, known, summed)
            ys = _slice(y, ya, known, summed)
            flat = int(np.argmax(xs + ys))
            for a, i in zip(summed, np.unravel_index(flat, xs.shape)):
                known[a] = int(i)
        for node in (step.left, step.right):
            if node < n_leaves:  # a leaf's private indices: its argmax at the rest
                table, axes = nodes[node]
                private = [a for a in axes if a not in known]
                if private:
                    sl = _slice(table, axes, known, private)
                    flat = int(np.argmax(sl))
                    for a, i in zip(private, np.unravel_index(flat, sl.shape)):
                        known[a] = int(i)
    for a, i in known.items():
        assignment[a] = i
    return MapResult(value, tuple(assignment))


def _slice(t: np.ndarray, axes: tuple[int, ...], known: dict[int, int], free: list[int]):
    """``t`` at the known indices, over ``free`` (in that order)."""
    index = tuple(known[a] if a in known else slice(None) for a in axes)
    rest = [a for a in axes if a not in known]
    sub = t[index]
    return np.transpose(sub, [rest.index(a) for a in free]) if rest else sub
