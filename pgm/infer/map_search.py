"""Approximate MAP with a bound: the MPLP dual, annealing, tree-block moves.

``map_search(tables, ...)`` runs four stages on the tables (conditioned on evidence or
not) and answers the best assignment any of them found, with an upper bound:

1. :func:`pgm.infer.mplp.mplp`: block coordinate descent on the LP dual, which gives
   the **upper bound** on the MAP value and a decoding per sweep;
2. :func:`pgm.infer.tempering.tempering`: simulated annealing, compiled single-site
   heat-bath sweeps, several replicas (cooling from ``T_START`` to ``T_END`` times the
   tables' typical spread, :func:`pgm.infer.anneal.spread`);
3. :func:`pgm.infer.tree_blocks.tree_block_anneal` from the best so far: random tree
   blocks redrawn from their exact joint conditional at a falling temperature
   (``BLOCK_T_START`` to ``BLOCK_T_END`` times the spread), which moves whole trees of
   variables where hard constraints pin single ones (linkage);
4. :func:`pgm.infer.tree_blocks.tree_block_search`: exact re-optimisation of random
   tree blocks given the rest until ``patience`` moves gain nothing (never lowers the
   score).

All stages search the *floored* tables (:func:`pgm.infer.mplp.floored`: each ``-inf``
raised below every feasible total), so that on problems with hard zeros (linkage,
pedigrees) an infeasible assignment still moves towards fewer zeros — with ``-inf`` all
infeasible assignments tie and no move helps. Feasible totals are unchanged, so the
per-run values in ``stats`` are the true ones once feasible. The answer is never worse
than the best decoding of any stage, and its ``log_value`` is the true tables' total at
its assignment (``tables.score``; ``-inf`` if no stage found a feasible one).

Without ``time_limit`` only the caps (``max_iter``, ``sweeps``, ``block_moves``,
``rounds``, ``patience``) stop the stages, one run of stages 2–4 follows the dual, and
the result is the same for the same ``seed`` on every machine. With ``time_limit``
(seconds; the answer then depends on the machine's speed) the dual may use
``DUAL_SHARE`` of it, the first annealing ``ANNEAL_SHARE`` and the block annealing
``BLOCK_SHARE`` (both coolings fitted to their share), the greedy search the rest
until its patience runs out; while a fifth of the time is left and the bound is not
met, further runs (from the next seed, half the shares) try again, and the best of all
is kept. The shares and temperatures were fixed on the development problems Grids_26,
Grids_18, linkage_16 and linkage_21 (docs/pgm.md). ``stats`` reports every stage: the
dual's sweeps and whether it stalled, each run's annealing sweeps and values, its block
moves, its greedy moves and why they stopped, and ``gap`` = bound − value (0: the MAP
is proven).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from pgm.errors import SpecError
from pgm.graph import FactorGraph
from pgm.infer.anneal import spread
from pgm.infer.loopy_bp import _one_changes, merge_subsumed
from pgm.infer.mplp import check_mplp_options, floored, mplp
from pgm.infer.tree_blocks import check_search_options, tree_block_anneal, tree_block_search
from pgm.tables import LogTables

__all__ = [
    "ANNEAL_SHARE",
    "BLOCK_SHARE",
    "BLOCK_T_END",
    "BLOCK_T_START",
    "DUAL_SHARE",
    "T_END",
    "T_START",
    "MapSearch",
    "MapSearchResult",
    "map_search",
]

DUAL_SHARE = 0.1
"""Share of ``time_limit`` the dual may use (its bound tightens slowly after that)."""
ANNEAL_SHARE = 0.6
"""Share of ``time_limit`` for the annealing; the tree-block search gets the rest."""
T_START = 1.5
"""The annealing's first temperature, times the tables' typical spread (nats)."""
T_END = 0.1
"""Its last temperature, times the same spread (fixed on Grids_26 and Grids_18)."""
BLOCK_SHARE = 0.1
"""Share of ``time_limit`` for the tree-block annealing after the single-site one."""
BLOCK_T_START = 3.0
"""The tree-block annealing's first temperature, times the spread (linkage_16, 21)."""
BLOCK_T_END = 0.1
"""Its last temperature, times the spread."""


