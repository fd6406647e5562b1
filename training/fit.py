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

Regularisation by cross-validation
----------------------------------
Each factor is its own classifier, so each gets its own L2 weight decay, chosen by
seeded k-fold cross-validation over a grid (:func:`select_weight_decays`): the value
with the best mean held-out log-likelihood of that factor wins (ties go to the larger
value). One decay for every factor under-fits some and over-fits others: the shipped
mappings have 7 rows per (E, B), and with the former fixed 0.1 the fig5 step-length
factors were pulled to their marginals, so the inferred step lengths hardly followed B
(docs/training.md, "Regularisation"). :func:`heldout_report` selects on its training
split only, so its held-out figures are not used for the choice. The (folds × grid)
networks of a factor are trained together as one stacked model by default
(:mod:`training.fit_batched`; ``batched=False`` is the one-by-one reference), and a fit
runs on one torch thread (:mod:`training.torch_threads`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import torch

from training.fit_batched import train_stacked
from training.torch_threads import one_thread

__all__ = [
    "DEFAULT_WEIGHT_DECAY_GRID",
    "FactorFit",
    "FitConfig",
    "FitReport",
    "WeightDecaySelection",
    "fit_graph",
    "heldout_report",
    "select_weight_decays",
]

#: Weight decays tried per factor by :func:`select_weight_decays`.
DEFAULT_WEIGHT_DECAY_GRID: tuple[float, ...] = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3)


@dataclass(frozen=True)
class FitConfig:
    """Training settings.

    ================  =======  ==================================================
    epochs            300      full-batch Adam steps per factor
    learning_rate     0.03     Adam step size
    weight_decay      0.1      L2 penalty (Adam's ``weight_decay``) of a factor
                               that no selection gave a value
    holdout_fraction  0.2      rows held out by :func:`heldout_report`
    folds             5        cross-validation folds of :func:`select_weight_decays`
    seed              0        row split and training order
    ================  =======  ==================================================
    """

    epochs: int = 300
    learning_rate: float = 0.03
    weight_decay: float = 0.1
    holdout_fraction: float = 0.2
    folds: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        if self.epochs < 1:
            raise ValueError(f"epochs: expected an integer >= 1, got {self.epochs}")
        if not (self.learning_rate > 0):
            raise ValueError(f"learning_rate: expected > 0, got {self.learning_rate}")
        if not (0.0 < self.holdout_fraction < 1.0):
            raise ValueError(f"holdout_fraction: expected in (0, 1), got {self.holdout_fraction}")
        if not (self.weight_decay >= 0):
            raise ValueError(f"weight_decay: expected >= 0, got {self.weight_decay}")
        if isinstance(self.folds, bool) or not isinstance(self.folds, int) or self.folds < 2:
            raise ValueError(f"folds: expected an integer >= 2, got {self.folds!r}")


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
    weight_decays: dict[str, float] = field(default_factory=dict)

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
            "weight_decays": dict(self.weight_decays),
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


