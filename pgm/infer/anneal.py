"""Simulated annealing for MAP: heat-bath sweeps over independent sets of variables.

The variables are coloured greedily so that no two of one colour share a factor; the
variables of one colour then have independent conditionals given the rest, and one step
redraws all of them at once: each variable's local log-potential ``l_v(x_v) = Σ_{f∋v}
θ_f(x_v, x_rest)`` (every table holding ``v`` sliced at the others' current values, one
fancy index per table shape and scope position, summed by one ``bincount``) and a new
value drawn from ``softmax(l_v / T)`` by the Gumbel-max trick. A sweep is one step per
colour. The temperature falls geometrically from ``t_start`` to ``t_end`` over
``sweeps`` sweeps (both as multiples of the tables' typical spread: the median over
tables of max − min of its finite entries, in nats), then sweeps at ``T = 0`` (each
variable to its best value given the rest: ICM on independent sets, which never
lowers the score) run until nothing changes. ``replicas`` independent runs, each from
its own random assignment, go at once (the same numpy calls carry a replica axis, so
the Python overhead is paid once), and the best-scoring final state is the
answer: on frustrated problems (spin glasses) the runs end far apart, and the best of
several is much better than one.

All draws come from one ``numpy`` Generator seeded by ``seed`` (same seed, same answer);
with ``time_limit`` the first ten sweeps are timed and the rest of the schedule is
shortened to fit (still ending cold, then the ``T = 0`` sweeps), so the answer then
depends on the machine's speed. Hard zeros (``-inf``) are never drawn unless a
variable has no other value.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pgm.errors import SpecError
from pgm.orders import adjacency
from pgm.tables import LogTables

__all__ = ["AnnealResult", "anneal", "check_anneal_options", "spread"]


@dataclass(frozen=True, eq=False)
class AnnealResult:
    """The best state the replicas reached.

    | field      | type          | meaning                                         |
    |------------|---------------|-------------------------------------------------|
    | assignment | (n,) int      | the best final state (value indices)            |
    | log_value  | float         | its total log-potential (``tables.score``)      |
    | runs       | int           | replicas run                                    |
    | sweeps     | int           | sweeps run (the ``T = 0`` ones included)        |
    | values     | tuple[float]  | each replica's final value                      |
    | scale      | float         | the tables' typical spread (nats)               |
    """

    assignment: np.ndarray
    log_value: float
    runs: int
    sweeps: int
    values: tuple[float, ...]
    scale: float


def check_anneal_options(
    sweeps: object, replicas: object, t_start: object, t_end: object, where: str
) -> None:
    """Clear errors for the annealing options (``where`` names the caller)."""
    for name, value, low in (("sweeps", sweeps, 0), ("replicas", replicas, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise SpecError(f"{where}: {name} must be an integer >= {low}, got {value!r}")
    for name, value in (("t_start", t_start), ("t_end", t_end)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise SpecError(f"{where}: {name} must be a positive number, got {value!r}")
    if t_end > t_start:
        raise SpecError(f"{where}: t_end ({t_end!r}) must not exceed t_start ({t_start!r})")


@dataclass(frozen=True, eq=False)
class _Slot:
    """The (table shape, scope position) pairs whose variable has one colour."""

    table: np.ndarray  # (m, *shape)
    rows_vars: np.ndarray  # (m, r) variables of the rows that hold a variable of the colour
    j: int  # the scope position of that variable
    flat: np.ndarray  # (m, s_j): flat index var * D + state into the local sums


def _colour_vars(axes: tuple[tuple[int, ...], ...], n: int) -> np.ndarray:
    """Greedy colouring of the variables: no two of one colour share a factor."""
    neighbours = adjacency(n, axes)
    colour = np.full(n, -1, dtype=np.intp)
    for v in sorted(range(n), key=lambda v: (-len(neighbours[v]), v)):
        used = {int(colour[u]) for u in neighbours[v]}
        c = 0
        while c in used:
            c += 1
        colour[v] = c
    return colour


def _slots(tables: LogTables, colour: np.ndarray, width: int) -> list[list[_Slot]]:
    sizes = tables.sizes
    by_shape: dict[tuple[int, ...], list[int]] = {}
    for f, a in enumerate(tables.axes):
        if a:
            by_shape.setdefault(tuple(sizes[v] for v in a), []).append(f)
    out: list[list[_Slot]] = [[] for _ in range(int(colour.max()) + 1 if colour.size else 0)]
    for shape, fs in by_shape.items():
        stack = np.stack([np.asarray(tables.tables[f], dtype=np.float64) for f in fs])
        vars_ = np.array([tables.axes[f] for f in fs], dtype=np.intp)
        for j in range(len(shape)):
            for c in np.unique(colour[vars_[:, j]]):
                rows = np.flatnonzero(colour[vars_[:, j]] == c)
                flat = vars_[rows, j][:, None] * width + np.arange(shape[j])[None, :]
                out[int(c)].append(_Slot(stack[rows], vars_[rows], j, flat))
    return out


def _local(
    slots: list[_Slot], x: np.ndarray, base: np.ndarray, offsets: list[np.ndarray], hard: bool
) -> np.ndarray:
    """Local log-potentials (R, n, D) of the colour's variables in each of the ``R``
    replicas ``x`` (R, n), from the slots' tables; ``offsets`` the slots' flat indices
    for ``R`` replicas; ``hard``: some table holds ``-inf``."""
    reps = x.shape[0]
    if not slots:
        return np.broadcast_to(base, (reps, *base.shape)).copy()
    weights = []
    for s in slots:
        m, r = s.rows_vars.shape
        index = tuple(slice(None) if k == s.j else x[:, s.rows_vars[:, k]] for k in range(r))
        vals = s.table[(np.arange(m)[None, :],) + index]  # (R, m, s_j); (1, m, s_j) if r == 1
        weights.append(np.broadcast_to(vals, (reps, m, s.table.shape[1 + s.j])).ravel())
    w = np.concatenate(weights) if len(weights) > 1 else weights[0]
    f = offsets[0] if len(offsets) == 1 else np.concatenate(offsets)
    if not hard:
        total = np.bincount(f, w, minlength=reps * base.size)
    else:
        finite = np.isfinite(w)
        # float64 always (bincount of an empty selection is an integer array)
        total = np.bincount(f[finite], w[finite], minlength=reps * base.size).astype(np.float64)
        total[f[~finite]] = -np.inf
    return base[None] + total.reshape(reps, *base.shape)


def spread(tables: LogTables) -> float:
    """The tables' typical spread (nats): the median over tables of max − min of their
    finite entries (1 when that is 0 or there is none); temperatures are multiples of it."""
    spreads = []
    for t in tables.tables:
        t = np.asarray(t)
        fin = t[np.isfinite(t)]
        if fin.size > 1:
            spreads.append(float(fin.max() - fin.min()))
    typical = float(np.median(spreads)) if spreads else 1.0
    return typical if typical > 0 else 1.0


def anneal(
    tables: LogTables,
    *,
    sweeps: int = 3000,
    replicas: int = 8,
    t_start: float = 0.8,
    t_end: float = 0.1,
    seed: int = 0,
    time_limit: float | None = None,
) -> AnnealResult:
    """Simulated annealing on ``tables`` (module doc)."""
    check_anneal_options(sweeps, replicas, t_start, t_end, "anneal")
    t0 = time.perf_counter()
    sizes = np.array(tables.sizes)
    n, width = len(sizes), int(max(tables.sizes, default=1))
    valid = np.arange(width)[None, :] < sizes[:, None]
    base = np.where(valid, 0.0, -np.inf)
    colour = _colour_vars(tables.axes, n)
    by_colour = _slots(tables, colour, width)
    members = [np.flatnonzero(colour == c) for c in range(len(by_colour))]
    scale = spread(tables)
    rng = np.random.default_rng(seed)
    reps = replicas
    hard = any(not np.isfinite(np.asarray(t)).all() for t in tables.tables)
    offsets = [
        [(sl.flat.ravel()[None, :] + base.size * np.arange(reps)[:, None]).ravel() for sl in c]
        for c in by_colour
    ]
    x = (rng.random((reps, n)) * sizes[None, :]).astype(np.intp)
    done, planned = 0, sweeps
    log_t = np.log(scale * t_start)
    while done < planned:
        # geometric from the current temperature to t_end over the sweeps still planned
        log_t += (np.log(scale * t_end) - log_t) / max(1, planned - done)
        temp = float(np.exp(log_t))
        for slots, vs, off in zip(by_colour, members, offsets):
            loc = _local(slots, x, base, off, hard)[:, vs]
            gumbel = -np.log(-np.log(rng.random(loc.shape)))
            x[:, vs] = np.argmax(loc / temp + np.where(valid[vs], gumbel, 0.0), axis=2)
        done += 1
        if time_limit is not None and done == 10:  # fit the rest of the schedule in time
            per = (time.perf_counter() - t0) / done
            planned = min(planned, done + max(1, int(0.9 * time_limit / per) - done))
    for _ in range(100):  # T = 0 until nothing changes
        changed = False
        for slots, vs, off in zip(by_colour, members, offsets):
            loc = _local(slots, x, base, off, hard)[:, vs]
            cur = np.take_along_axis(loc, x[:, vs, None], axis=2)[..., 0]
            new = np.argmax(loc, axis=2)
            better = np.take_along_axis(loc, new[..., None], axis=2)[..., 0] > cur
            if better.any():
                x[:, vs] = np.where(better, new, x[:, vs])
                changed = True
        done += 1
        if not changed:
            break
    values = tables.score(x)
    b = int(np.argmax(values))
    return AnnealResult(
        x[b].copy(), float(values[b]), reps, done, tuple(float(v) for v in values), scale
    )