@dataclass(frozen=True, eq=False)
class MapSearchResult:
    """The best assignment found and what bounds it.

    | field      | type      | meaning                                                 |
    |------------|-----------|---------------------------------------------------------|
    | assignment | (n,) int  | value indices of the best assignment                    |
    | log_value  | float     | its total log-potential (nats; a lower bound on the MAP) |
    | upper      | float     | the dual's upper bound on the MAP value (nats)          |
    | gap        | float     | ``upper − log_value`` (≥ 0; 0 = proven optimal)         |
    | stats      | mapping   | per stage: iterations, values, times (module doc)       |
    """

    assignment: np.ndarray
    log_value: float
    upper: float
    gap: float
    stats: dict[str, Any]


def _share(time_limit: float | None, share: float, t0: float) -> float | None:
    if time_limit is None:
        return None
    left = time_limit - (time.perf_counter() - t0)
    return max(1e-3, min(left, share * time_limit))


def map_search(
    tables: LogTables,
    *,
    max_iter: int = 300,
    sweeps: int = 20000,
    replicas: int = 4,
    block_moves: int = 300,
    rounds: int = 200,
    patience: int = 20,
    seed: int = 0,
    time_limit: float | None = None,
) -> MapSearchResult:
    """The three stages of the module doc on ``tables``; the best assignment and the bound."""
    # imported here, not with the module: the compiled annealing brings numba (its import
    # and cache load), which `import pgm` and exact inference should not pay
    from pgm.infer.tempering import flatten, tempering

    _check(max_iter, sweeps, replicas, block_moves, rounds, patience, seed, time_limit)
    t0 = time.perf_counter()
    # every stage searches the floored tables: a hard zero costs more than any feasible
    # difference, so an infeasible assignment moves towards fewer zeros (with -inf all
    # infeasible ones tie and nothing moves); feasible totals are unchanged
    work = floored(tables)
    dual = mplp(work, max_iter=max_iter, time_limit=_share(time_limit, DUAL_SHARE, t0))
    t1 = time.perf_counter()
    x = dual.assignment
    value = float(work.score(x[None])[0])
    merged = merge_subsumed(work) if sweeps else work
    flat = flatten(merged) if sweeps else None
    # the temperatures follow the true tables' spread: a floored zero's depth would
    # make every temperature so hot that the cooling is all noise (linkage)
    scale = spread(tables)
    runs: list[dict[str, Any]] = []
    while True:
        r0 = time.perf_counter()
        run: dict[str, Any] = {"seed": seed + len(runs)}
        start, start_value = x, value
        if sweeps:
            share = ANNEAL_SHARE if not runs else ANNEAL_SHARE * 0.5
            annealed = tempering(
                merged,
                sweeps=sweeps,
                replicas=replicas,
                t_min=T_END,
                t_max=T_START,
                exchange=False,
                seed=run["seed"],
                time_limit=_share(time_limit, share, t0),
                scale=scale,
                flat=flat,
            )
            # scored on unmerged tables (the annealing ran on merged ones: other rounding)
            hot = float(work.score(annealed.assignment[None])[0])
            run.update(
                anneal_sweeps=annealed.sweeps,
                anneal_best=hot,
                anneal_median=float(np.median(annealed.values)),
            )
            if hot > start_value or not runs:  # a fresh start even when it is lower
                start, start_value = annealed.assignment, hot
        if block_moves:
            share = BLOCK_SHARE if len(runs) < 1 else BLOCK_SHARE * 0.5
            blocks = tree_block_anneal(
                work,
                start,
                rounds=block_moves,
                t_start=BLOCK_T_START * scale,
                t_end=BLOCK_T_END * scale,
                seed=run["seed"],
                time_limit=_share(time_limit, share, t0),
            )
            run.update(block_moves=blocks.rounds, block_best=blocks.log_value)
            if blocks.log_value > start_value:
                start, start_value = blocks.assignment, blocks.log_value
        left = None if time_limit is None else max(1e-3, time_limit - (time.perf_counter() - t0))
        search = tree_block_search(
            work, start, rounds=rounds, patience=patience, seed=run["seed"], time_limit=left
        )
        run.update(
            start=start_value,
            value=search.log_value,
            rounds=search.rounds,
            stopped=search.stopped,
            block_share=search.block_mean,
            ms=(time.perf_counter() - r0) * 1e3,
        )
        runs.append(run)
        if search.log_value > value:
            x, value = search.assignment, search.log_value
        if value >= dual.upper - 1e-9 * max(1.0, abs(value)):
            break  # the bound is met: proven optimal, nothing left to find
        # with a time limit, fresh runs (annealing from new seeds) while a fifth is left
        if time_limit is None or not sweeps:
            break
        if time_limit - (time.perf_counter() - t0) < 0.2 * time_limit:
            break
    value = float(tables.score(x[None])[0])  # the true total (-inf: still infeasible)
    upper = max(dual.upper, value) if np.isfinite(value) else dual.upper
    stats: dict[str, Any] = {
        "dual": {
            "iterations": dual.iterations,
            "converged": dual.converged,
            "upper": dual.upper,
            "decoded": dual.log_value,
            "ms": (t1 - t0) * 1e3,
        },
        "runs": runs,
        "log_value": value,
        "upper_bound": upper,
        "gap": upper - value if np.isfinite(value) else math.inf,
    }
    return MapSearchResult(x, value, float(upper), float(stats["gap"]), stats)