def _train_factor(graph, factor, rows, config: FitConfig, weight_decay: float) -> float:
    """Train one factor's network in place; return its mean training log-likelihood."""
    network = graph.factor(factor.name).network
    ctx, onehot, target = _design(graph, factor, rows)
    with torch.no_grad():
        if ctx.shape[1]:
            network.context_shift.copy_(ctx.mean(dim=0))
            network.context_scale.copy_(ctx.std(dim=0, correction=0).clamp_min(1e-3))
    torch.manual_seed(config.seed)  # Adam itself draws nothing; kept for determinism of ops
    optim = torch.optim.Adam(
        network.parameters(), lr=config.learning_rate, weight_decay=weight_decay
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


def fit_graph(
    graph,
    rows: Sequence[Mapping[str, Any]],
    config: FitConfig = FitConfig(),
    weight_decays: Mapping[str, float] | None = None,
) -> dict:
    """Train every neural factor of ``graph`` on ``rows`` in place.

    ``rows`` are mappings with a value for every context and every scope variable (a
    mapping CSV read by :func:`training.mapping.read_mapping`). ``weight_decays`` maps
    factor names to their L2 penalty (e.g. :attr:`WeightDecaySelection.chosen`); a factor
    it does not name gets ``config.weight_decay``. Returns factor name → mean training
    log-likelihood (nats per row).
    """
    if not rows:
        raise ValueError("rows: expected at least one training row")
    decays = dict(weight_decays or {})
    unknown = set(decays) - {f.name for f in graph.neural_factors()}
    if unknown:
        raise ValueError(f"weight_decays: no neural factor named {sorted(unknown)}")
    with one_thread():
        return _fit_factors(graph, rows, config, decays)


def _fit_factors(graph, rows, config: FitConfig, decays: Mapping[str, float]) -> dict:
    """:func:`fit_graph` on torch's current thread count, arguments checked."""
    return {
        f.name: _train_factor(graph, f, rows, config, decays.get(f.name, config.weight_decay))
        for f in graph.neural_factors()
    }


@dataclass(frozen=True)
class WeightDecaySelection:
    """Per-factor weight decay chosen by k-fold cross-validation.

    ``chosen``: factor → weight decay; ``cv_loglik``: factor → {weight decay: mean
    held-out log-likelihood, nats per row}; ``folds``: k.
    """

    chosen: dict[str, float]
    cv_loglik: dict[str, dict[float, float]]
    folds: int

    def as_dict(self) -> dict[str, Any]:
        return {
            "folds": self.folds,
            "chosen": dict(self.chosen),
            "cv_loglik": {f: {str(w): v for w, v in t.items()} for f, t in self.cv_loglik.items()},
        }


def select_weight_decays(
    graph_factory,
    rows: Sequence[Mapping[str, Any]],
    grid: Sequence[float] = DEFAULT_WEIGHT_DECAY_GRID,
    config: FitConfig = FitConfig(),
    batched: bool = True,
) -> WeightDecaySelection:
    """Choose each neural factor's weight decay by seeded ``config.folds``-fold CV.

    Every fold trains a fresh ``graph_factory()`` per grid value on the other folds and
    scores each factor's mean log-likelihood on the fold; per factor the grid value with
    the best row-weighted mean wins, ties to the larger value (the simpler model).

    ``batched=True`` trains a factor's (folds × grid) networks together as one stacked
    model (:func:`training.fit_batched.train_stacked`): the same trainings, equal up to
    float rounding, at a fraction of the CPU. ``batched=False`` trains them one after
    another (the reference).
    """
    grid = sorted({float(w) for w in grid})
    if not grid or any(not (w >= 0 and math.isfinite(w)) for w in grid):
        raise ValueError(f"grid: expected finite weight decays >= 0, got {list(grid)}")
    if len(rows) < config.folds:
        raise ValueError(f"rows: {len(rows)} rows are too few for {config.folds} folds")
    order = np.random.default_rng(config.seed).permutation(len(rows))
    folds = np.array_split(order, config.folds)
    trains = []
    for held_idx in folds:
        held_set = set(held_idx.tolist())
        trains.append([int(i) for i in order if i not in held_set])
    run = _cv_totals_batched if batched else _cv_totals_sequential
    with one_thread():
        totals = run(graph_factory, rows, grid, folds, trains, config)
    cv = {f: {w: t / len(rows) for w, t in table.items()} for f, table in totals.items()}
    chosen = {f: max(sorted(table, reverse=True), key=table.__getitem__) for f, table in cv.items()}
    return WeightDecaySelection(chosen=chosen, cv_loglik=cv, folds=config.folds)


def _cv_totals_sequential(graph_factory, rows, grid, folds, trains, config):
    """factor → {decay: Σ over folds of (held-out mean log-likelihood × held rows)}."""
    totals: dict[str, dict[float, float]] = {}
    for held_idx, train_idx in zip(folds, trains):
        held = [rows[i] for i in held_idx]
        train = [rows[i] for i in train_idx]
        for w in grid:
            graph = graph_factory()
            _fit_factors(graph, train, replace(config, weight_decay=w), {})
            for f in graph.neural_factors():
                per_factor = totals.setdefault(f.name, {v: 0.0 for v in grid})
                per_factor[w] += _mean_loglik(graph, f, held) * len(held)
    return totals


def _cv_totals_batched(graph_factory, rows, grid, folds, trains, config):
    """:func:`_cv_totals_sequential` with each factor's networks trained as one stack.

    One fresh graph per (fold, decay), as the sequential loop makes, supplies each
    model's initial weights; the sums run in the same order (folds, then decays).
    """
    models = [(k, w) for k in range(len(folds)) for w in grid]
    graphs = [graph_factory() for _ in models]
    train_rows = [torch.as_tensor(trains[k], dtype=torch.int64) for k, _ in models]
    totals: dict[str, dict[float, float]] = {}
    for f in graphs[0].neural_factors():
        ctx, onehot, target = _design(graphs[0], f, rows)
        stack = train_stacked(
            [g.factor(f.name).network for g in graphs],
            ctx,
            onehot,
            target,
            train_rows,
            [w for _, w in models],
            config.epochs,
            config.learning_rate,
        )
        logp = stack.log_probs(ctx, onehot)  # (M, N, S)
        picked = logp.gather(2, target.expand(len(models), -1)[..., None]).squeeze(2)
        per_factor = totals.setdefault(f.name, {v: 0.0 for v in grid})
        for i, (k, w) in enumerate(models):
            held = torch.as_tensor(folds[k], dtype=torch.int64)
            per_factor[w] += float(picked[i, held].mean()) * len(held)
    return totals


def heldout_report(
    graph_factory,
    rows: Sequence[Mapping[str, Any]],
    config: FitConfig = FitConfig(),
    weight_decay_grid: Sequence[float] | None = None,
    batched: bool = True,
) -> FitReport:
    """Train a fresh graph (``graph_factory()``) on a seeded split and compare held-out fit.

    With ``weight_decay_grid``, the factors' weight decays are selected by cross-validation
    on the training split alone (:func:`select_weight_decays`); otherwise every factor
    uses ``config.weight_decay``. ``batched`` is :func:`select_weight_decays`'.
    """
    rng = np.random.default_rng(config.seed)
    order = rng.permutation(len(rows))
    n_hold = max(1, int(round(config.holdout_fraction * len(rows))))
    if n_hold >= len(rows):
        raise ValueError(f"rows: {len(rows)} rows are too few to hold {n_hold} out")
    held = [rows[i] for i in order[:n_hold]]
    train = [rows[i] for i in order[n_hold:]]
    decays = (
        select_weight_decays(graph_factory, train, weight_decay_grid, config, batched).chosen
        if weight_decay_grid
        else {}
    )
    graph = graph_factory()
    train_ll = fit_graph(graph, train, config, decays)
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
    return FitReport(
        rows_train=len(train),
        rows_heldout=len(held),
        factors=tuple(fits),
        weight_decays={
            f.name: decays.get(f.name, config.weight_decay) for f in graph.neural_factors()
        },
    )
