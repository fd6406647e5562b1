"""The plan of a k-best max-product elimination, and the memory it will hold.

:func:`plan_kbest` replays the elimination on the tables' shapes only (no arrays): per
bucket, which messages it combines, in which order (smallest unions first), how each
message is laid out over the bucket's clique, the length of the lists it keeps, how its
back-pointers are packed, and in which row blocks it is computed. The executor
(:mod:`pgm.infer.exact`) follows the plan, so the bytes the plan adds up are the bytes
the elimination holds:

- the scores of every message not yet consumed (float64, ``separator states × list``),
- the back-pointers of every bucket done so far (kept until the trace-back; one code
  per entry packing the eliminated value and each input list's slot, in the smallest
  unsigned type that holds it),
- the temporaries of the bucket being computed, bounded per block: a bucket is
  computed in blocks of rows of its separator, each block's widest temporary (pair
  sums of two k-lists, or the clique's scores) holding at most :data:`BLOCK_ENTRIES`
  entries, and for k-lists at most k/3 × the clique's (but never fewer than
  :data:`MIN_BLOCK_ENTRIES`; more only when a single separator row is wider). The
  bucket's whole product is never built;
- the trace-back's arrays and the call's own objects (constants per result and
  variable, and per call).

A merge of two k-lists over a strict part of a clique that fits one block is planned as
a product of its own (a bucket with ``var = -1``) with its own two-slot codes, so that
slots are never carried through chains of merges nor over the clique's blocks.

The plan depends on the graph's structure, the observed set and ``k`` only; the backend
caches it per evidence pattern.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BLOCK_ENTRIES",
    "MIN_BLOCK_ENTRIES",
    "Bucket",
    "KBestPlan",
    "Merge",
    "pairs",
    "plan_kbest",
]

BLOCK_ENTRIES = 1 << 18
"""Entries of a block's widest temporary (2 MB of float64)."""

MIN_BLOCK_ENTRIES = 1 << 14
"""Blocks of k-lists are never cut below this many entries (128 kB of float64): smaller
ones would cost more in per-block overhead than they save."""

_TEMP_ARRAYS = 6
"""float64-sized arrays of a block's widest size alive at once, counted generously: the
scores, their negation and sort order (int64) during a merge or max-out, the gathered
result and positions, plus the partial sums of the bucket's other inputs."""