def _check(max_iter, sweeps, replicas, block_moves, rounds, patience, seed, time_limit) -> None:
    check_mplp_options(max_iter, 0.0, time_limit, "map_search")
    if isinstance(block_moves, bool) or not isinstance(block_moves, int) or block_moves < 0:
        raise SpecError(
            f"map_search: block_moves must be a non-negative integer, got {block_moves!r}"
        )
    from pgm.infer.tempering import check_tempering_options

    check_tempering_options(sweeps, replicas, 1.0, 1.0, "map_search")
    check_search_options(rounds, patience, seed, "map_search")


@dataclass(frozen=True)
class MapSearch:
    """Approximate MAP with an upper bound: MPLP dual, annealing, tree-block search.

    | option     | default | meaning                                                  |
    |------------|---------|----------------------------------------------------------|
    | max_iter   | 300     | dual sweeps at most                                      |
    | sweeps     | 20000   | annealing sweeps (0: no annealing)                       |
    | replicas   | 4       | annealing replicas run at once                           |
    | block_moves| 300     | tree-block annealing moves (0: none)                     |
    | rounds     | 200     | tree-block moves at most                                 |
    | patience   | 20      | moves in a row without improvement before stopping       |
    | seed       | 0       | seeds the annealing and the blocks                       |
    | time_limit | None    | seconds for all three stages (None: caps only)           |

    ``stats`` holds each stage's report, ``upper_bound`` and ``gap``
    (:func:`map_search`). With ``top_k > 1`` ranks 2..k are the assignments one variable
    away from the best (a heuristic, as ``bp``'s: no k-best guarantee).
    """

    name: ClassVar[str] = "search"
    max_iter: int = 300
    sweeps: int = 20000
    replicas: int = 4
    block_moves: int = 300
    rounds: int = 200
    patience: int = 20
    seed: int = 0
    time_limit: float | None = None

    def __post_init__(self) -> None:
        _check(
            self.max_iter,
            self.sweeps,
            self.replicas,
            self.block_moves,
            self.rounds,
            self.patience,
            self.seed,
            self.time_limit,
        )

    def search(
        self, graph: FactorGraph, tables: LogTables, top_k: int
    ) -> tuple[np.ndarray, dict[str, Any]]:
        del graph
        result = map_search(
            tables,
            max_iter=self.max_iter,
            sweeps=self.sweeps,
            replicas=self.replicas,
            block_moves=self.block_moves,
            rounds=self.rounds,
            patience=self.patience,
            seed=self.seed,
            time_limit=self.time_limit,
        )
        found = result.assignment[None]
        if top_k > 1:  # ranks 2..k: one variable away from the best (a heuristic, as bp's)
            found = np.concatenate([found, _one_changes(result.assignment, tables.sizes)])
        return found, {"method": "map-search", **result.stats}
