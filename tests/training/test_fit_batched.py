"""The batched cross-validation (training/fit_batched.py) against the sequential reference.

Both fit parts of the real fig5 (and kent2021) graph (their own factors, seeds and
networks) on the shipped proposed mapping. The factors of a graph train independently,
so a part of a graph gives each of its factors exactly what the whole graph gives it.
"""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
import torch

from cpg import DEFAULT_DOMAINS
from pgm.factors import NeuralFactor
from pgm.graph import FactorGraph
from pgm.presets import fig5_graph, kent2021_graph
from training.fit import (
    FitConfig,
    _design,
    fit_graph,
    heldout_report,
    select_weight_decays,
)
from training.fit_batched import train_stacked
from training.mapping import mapping_path, read_mapping
from training.models import models_dir

#: |batched - sequential| allowed, nats per row: float32 rounding of differently ordered
#: sums, grown over the Adam steps (measured ≤ 8e-8 here; docs/training.md).
TIGHT = 1e-5


def _part(names, seed: int = 0, preset=fig5_graph):
    """A factory of the ``preset`` graph restricted to the factors ``names`` (their
    variables)."""
    domains = {k: list(v) for k, v in DEFAULT_DOMAINS.items()}

    def build() -> FactorGraph:
        full = preset(domains, seed=seed)
        factors = [
            NeuralFactor(f.name, f.scope, f.context, f.hidden, f.seed)
            for f in full.factors
            if f.name in names
        ]
        used = {v for f in factors for v in f.scope}
        variables = [v for v in full.variables if v.name in used]
        return FactorGraph(variables, factors, contexts=["E", "B"])

    return build


@pytest.fixture(scope="module")
def rows() -> list[dict]:
    return read_mapping(mapping_path("proposed"))


SMALL = FitConfig(epochs=60, folds=3, seed=0)
GRID = (0.001, 0.03, 0.3)
PART = ("a1", "a2", "k2", "k3")  # no hidden layer, one conditioning variable, hidden [10]


@pytest.mark.parametrize(
    "preset, name",
    [(fig5_graph, "a2"), (fig5_graph, "k3"), (kent2021_graph, "k3")],  # hidden [], [10], [32, 32]
)
def test_stacked_networks_end_where_one_by_one_training_ends(rows, preset, name):
    config = replace(SMALL, epochs=40)
    train_idx = [list(range(0, 150)), list(range(30, 210)), list(range(0, 210, 2))]
    decays = [0.001, 0.3, 0.03]
    factory = _part((name,), preset=preset)
    graphs = [factory() for _ in decays]
    ctx, onehot, target = _design(graphs[0], graphs[0].factor(name), rows)
    stack = train_stacked(
        [g.factor(name).network for g in graphs],
        ctx,
        onehot,
        target,
        [torch.tensor(t) for t in train_idx],
        decays,
        config.epochs,
        config.learning_rate,
    )
    stack.copy_into([g.factor(name).network for g in graphs])
    for i, (t, w) in enumerate(zip(train_idx, decays)):
        ref = factory()
        train_ll = fit_graph(ref, [rows[j] for j in t], config, {name: w})[name]
        assert float(stack.train_loglik[i]) == pytest.approx(train_ll, abs=TIGHT)
        got = graphs[i].factor(name).network.state_dict()
        for key, want in ref.factor(name).network.state_dict().items():
            torch.testing.assert_close(got[key], want, rtol=0, atol=1e-4, msg=key)


def test_batched_cross_validation_equals_the_sequential_one(rows):
    factory = _part(PART)
    seq = select_weight_decays(factory, rows, GRID, SMALL, batched=False)
    bat = select_weight_decays(factory, rows, GRID, SMALL, batched=True)
    assert bat.chosen == seq.chosen
    assert set(bat.cv_loglik) == set(PART)
    for f, table in seq.cv_loglik.items():
        for w, value in table.items():
            assert bat.cv_loglik[f][w] == pytest.approx(value, abs=TIGHT), (f, w)
    # the decays matter here, so equal tables are not equal by indifference
    assert max(seq.cv_loglik["k3"].values()) - min(seq.cv_loglik["k3"].values()) > 0.01


def test_batched_heldout_report_equals_the_sequential_one(rows):
    factory = _part(("a2", "k3"))
    config = replace(SMALL, epochs=40)
    seq = heldout_report(factory, rows, config, GRID, batched=False)
    bat = heldout_report(factory, rows, config, GRID, batched=True)
    assert bat.weight_decays == seq.weight_decays
    assert (bat.rows_train, bat.rows_heldout) == (seq.rows_train, seq.rows_heldout)
    for b, s in zip(bat.factors, seq.factors):
        assert b.factor == s.factor
        assert b.train_loglik == pytest.approx(s.train_loglik, abs=TIGHT)
        assert b.heldout_loglik == pytest.approx(s.heldout_loglik, abs=TIGHT)
        assert b.marginal_loglik == s.marginal_loglik


#: |batched - committed fig5.fit.json|, nats per row. The committed table was made by the
#: same sequential code and torch in an earlier session (another environment). Softmax
#: regressions (no hidden layer) agree to float32 rounding (measured ≤ 7e-8); the
#: hidden-layer k factors amplify rounding at small decays, where they over-fit: the
#: sequential code here differs from the committed table by up to 7e-3 and the batched by
#: up to 1.2e-2 (at decay 0.01), the batched ≤ 6e-4 at the decays they choose
#: (docs/training.md, "Batched cross-validation").
COMMITTED_SOFTMAX = 1e-6
COMMITTED_HIDDEN = 2e-2


def test_batched_selection_reproduces_the_shipped_fig5_fit(rows):
    names = ("h", "a2", "k3")
    committed = json.loads((models_dir() / "fig5.fit.json").read_text())
    assert committed["rows"] == len(rows) and committed["config"] == FitConfig().__dict__
    ref = committed["weight_decay_selection"]
    factory = _part(names)
    got = select_weight_decays(factory, rows, config=FitConfig())
    hidden = {f.name: bool(f.hidden) for f in factory().neural_factors()}
    assert hidden == {"h": False, "a2": False, "k3": True}
    for f in names:
        assert got.chosen[f] == ref["chosen"][f], f
        tol = COMMITTED_HIDDEN if hidden[f] else COMMITTED_SOFTMAX
        for w, value in ref["cv_loglik"][f].items():
            assert got.cv_loglik[f][float(w)] == pytest.approx(value, abs=tol), (f, w)