def pairs(ka: int, kb: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) with (i + 1)(j + 1) ≤ k, row-major: the only ones that can reach
    the k best sums of two sorted lists of lengths ``ka`` and ``kb`` (the (i + 1)(j + 1)
    pairs above and to the left of (i, j) are at least as large)."""
    rank_bound = np.arange(1, ka + 1)[:, None] * np.arange(1, kb + 1)[None, :]
    return np.nonzero(rank_bound <= k)


@dataclass(frozen=True, eq=False)
class Merge:
    """One binary combination inside a bucket: operands ``left`` and ``right`` (0..r-1
    are the bucket's inputs, r.. earlier merges), added (one side a 1-list) or merged
    as k-lists over ``pairs`` and cut to ``klen``; the result spans the variables
    ``union``."""

    left: int
    right: int
    pairs: tuple[np.ndarray, np.ndarray] | None
    klen: int
    union: frozenset[int]

    @property
    def width(self) -> int:
        """Scores per state of ``union`` while it is computed (pairs, or the list)."""
        return self.klen if self.pairs is None else int(self.pairs[0].size)


@dataclass(frozen=True, eq=False)
class Bucket:
    """Eliminating ``var`` (``-1``: the final combination of the scalar messages).

    | field     | meaning                                                             |
    |-----------|---------------------------------------------------------------------|
    | inputs    | message ids combined (leaves = factor tables, then bucket outputs)  |
    | shapes    | each input's scores reshaped over the clique (+ list axis if k > 1) |
    | perms     | each input's axes transposed into the clique's order first (or None)|
    | clique    | the bucket's variables: the separator (sorted), then var (``jv``)   |
    | merges    | combinations in order; the last spans the clique                    |
    | listed    | input positions whose lists are longer than 1 (their slots are kept)|
    | kc, kout  | list length before / after the max-out                              |
    | separator | the output's variables (clique minus var)                           |
    | radices   | digit groups of the back-pointer codes: (value of var, slots...)    |
    | dtypes    | the unsigned type of each group's codes                             |
    | blocks    | None (one pass) or (outer positions, split position, chunk rows)    |
    """

    var: int
    inputs: tuple[int, ...]
    shapes: tuple[tuple[int, ...], ...]
    perms: tuple[tuple[int, ...] | None, ...]
    clique: tuple[int, ...]
    clique_shape: tuple[int, ...]
    jv: int
    merges: tuple[Merge, ...]
    listed: tuple[int, ...]
    kc: int
    kout: int
    separator: tuple[int, ...]
    radices: tuple[tuple[int, ...], ...]
    dtypes: tuple[np.dtype, ...]
    blocks: tuple[tuple[int, ...], int, int] | None

    @functools.cached_property
    def out_shape(self) -> tuple[int, ...]:
        """Shape of the output: the separator's states (+ the list axis if k > 1)."""
        sep = tuple(s for i, s in enumerate(self.clique_shape) if i != self.jv)
        return sep if self.kout == 0 else (*sep, self.kout)


@dataclass(frozen=True, eq=False)
class KBestPlan:
    """The whole elimination for lists of ``k`` (``k = 1``: max-product, no list axis).

    ``leaves`` are the factor tables' message ids (0..F-1, in table order) followed by
    one flat message per variable that no table spans (``free``, value 0 everywhere).
    ``peak_bytes`` is the most the elimination holds at once (module docstring);
    ``largest_table`` the entries of its largest array (a message or a block's widest
    temporary; the input tables count too); ``induced_width`` the largest clique size
    minus one.
    """

    k: int
    free: tuple[int, ...]
    buckets: tuple[Bucket, ...]
    roots: tuple[int, ...]
    induced_width: int
    largest_table: int
    peak_bytes: int

    @property
    def bytes_needed(self) -> int:
        """What the budget is checked against: ``peak_bytes``."""
        return self.peak_bytes


def _code_groups(radices: list[int]) -> tuple[tuple[tuple[int, ...], ...], tuple[np.dtype, ...]]:
    """Digits packed greedily into codes below 2**63, each group in its smallest type."""
    groups: list[list[int]] = [[]]
    span = 1
    for r in radices:
        if groups[-1] and span * r >= 2**63:
            groups.append([])
            span = 1
        groups[-1].append(r)
        span *= r
    dtypes = tuple(np.min_scalar_type(math.prod(g) - 1) for g in groups)
    return tuple(tuple(g) for g in groups), dtypes


def _merges(
    scopes: list[frozenset[int]], klens: list[int], sizes: tuple[int, ...], k: int
) -> tuple[list[Merge], int]:
    """Greedy combination order: always the two operands with the smallest union.

    Returns the merges and the final list length.
    """
    ops = [(s, n) for s, n in zip(scopes, klens)]
    alive = list(range(len(ops)))
    merges: list[Merge] = []
    while len(alive) > 1:
        best = None
        for x in range(len(alive)):
            for y in range(x + 1, len(alive)):
                a, b = alive[x], alive[y]
                union = ops[a][0] | ops[b][0]
                cost = (math.prod(sizes[i] for i in union), ops[a][1] * ops[b][1], a, b)
                if best is None or cost < best[0]:
                    best = (cost, a, b, union)
        _, a, b, union = best
        ka, kb = ops[a][1], ops[b][1]
        if ka == 1 or kb == 1:
            klen = max(ka, kb)
            merges.append(Merge(a, b, None, klen, union))
        else:
            pi, pj = pairs(ka, kb, k)
            klen = min(k, pi.size)
            merges.append(Merge(a, b, (pi, pj), klen, union))
        ops.append((union, klen))
        alive = [i for i in alive if i not in (a, b)] + [len(ops) - 1]
    return merges, ops[alive[0]][1]


def _width(merges: list[Merge], klens: list[int], kc: int) -> int:
    """Widest temporary per clique entry (a bound): a merge's pair count, or the lists."""
    return max([kc, *klens, *(m.width for m in merges)])


def _blocks(
    clique_shape: tuple[int, ...], jv: int, width: int, k: int
) -> tuple[tuple[int, ...], int, int] | None:
    """Row blocks over the separator so that a block's widest temporary stays within
    :data:`BLOCK_ENTRIES` and, for k-lists, within k / 3 × the clique (a k-best step
    holds about three arrays of its widest size at once: the scores, their negation and
    their sort order; max-product holds about one of the clique's size), but never
    below :data:`MIN_BLOCK_ENTRIES` (per-block overhead), and at least one separator
    row per block."""
    clique = math.prod(clique_shape)
    limit = BLOCK_ENTRIES
    if k > 1:
        limit = min(BLOCK_ENTRIES, max(MIN_BLOCK_ENTRIES, k * clique // 3))
    if clique * width <= limit:
        return None
    inner = clique_shape[jv] * width
    positions = [p for p in range(len(clique_shape)) if p != jv]
    split = -1
    for p in reversed(positions):
        if inner * clique_shape[p] <= limit:
            inner *= clique_shape[p]
        else:
            split = p
            break
    if split < 0:
        return None
    chunk = max(1, limit // inner)
    outer = tuple(p for p in positions if p < split)
    return outer, split, chunk


def plan_kbest(
    sizes: tuple[int, ...], axes: tuple[tuple[int, ...], ...], order: tuple[int, ...], k: int
) -> KBestPlan:
    """The plan of eliminating ``order`` over tables spanning ``axes`` (sorted variable
    indices per table), variables of ``sizes`` states, with k-best lists of ``k``."""
    covered = {a for ax in axes for a in ax}
    free = tuple(i for i in range(len(sizes)) if i not in covered and sizes[i] > 1)
    book = _Book(sizes, k, [tuple(ax) for ax in axes], free)
    for v in order:
        inputs = book.bucket_of(v)
        if not inputs:
            continue  # observed, or one state and in no table: nothing to eliminate
        if k > 1:
            inputs = _split_off_products(book, v, inputs)
        book.add(_combination(v, inputs, book.msgs, sizes, k))
    roots = tuple(sorted(book.alive))
    if k > 1 and len(roots) > 1:  # the scalar lists of independent parts, merged
        book.add(_combination(-1, roots, book.msgs, sizes, k))
        roots = tuple(sorted(book.alive))
    return KBestPlan(
        k,
        free,
        tuple(book.buckets),
        roots,
        book.width,
        int(book.largest),
        int(max(book.peak, book.trace_bytes(len(sizes))) + _CALL_BYTES),
    )


_ARRAY_BYTES = 256
"""Bytes of a numpy array object besides its data (header, shape, strides), counted per
message and per code array kept."""

_TRACE_BYTES_PER_ENTRY = 256
"""Per result and variable: the trace-back's arrays (assignments, keys, digits) and the
ranked answer built from them (one dict entry per variable)."""

_CALL_BYTES = 1 << 16
"""The search call's own objects besides the elimination's (its lists, the ranking of
the results, the answer's containers): a constant 64 kB."""

_CODES_LIST_BYTES = 128
"""A bucket's list of code arrays (a Python list and its slot)."""


class _Book:
    """The messages of a planned elimination and the bytes they hold (planning only)."""

    def __init__(self, sizes, k, tables, free) -> None:
        self.sizes, self.k = sizes, k
        # message id -> (sorted scope, list length); leaves are the tables (not ours)
        self.msgs: list[tuple[tuple[int, ...], int]] = [(ax, 1) for ax in tables]
        self.msgs += [((i,), 1) for i in free]
        self.owned = [0] * len(tables) + [8 * sizes[i] + _ARRAY_BYTES for i in free]
        self.alive = set(range(len(self.msgs)))
        self.by_var: dict[int, set[int]] = {}
        for m, (scope, _) in enumerate(self.msgs):
            for a in scope:
                self.by_var.setdefault(a, set()).add(m)
        self.held = sum(self.owned)  # scores alive
        self.codes = 0  # back-pointer bytes kept so far
        self.peak = self.held
        self.largest = max([math.prod(sizes[a] for a in ax) for ax in tables] + [1])
        self.width = 0
        self.buckets: list[Bucket] = []

    def trace_bytes(self, n: int) -> int:
        """What the trace-back holds: every code, one slot array per message waiting to
        be traced, the assignments and their keys."""
        per_message = _ARRAY_BYTES + 8 * self.k
        count = self.k * n * _TRACE_BYTES_PER_ENTRY
        return self.codes + len(self.buckets) * per_message + count

    def bucket_of(self, v: int) -> tuple[int, ...]:
        """The alive messages that span ``v``, taken out of the index."""
        inputs = tuple(sorted(self.by_var.pop(v, ())))
        for m in inputs:
            for a in self.msgs[m][0]:
                if a != v:
                    self.by_var[a].discard(m)
        return inputs

    def add(self, bucket: Bucket) -> int:
        """Account ``bucket`` (its output, codes and temporaries; its inputs are freed
        after it) and register its output message; returns the message id."""
        out_entries = math.prod(bucket.out_shape)
        out_bytes = 8 * out_entries + _ARRAY_BYTES
        code_bytes = _CODES_LIST_BYTES + sum(
            out_entries * d.itemsize + _ARRAY_BYTES for d in bucket.dtypes
        )
        temps = _temp_bytes(bucket, self.k)
        self.peak = max(self.peak, self.held + self.codes + out_bytes + code_bytes + temps)
        for m in bucket.inputs:
            self.alive.discard(m)
            self.held -= self.owned[m]
        self.msgs.append((bucket.separator, max(bucket.kout, 1)))
        self.owned.append(out_bytes)
        self.held += out_bytes
        self.codes += code_bytes
        new = len(self.msgs) - 1
        self.alive.add(new)
        self.buckets.append(bucket)
        if bucket.var >= 0:
            for a in bucket.separator:
                self.by_var.setdefault(a, set()).add(new)
        self.width = max(self.width, len(bucket.clique) - 1)
        self.largest = max(self.largest, out_entries, _widest(bucket, self.k))
        return new


def _split_off_products(book: _Book, v: int, inputs: tuple[int, ...]) -> tuple[int, ...]:
    """Each merge of two k-lists over a strict part of the clique, small enough for one
    pass, becomes a product of its own, with its own codes (two slots an entry), so
    that slots are never carried through a chain of merges nor over the clique's
    blocks; returns the inputs that remain for eliminating ``v``."""
    sizes, k, msgs = book.sizes, book.k, book.msgs
    scopes = [frozenset(msgs[m][0]) for m in inputs]
    klens = [msgs[m][1] for m in inputs]
    clique = frozenset().union(*scopes) | {v}
    merges, _ = _merges(scopes, klens, sizes, k)
    r = len(inputs)
    parts: list[list[int]] = [[m] for m in inputs]  # messages that add up to each operand
    fits = [True] * r
    for m in merges:
        ids = parts[m.left] + parts[m.right]
        entries = math.prod(sizes[a] for a in m.union) * m.width
        small = fits[m.left] and fits[m.right] and m.union != clique and entries <= BLOCK_ENTRIES
        fits.append(small)
        if small and m.pairs is not None:
            ids = [book.add(_combination(-1, tuple(sorted(ids)), msgs, sizes, k))]
        parts.append(ids)
    return tuple(sorted(parts[-1]))


def _combination(v, inputs, msgs, sizes, k) -> Bucket:
    """Eliminating ``v`` from the messages ``inputs``, or (``v = -1``) their product."""
    listed_axis = k > 1
    scopes = [frozenset(msgs[m][0]) for m in inputs]
    klens = [msgs[m][1] for m in inputs]
    separator = tuple(sorted(frozenset().union(*scopes) - {v}))
    # the variable last (next to the lists): one row per separator state, whose best
    # entries numpy finds without transposing
    clique = separator if v < 0 else (*separator, v)
    clique_shape = tuple(sizes[a] for a in clique)
    shapes, perms = [], []
    for m, n in zip(inputs, klens):
        own = msgs[m][0]
        layout = sorted(own, key=clique.index)
        perm = tuple(own.index(a) for a in layout) + ((len(own),) if listed_axis else ())
        perms.append(None if list(perm) == sorted(perm) else perm)
        shapes.append(
            tuple(sizes[a] if a in own else 1 for a in clique) + ((n,) if listed_axis else ())
        )
    merges, kc = _merges(scopes, klens, sizes, k)
    jv = clique.index(v) if v >= 0 else -1
    states = sizes[v] if v >= 0 else 1
    kout = (min(k, states * kc) if v >= 0 else kc) if listed_axis else 0
    listed = tuple(i for i, n in enumerate(klens) if n > 1)
    radices = ([states] if v >= 0 else []) + [klens[i] for i in listed]
    groups, dtypes = _code_groups(radices) if radices else ((), ())
    blocks = _blocks(clique_shape, jv, _width(merges, klens, kc), k) if v >= 0 else None
    return Bucket(
        var=v,
        inputs=tuple(inputs),
        shapes=tuple(shapes),
        perms=tuple(perms),
        clique=clique,
        clique_shape=clique_shape,
        jv=jv,
        merges=tuple(merges),
        listed=listed,
        kc=kc,
        kout=kout,
        separator=separator,
        radices=groups,
        dtypes=dtypes,
        blocks=blocks,
    )


def _widest(bucket: Bucket, k: int) -> int:
    """Entries of the widest temporary of one (full) block of ``bucket``: a merge's
    scores over its union, or the combined lists over the clique."""
    region = list(bucket.clique_shape)
    if bucket.blocks is not None:
        outer, split, chunk = bucket.blocks
        for p in outer:
            region[p] = 1
        region[split] = min(chunk, region[split])
    size = dict(zip(bucket.clique, region))
    widest = math.prod(region) * max(bucket.kc, 1)
    for m in bucket.merges:
        widest = max(widest, math.prod(size[a] for a in m.union) * m.width)
    return widest


def _temp_bytes(bucket: Bucket, k: int) -> int:
    """A bound on the bytes of one block's temporaries (see :data:`_TEMP_ARRAYS`)."""
    return 8 * (_TEMP_ARRAYS + len(bucket.listed)) * _widest(bucket, k)
