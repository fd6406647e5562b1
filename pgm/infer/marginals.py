"""Queries beyond MAP: the marginal of every unobserved variable, and log Z.

``marginals(graph, context, evidence)`` runs sum-product elimination
(:mod:`pgm.infer.sum_product`) along the same min-fill order as ``exact`` (cached per
evidence pattern), then one downward pass over the cliques: p(x_v | e) for every
unobserved ``v``, and log Z = log Σ_x exp(Σ_f φ_f(x, e)) (for a Bayesian network,
log P(e); with no evidence, 0). The joint is never built, and the elimination is costed
and refused beyond ``memory_budget`` before it starts, like ``exact``.

``method="contract"`` computes the same exact answers by tensor-network contraction
(:mod:`pgm.infer.tensor_network`): an optimised contraction tree and BLAS products, the
marginals by one backward pass; much faster where cliques are large (the UAI
benchmarks). Its memory budget counts every intermediate tensor it keeps.

``method="sample"`` gives the seeded Monte-Carlo estimate instead: marginals are the
frequencies of ``num_samples`` exact ancestral draws (Gibbs draws when the elimination
is beyond ``memory_budget``; ``stats["sampler"]`` says which), and log Z is an importance-sampling
estimate, ``log mean_m exp(score(x_m) − log q(x_m))`` over ``num_samples`` fresh draws
from q = the product of the estimated marginals (smoothed by one pseudo-count so that q
covers every state). It is unbiased for Z, and independent of the exact log Z that the
sampler's own elimination computes.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pgm.context import Context
from pgm.errors import ImpossibleEvidenceError, SpecError
from pgm.graph import FactorGraph
from pgm.infer.budget import DEFAULT_MEMORY_BUDGET, check_budget, out_of_memory
from pgm.infer.candidates import impossible_message
from pgm.infer.sample import sample_tables
from pgm.infer.sum_product import clique_marginals, eliminate
from pgm.infer.tensor_network import contract_tables, log_z_of_tables
from pgm.tables import LogTables, evaluate, logsumexp
from pgm.variables import Value

__all__ = ["METHODS", "Marginals", "log_partition", "marginals", "marginals_of_tables"]

METHODS = ("exact", "contract", "sample")


@dataclass(frozen=True, eq=False)
class Marginals:
    """Marginals of the unobserved variables and log Z.

    | field         | type                  | meaning                                      |
    |---------------|-----------------------|----------------------------------------------|
    | probs         | name → (size,) array  | p(x_v = value_i | evidence), sums to 1       |
    | log_partition | float                 | log Z (nats); for a BN: log P(evidence)      |
    | evidence      | name → value          | the observed variables                       |
    | method        | str                   | ``"exact"``, ``"contract"`` (both exact) or  |
    |               |                       | ``"sample"`` (an estimate)                   |
    | stats         | mapping               | ``induced_width``, ``largest_table``, times  |
    """

    probs: Mapping[str, np.ndarray]
    log_partition: float
    evidence: Mapping[str, Value] = field(default_factory=dict)
    method: str = "exact"
    stats: Mapping[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.probs:
            raise SpecError(
                f"no marginal for {name!r} (observed or unknown; have: {list(self.probs)})"
            )
        return self.probs[name]

    def to_dict(self, graph: FactorGraph) -> dict[str, Any]:
        """``{"marginals": {name: {state: prob}}, "log_partition"}`` (states as strings)."""
        return {
            "marginals": {
                name: {str(v): float(p) for v, p in zip(graph.variable(name).values, probs)}
                for name, probs in self.probs.items()
            },
            "log_partition": float(self.log_partition),
        }


def _check_method(method: str, num_samples: object) -> None:
    if method not in METHODS:
        raise SpecError(f"unknown marginals method {method!r}; known methods: {', '.join(METHODS)}")
    if isinstance(num_samples, bool) or not isinstance(num_samples, int) or num_samples < 1:
        raise SpecError(f"num_samples must be a positive integer, got {num_samples!r}")


def marginals(
    graph: FactorGraph,
    context: Context | Mapping[str, float] | None = None,
    evidence: Mapping[str, Value] | None = None,
    *,
    method: str = "exact",
    memory_budget: int = DEFAULT_MEMORY_BUDGET,
    num_samples: int = 10_000,
    seed: int = 0,
) -> Marginals:
    """p(x_v | evidence) of every unobserved variable, and log Z, at ``context``.

    Raises :class:`ImpossibleEvidenceError` when the evidence has probability zero and
    :class:`MemoryBudgetError` (before eliminating) when the largest table would exceed
    ``memory_budget`` bytes.
    """
    _check_method(method, num_samples)
    observed = graph.evidence_indices(evidence)
    t0 = time.perf_counter()
    tables = evaluate(graph, context).observe(observed)
    tables_ms = (time.perf_counter() - t0) * 1e3
    result = marginals_of_tables(
        graph,
        tables,
        method=method,
        memory_budget=memory_budget,
        num_samples=num_samples,
        seed=seed,
    )
    return Marginals(
        result.probs,
        result.log_partition,
        dict(evidence or {}),
        method,
        {**result.stats, "tables_ms": tables_ms},
    )


def log_partition(
    graph: FactorGraph,
    context: Context | Mapping[str, float] | None = None,
    evidence: Mapping[str, Value] | None = None,
    *,
    memory_budget: int = DEFAULT_MEMORY_BUDGET,
    method: str = "exact",
) -> float:
    """log Z = log Σ_x exp(Σ_f φ_f(x, evidence)) over the unobserved variables (nats).

    ``-inf`` when the evidence has probability zero (no error: log 0 is the answer).
    ``method``: ``"exact"`` (variable elimination) or ``"contract"`` (tensor network).
    """
    if method not in ("exact", "contract"):
        raise SpecError(f"unknown log_partition method {method!r}; known methods: exact, contract")
    tables = evaluate(graph, context).observe(graph.evidence_indices(evidence))
    if method == "contract":
        return log_z_of_tables(graph, tables, memory_budget)[0]
    order = graph.elimination_order(tables.observed_set)
    cost = check_budget("log_partition", tables, order, 1, memory_budget, graph)
    try:
        return eliminate(tables, order).log_z
    except MemoryError:
        raise out_of_memory("log_partition", cost, memory_budget) from None


def marginals_of_tables(
    graph: FactorGraph,
    tables: LogTables,
    *,
    method: str = "exact",
    memory_budget: int = DEFAULT_MEMORY_BUDGET,
    num_samples: int = 10_000,
    seed: int = 0,
) -> Marginals:
    """:func:`marginals` on already evaluated (and conditioned) ``tables``."""
    _check_method(method, num_samples)
    t0 = time.perf_counter()
    order = graph.elimination_order(tables.observed_set)
    observed = tables.observed_set
    free = [v for v in range(len(tables.sizes)) if v not in observed]
    probs: dict[int, np.ndarray] = {}
    if method == "contract":
        result = contract_tables(graph, tables, memory_budget)
        if not np.isfinite(result.log_z):
            raise ImpossibleEvidenceError(impossible_message(graph, tables))
        probs = {v: p for v, p in enumerate(result.probs) if p is not None}
        log_z = result.log_z
        stats = dict(result.stats)
    elif method == "exact":
        cost = check_budget("marginals", tables, order, 1, memory_budget, graph)
        try:
            elim = eliminate(tables, order)
            if not np.isfinite(elim.log_z):
                raise ImpossibleEvidenceError(impossible_message(graph, tables))
            cliques = clique_marginals(elim)
        except MemoryError:
            raise out_of_memory("marginals", cost, memory_budget) from None
        for i, b in enumerate(elim.buckets):
            if b.var in observed:
                continue
            drop = tuple(k for k, a in enumerate(b.axes) if a != b.var)
            logp = logsumexp(cliques[i], axis=drop) if drop else cliques[i]
            p = np.exp(logp)
            probs[b.var] = p / p.sum()
        log_z = elim.log_z
        stats: dict[str, Any] = {
            "induced_width": cost.induced_width,
            "largest_table": elim.largest_table,
        }
    else:
        rng = np.random.default_rng(seed)
        draws, how = sample_tables(
            graph, tables, order, num_samples, rng, memory_budget=memory_budget
        )
        if draws.shape[0] == 0:  # the exact pass found Z = 0
            raise ImpossibleEvidenceError(impossible_message(graph, tables))
        for v in free:
            probs[v] = np.bincount(draws[:, v], minlength=tables.sizes[v]) / num_samples
        log_z = _importance_log_z(tables, probs, num_samples, rng)
        stats = {"num_samples": num_samples, "sampler": how}
    names = graph.variable_names
    ordered = {names[v]: probs[v] for v in sorted(probs)}
    stats["search_ms"] = (time.perf_counter() - t0) * 1e3
    return Marginals(ordered, float(log_z), {}, method, stats)


def _importance_log_z(
    tables: LogTables, probs: dict[int, np.ndarray], num: int, rng: np.random.Generator
) -> float:
    """log of the importance-sampling estimate of Z with q = Π_v smoothed marginal."""
    n = len(tables.sizes)
    x = np.zeros((num, n), dtype=np.intp)
    log_q = np.zeros(num)
    for v, p in probs.items():
        q = (p * num + 1.0) / (num + p.size)
        x[:, v] = rng.choice(p.size, size=num, p=q)
        log_q += np.log(q[x[:, v]])
    w = tables.score(x) - log_q
    return float(logsumexp(w, axis=0) - np.log(num))
