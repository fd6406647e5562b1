"""Fit a factor graph's neural factors to a training mapping (cross-entropy).

Every neural factor of :mod:`pgm` is a conditional log-probability
``log p(own | other scope variables, context)``. Fitting one is a classification
problem: each mapping row gives the context values (E, B), the values of the other
scope variables (one-hot) and the target value of the factor's own variable. Training on
the rows of a combination is training on that combination's empirical parameter
distribution, so the cross-entropy minimised here is the one of SPEC §7.

Held-out evaluation
-------------------
A seeded fraction of the rows is held out; the factors are trained on the rest and the
held-out log-likelihood (nats per row, summed over the factors, i.e. the graph's joint
log-likelihood when its factors form a directed model as the presets do) is reported
against two baselines: uniform over each variable's domain, and each parameter's
marginal frequency in the training rows (add-one smoothed). The shipped model is then
trained again on *all* rows with the same settings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

__all__ = ["FitConfig", "FactorFit", "FitReport", "fit_graph", "heldout_report"]


@dataclass(frozen=True)
class FitConfig:
    """Training settings.

    ================  =======  ==================================================
    epochs            300      full-batch Adam steps per factor
    learning_rate     0.03     Adam step size
    weight_decay      0.1      L2 penalty (Adam's ``weight_decay``)
    holdout_fraction  0.2      rows held out by :func:`heldout_report`
    seed              0        row split and training order
    ================  =======  ==================================================
    """

    epochs: int = 300
    learning_rate: float = 0.03
    weight_decay: float = 0.1
    holdout_fraction: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        if self.epochs < 1:
            raise ValueError(f"epochs: expected an integer >= 1, got {self.epochs}")
        if not (self.learning_rate > 0):
            raise ValueError(f"learning_rate: expected > 0, got {self.learning_rate}")
        if not (0.0 < self.holdout_fraction < 1.0):
            raise ValueError(f"holdout_fraction: expected in (0, 1), got {self.holdout_fraction}")


@dataclass(frozen=True)
class FactorFit:
    """Per-factor result: mean log-likelihood (nats/row) of the model and the baselines."""

    factor: str
    train_loglik: float
    heldout_loglik: float
    uniform_loglik: float
    marginal_loglik: float


@dataclass(frozen=True)
class FitReport:
    """Held-out comparison, summed over factors (nats per row)."""

    rows_train: int
    rows_heldout: int
    factors: tuple[FactorFit, ...] = field(default_factory=tuple)

    @property
    def heldout_loglik(self) -> float:
        return sum(f.heldout_loglik for f in self.factors)

    @property
    def uniform_loglik(self) -> float:
        return sum(f.uniform_loglik for f in self.factors)

    @property
    def marginal_loglik(self) -> float:
        return sum(f.marginal_loglik for f in self.factors)

    def as_dict(self) -> dict[str, Any]:
        return {
            "rows_train": self.rows_train,
            "rows_heldout": self.rows_heldout,
            "heldout_loglik": self.heldout_loglik,
            "uniform_loglik": self.uniform_loglik,
            "marginal_loglik": self.marginal_loglik,
            "factors": [f.__dict__ for f in self.factors],
        }


def _value_index(values: Sequence[Any], value: Any, variable: str, row: int) -> int:
    for i, v in enumerate(values):
        if isinstance(v, (int, float)) and isinstance(value, (int, float)):
            if math.isclose(float(v), float(value), rel_tol=1e-6, abs_tol=1e-9):
                return i
        elif v == value:
            return i
    raise ValueError(f"row {row}: {variable}={value!r} is not in its domain {list(values)}")


def _design(graph, factor, rows: Sequence[Mapping[str, Any]]):
    """(context (N, C), one-hot of other scope variables (N, D), target indices (N,))."""
    domains = [graph.variable(n).values for n in factor.scope]
    n = len(rows)
    ctx = np.zeros((n, len(factor.context)), dtype=np.float32)
    onehot = np.zeros((n, sum(len(d) for d in domains[1:])), dtype=np.float32)
    target = np.zeros(n, dtype=np.int64)
    for r, row in enumerate(rows):
        for j, name in enumerate(factor.context):
            if name not in row:
                raise ValueError(f"row {r}: no value for context {name!r}")
            ctx[r, j] = float(row[name])
        target[r] = _value_index(domains[0], row[factor.scope[0]], factor.scope[0], r)
        offset = 0
        for name, dom in zip(factor.scope[1:], domains[1:]):
            onehot[r, offset + _value_index(dom, row[name], name, r)] = 1.0
            offset += len(dom)
    return torch.from_numpy(ctx), torch.from_numpy(onehot), torch.from_numpy(target)


def _train_factor(graph, factor, rows, config: FitConfig) -> float:
    """Train one factor's network in place; return its mean training log-likelihood."""
    network = graph.factor(factor.name).network
    ctx, onehot, target = _design(graph, factor, rows)
    with torch.no_grad():
        if ctx.shape[1]:
            network.context_shift.copy_(ctx.mean(dim=0))
            network.context_scale.copy_(ctx.std(dim=0, correction=0).clamp_min(1e-3))
    torch.manual_seed(config.seed)  # Adam itself draws nothing; kept for determinism of ops
    optim = torch.optim.Adam(
        network.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
    )
    network.train()
    loss = torch.tensor(0.0)
    for _ in range(config.epochs):
        optim.zero_grad()
        loss = torch.nn.functional.nll_loss(network(ctx, onehot), target)
        loss.backward()
        optim.step()
    network.eval()
    return -float(loss.detach())


def _mean_loglik(graph, factor, rows) -> float:
    network = graph.factor(factor.name).network
    ctx, onehot, target = _design(graph, factor, rows)
    with torch.inference_mode():
        logp = network(ctx, onehot)
    return float(logp[torch.arange(len(target)), target].mean())


def fit_graph(graph, rows: Sequence[Mapping[str, Any]], config: FitConfig = FitConfig()) -> dict:
    """Train every neural factor of ``graph`` on ``rows`` in place.

    ``rows`` are mappings with a value for every context and every scope variable (a
    mapping CSV read by :func:`training.mapping.read_mapping`). Returns factor name →
    mean training log-likelihood (nats per row).
    """
    if not rows:
        raise ValueError("rows: expected at least one training row")
    return {f.name: _train_factor(graph, f, rows, config) for f in graph.neural_factors()}


def heldout_report(
    graph_factory, rows: Sequence[Mapping[str, Any]], config: FitConfig = FitConfig()
) -> FitReport:
    """Train a fresh graph (``graph_factory()``) on a seeded split and compare held-out fit."""
    rng = np.random.default_rng(config.seed)
    order = rng.permutation(len(rows))
    n_hold = max(1, int(round(config.holdout_fraction * len(rows))))
    if n_hold >= len(rows):
        raise ValueError(f"rows: {len(rows)} rows are too few to hold {n_hold} out")
    held = [rows[i] for i in order[:n_hold]]
    train = [rows[i] for i in order[n_hold:]]
    graph = graph_factory()
    train_ll = fit_graph(graph, train, config)
    fits = []
    for f in graph.neural_factors():
        own = f.scope[0]
        values = graph.variable(own).values
        counts = np.ones(len(values))
        for r, row in enumerate(train):
            counts[_value_index(values, row[own], own, r)] += 1.0
        marginal = np.log(counts / counts.sum())
        held_idx = [_value_index(values, row[own], own, r) for r, row in enumerate(held)]
        fits.append(
            FactorFit(
                factor=f.name,
                train_loglik=train_ll[f.name],
                heldout_loglik=_mean_loglik(graph, f, held),
                uniform_loglik=-math.log(len(values)),
                marginal_loglik=float(np.mean(marginal[held_idx])),
            )
        )
    return FitReport(rows_train=len(train), rows_heldout=len(held), factors=tuple(fits))
