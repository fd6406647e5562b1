"""Replica-exchange Monte Carlo (parallel tempering) for MAP, compiled single-site sweeps.

``tempering(tables, ...)`` runs ``replicas`` heat-bath chains over the variables, one
per temperature of a geometric ladder from ``t_min`` to ``t_max`` (multiples of the
tables' typical spread, :func:`pgm.infer.anneal.spread`), and after every sweep offers
each pair of neighbouring temperatures an exchange of their states, accepted with the
Metropolis probability ``min(1, exp((1/T_i − 1/T_j)(E_j − E_i)))`` (``E``: a state's
total log-potential, the quantity maximised): hot chains cross the barriers of a
frustrated problem (a spin glass) and hand their states down to the cold ones, which
settle into the deep optima. With ``exchange=False`` every chain instead follows one
geometric cooling from ``t_max`` to ``t_min`` over the sweeps (simulated annealing).
The best state any chain visited is kept, then finished by ``T = 0`` sweeps (each
variable to its best value given the rest) until nothing changes.

Why compiled: a sweep visits every variable of every replica, and per visit it sums the
slices of the variable's tables at the other variables' values — a handful of
multiply-adds. One ``numba`` kernel loops over a flat layout of the tables (per
variable its incidence rows: a table's offset, the variable's stride, the other
members and their strides), so tables of any arity and domain size work and a sweep
is sequential (Gibbs in variable order: no colouring needed). Measured on Grids_18
(``benchmarks/bench_map_anneal.py``, process CPU time): 83–84 ns per variable visit
against 150–201 ns for the numpy colour-class sweeps of :mod:`pgm.infer.anneal` —
1.8–2.4× more sweeps per second, not more.

Randomness comes from a xorshift64* generator inside the kernel whose 64-bit state is
drawn from ``numpy.random.default_rng(seed)``: the same seed and sweep count give the
same answer (tested); with ``time_limit`` the sweeps run in chunks of about 0.1 s until
the limit, the annealing's cooling refitted after each to end at ``t_min`` in time, and
the answer then depends on the machine's speed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from pgm.errors import SpecError
from pgm.tables import LogTables

__all__ = [
    "FIT_SWEEPS",
    "FlatTables",
    "TemperingResult",
    "check_tempering_options",
    "flatten",
    "tempering",
]

FIT_SWEEPS = 5
"""With a time limit, the sweeps run after the first before the cooling is refitted."""


@dataclass(frozen=True, eq=False)
class FlatTables:
    """The tables in the flat layout the kernel reads, one row per *incidence* (a
    variable in a factor's scope), so that a visit follows two indirections at most.

    | field   | shape      | meaning                                                      |
    |---------|------------|--------------------------------------------------------------|
    | sizes   | (n,) int64 | domain sizes                                                 |
    | vptr    | (n+1,)     | variable v's incidences are rows vptr[v]:vptr[v+1]           |
    | itoff   | (I,)       | the incidence's table: its first entry in ``tab``            |
    | istride | (I,)       | the C-order stride of the variable's axis in that table      |
    | optr    | (I+1,)     | the other scope members of incidence i: optr[i]:optr[i+1]    |
    | ovar    | (O,)       | those members                                                |
    | ostride | (O,)       | their strides                                                |
    | tab     | (E,) f64   | every table's entries, C order (nats; finite)                |
    """

    sizes: np.ndarray
    vptr: np.ndarray
    itoff: np.ndarray
    istride: np.ndarray
    optr: np.ndarray
    ovar: np.ndarray
    ostride: np.ndarray
    tab: np.ndarray

    def parts(self) -> tuple[np.ndarray, ...]:
        """The arrays in the kernel's argument order."""
        return (self.sizes, self.vptr, self.itoff, self.istride, self.optr, self.ovar,
                self.ostride, self.tab)  # fmt: skip


def flatten(tables: LogTables) -> FlatTables:
    """``tables`` (every entry finite: floor hard zeros first) in the kernel's layout;
    scope-less tables are left out (they add a constant)."""
    n = len(tables.sizes)
    scoped = [
        (a, np.ascontiguousarray(t, dtype=np.float64))
        for a, t in zip(tables.axes, tables.tables)
        if a
    ]
    if any(not np.isfinite(t).all() for _, t in scoped):
        raise SpecError("tempering: tables must be finite (floor the hard zeros first)")
    offsets = np.zeros(len(scoped), dtype=np.int64)
    offsets[1:] = np.cumsum([t.size for _, t in scoped])[:-1]
    rows: list[list[tuple[int, int, list[tuple[int, int]]]]] = [[] for _ in range(n)]
    for (a, t), off in zip(scoped, offsets.tolist()):
        strides = [st // t.itemsize for st in t.strides]
        for j, v in enumerate(a):
            others = [(u, strides[k]) for k, u in enumerate(a) if k != j]
            rows[v].append((off, strides[j], others))
    flat_rows = [row for per_var in rows for row in per_var]
    vptr = np.zeros(n + 1, dtype=np.int64)
    vptr[1:] = np.cumsum([len(r) for r in rows])
    optr = np.zeros(len(flat_rows) + 1, dtype=np.int64)
    optr[1:] = np.cumsum([len(o) for _, _, o in flat_rows])
    pairs = [p for _, _, o in flat_rows for p in o]
    return FlatTables(
        np.asarray(tables.sizes, dtype=np.int64),
        vptr,
        np.array([r[0] for r in flat_rows], dtype=np.int64),
        np.array([r[1] for r in flat_rows], dtype=np.int64),
        optr,
        np.array([p[0] for p in pairs], dtype=np.int64),
        np.array([p[1] for p in pairs], dtype=np.int64),
        np.concatenate([t.ravel() for _, t in scoped]) if scoped else np.zeros(0),
    )


@dataclass(frozen=True, eq=False)
class TemperingResult:
    """The best state the chains visited, finished by ``T = 0`` sweeps.

    | field      | type       | meaning                                              |
    |------------|------------|------------------------------------------------------|
    | assignment | (n,) int   | value indices                                        |
    | log_value  | float      | its total log-potential (``tables.score``, nats)     |
    | sweeps     | int        | sweeps run by every chain (``T = 0`` ones excluded)  |
    | temperatures | tuple    | the ladder (nats; ``exchange=False``: the cooling's ends) |
    | accepted   | tuple      | per neighbouring pair, the share of exchanges taken  |
    | values     | tuple      | each chain's final value                             |
    | scale      | float      | the spread the temperatures multiply (nats)          |
    """

    assignment: np.ndarray
    log_value: float
    sweeps: int
    temperatures: tuple[float, ...]
    accepted: tuple[float, ...]
    values: tuple[float, ...]
    scale: float


@njit(cache=True, inline="always")
def _next(state):
    s = state[0]
    s ^= s >> np.uint64(12)
    s ^= s << np.uint64(25)
    s ^= s >> np.uint64(27)
    state[0] = s
    return float((s * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def _visit(x, r, v, temp, sizes, vptr, itoff, istride, optr, ovar, ostride, tab, state, loc):
    """Redraw variable ``v`` of replica ``r`` at temperature ``temp`` (0: its best
    value); returns the change of the total."""
    d = sizes[v]
    for a in range(d):
        loc[a] = 0.0
    for i in range(vptr[v], vptr[v + 1]):
        base = itoff[i]
        for k in range(optr[i], optr[i + 1]):
            base += x[r, ovar[k]] * ostride[k]
        s = istride[i]
        for a in range(d):
            loc[a] += tab[base + a * s]
    old = x[r, v]
    top = 0
    for a in range(1, d):
        if loc[a] > loc[top]:
            top = a
    new = top
    if temp > 0.0:
        total = 0.0
        for a in range(d):
            loc[d + a] = np.exp((loc[a] - loc[top]) / temp)
            total += loc[d + a]
        u = _next(state) * total
        new = d - 1
        for a in range(d):
            u -= loc[d + a]
            if u < 0.0:
                new = a
                break
    elif loc[old] >= loc[top]:
        new = old  # ties keep the current value: T = 0 sweeps then stop
    x[r, v] = new
    return loc[new] - loc[old]


@njit(cache=True)
def _sweeps(x, energy, ladder, slot, schedule, exchange, f, state, best_x, best_e, tried, taken):
    """Run ``len(schedule)`` sweeps: the chain at ladder position k is replica
    ``slot[k]`` at temperature ``ladder[k] * schedule[s]``; then neighbouring pairs
    (even pairs on even sweeps, odd on odd) may exchange. Tracks the best state."""
    sizes, vptr, itoff, istride, optr, ovar, ostride, tab = f
    n = x.shape[1]
    loc = np.zeros(2 * max(1, sizes.max()))
    k_count = ladder.shape[0]
    for s in range(schedule.shape[0]):
        for k in range(k_count):
            r = slot[k]
            temp = ladder[k] * schedule[s]
            e = energy[r]
            for v in range(n):
                if sizes[v] > 1:
                    e += _visit(x, r, v, temp, sizes, vptr, itoff, istride, optr, ovar,
                                ostride, tab, state, loc)  # fmt: skip
            energy[r] = e
            if e > best_e[0]:
                best_e[0] = e
                best_x[:] = x[r]
        if exchange:
            for k in range(s % 2, k_count - 1, 2):
                a, b = slot[k], slot[k + 1]
                tried[k] += 1
                delta = (1.0 / ladder[k] - 1.0 / ladder[k + 1]) * (energy[b] - energy[a])
                if delta >= 0.0 or _next(state) < np.exp(delta):
                    slot[k], slot[k + 1] = b, a
                    taken[k] += 1


@njit(cache=True)
def _polish(x, f, state, limit):
    """``T = 0`` sweeps over replica 0 until nothing changes (at most ``limit``)."""
    sizes, vptr, itoff, istride, optr, ovar, ostride, tab = f
    loc = np.zeros(2 * max(1, sizes.max()))
    done = 0
    for _ in range(limit):
        done += 1
        gain = 0.0
        for v in range(x.shape[1]):
            if sizes[v] > 1:
                gain += _visit(x, 0, v, 0.0, sizes, vptr, itoff, istride, optr, ovar,
                               ostride, tab, state, loc)  # fmt: skip
        if gain <= 0.0:
            break
    return done


def check_tempering_options(
    sweeps: object, replicas: object, t_min: object, t_max: object, where: str
) -> None:
    """Clear errors for the options (``where`` names the caller)."""
    for name, value, low in (("sweeps", sweeps, 0), ("replicas", replicas, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise SpecError(f"{where}: {name} must be an integer >= {low}, got {value!r}")
    for name, value in (("t_min", t_min), ("t_max", t_max)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise SpecError(f"{where}: {name} must be a positive number, got {value!r}")
    if t_min > t_max:
        raise SpecError(f"{where}: t_min ({t_min!r}) must not exceed t_max ({t_max!r})")


def tempering(
    tables: LogTables,
    *,
    sweeps: int = 2000,
    replicas: int = 16,
    t_min: float = 0.05,
    t_max: float = 1.0,
    exchange: bool = True,
    seed: int = 0,
    time_limit: float | None = None,
    scale: float = 1.0,
    start: np.ndarray | None = None,
    flat: FlatTables | None = None,
) -> TemperingResult:
    """Parallel tempering (or annealing) on finite ``tables`` (module doc).

    ``scale`` (nats) multiplies ``t_min`` / ``t_max``; ``start`` (n,) seeds every chain
    (else uniform random states); ``flat``: :func:`flatten` of ``tables``, if at hand.
    With ``time_limit`` (seconds) the sweeps stop at it, ``sweeps`` at most.
    """
    check_tempering_options(sweeps, replicas, t_min, t_max, "tempering")
    t0 = time.perf_counter()
    f = flat if flat is not None else flatten(tables)
    parts = f.parts()
    rng = np.random.default_rng(seed)
    state = np.array([rng.integers(1, 2**63, dtype=np.uint64)], dtype=np.uint64)
    n = len(f.sizes)
    if start is None:
        x = (rng.random((replicas, n)) * f.sizes[None, :]).astype(np.int64)
    else:
        x = np.repeat(np.asarray(start, dtype=np.int64)[None, :], replicas, axis=0)
    energy = tables.score(x)
    b = int(np.argmax(energy))
    best_x, best_e = x[b].copy(), np.array([energy[b]])
    if exchange:
        ladder = (
            scale * np.geomspace(t_min, t_max, replicas)
            if replicas > 1
            else np.array([scale * t_min])
        )
    else:
        ladder = np.full(replicas, scale)
    # the cooling, geometric from (sweep `anchor`, log temperature `log_t`) to t_min at
    # the last planned sweep; computed per chunk (a schedule of 10^8 sweeps is no array)
    anchor, log_t = 0, float(np.log(t_max))
    slot = np.arange(replicas, dtype=np.int64)
    tried = np.zeros(max(replicas - 1, 1), dtype=np.int64)
    taken = np.zeros_like(tried)
    done, planned = 0, sweeps
    # with a time limit: one sweep (which compiles the kernel on a cold cache), then
    # FIT_SWEEPS, then chunks of about a tenth of a second; after each, the cooling is
    # refitted to the time left at the wall-clock rate since the first sweep, so a
    # machine that slows down or speeds up still gets a whole schedule ending at t_min
    chunk = 1 if time_limit is not None else max(sweeps, 1)
    r0 = t0
    while done < planned:
        step = min(chunk, planned - done)
        if exchange:
            schedule = np.ones(step)  # a fixed ladder
        else:
            at = np.arange(done, done + step) - anchor
            share = at / max(planned - 1 - anchor, 1)
            schedule = np.exp(log_t + (np.log(t_min) - log_t) * np.minimum(share, 1.0))
        _sweeps(x, energy, ladder, slot, schedule, exchange, parts, state,
                best_x, best_e, tried, taken)  # fmt: skip
        done += step
        if time_limit is None:
            continue
        now = time.perf_counter()
        if now - t0 > time_limit:
            break
        if done == 1:
            r0, chunk = now, FIT_SWEEPS
            continue
        per = (now - r0) / (done - 1)
        chunk = max(1, min(int(0.1 / max(per, 1e-9)), 1000))
        if exchange:
            continue
        fit = min(sweeps, max(done + 1, done + int(0.95 * (time_limit - (now - t0)) / per)))
        if fit != planned:  # re-anchor the cooling at the current temperature
            share = (done - anchor) / max(planned - 1 - anchor, 1)
            log_t = log_t + (np.log(t_min) - log_t) * min(share, 1.0)
            anchor, planned = done, fit
    values = tables.score(x)
    polished = best_x[None, :].copy()
    _polish(polished, parts, state, 1000)
    value = float(tables.score(polished)[0])
    return TemperingResult(
        polished[0].astype(np.intp),
        value,
        done,
        tuple(float(t) for t in (ladder if exchange else scale * np.array([t_max, t_min]))),
        tuple(float(a) / max(1, int(t)) for a, t in zip(taken, tried)) if exchange else (),
        tuple(float(v) for v in values),
        float(scale),
    )
