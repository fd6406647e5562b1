from __future__ import annotations

import numpy as np
import pytest
import torch

from pgm.factors import NeuralFactor
from pgm.graph import FactorGraph
from pgm.variables import Variable
from training.fit import FitConfig, fit_graph, heldout_report, select_weight_decays

CONFIG = FitConfig(epochs=150, learning_rate=0.05, weight_decay=1e-3, seed=0)


def _graph(seed: int = 0) -> FactorGraph:
    return FactorGraph(
        [Variable("x", [0.0, 1.0, 2.0]), Variable("y", [10, 20])],
        [
            NeuralFactor("fx", ["x"], ["E"], hidden=[], seed=seed),
            NeuralFactor("fy", ["y", "x"], ["E", "B"], hidden=[6], seed=seed + 1),
        ],
        contexts=["E", "B"],
    )


def _rows(n: int = 240, seed: int = 0) -> list[dict]:
    """x follows E (low E -> 0, high E -> 2); y copies whether x is 0, with B noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n):
        e = float(rng.choice([0.0, 0.05, 0.1]))
        b = float(rng.choice([0.0, 1.0]))
        x = {0.0: 0.0, 0.05: 1.0, 0.1: 2.0}[e] if rng.random() < 0.9 else float(rng.integers(3))
        y = 10 if (x == 0.0) ^ (rng.random() < 0.1 * (1 + b)) else 20
        rows.append({"E": e, "B": b, "x": x, "y": y})
    return rows


def test_fitted_factors_beat_both_baselines_on_heldout_rows():
    report = heldout_report(_graph, _rows(), CONFIG)
    assert report.rows_heldout == 48 and report.rows_train == 192
    assert report.heldout_loglik > report.marginal_loglik > report.uniform_loglik
    by_name = {f.factor: f for f in report.factors}
    assert by_name["fx"].heldout_loglik > by_name["fx"].marginal_loglik + 0.3


def test_fit_changes_the_networks_and_the_inferred_map():
    from pgm.infer import infer

    graph = _graph()
    before = [p.detach().clone() for p in graph.factor("fy").network.parameters()]
    fit_graph(graph, _rows(), CONFIG)
    after = list(graph.factor("fy").network.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(before, after))
    for e, x in ((0.0, 0.0), (0.1, 2.0)):
        top = infer(graph, {"E": e, "B": 0.0}, top_k=1, backend="exact").assignments[0]
        assert top["x"] == x
        assert top["y"] == (10 if x == 0.0 else 20)


def test_fit_is_deterministic():
    g1, g2 = _graph(), _graph()
    fit_graph(g1, _rows(), CONFIG)
    fit_graph(g2, _rows(), CONFIG)
    for a, b in zip(g1.factor("fy").network.parameters(), g2.factor("fy").network.parameters()):
        assert torch.equal(a, b)


def test_a_value_outside_the_domain_names_row_and_variable():
    rows = _rows(10)
    rows[3] = {**rows[3], "x": 7.0}
    with pytest.raises(ValueError, match=r"row 3: x=7\.0"):
        fit_graph(_graph(), rows, CONFIG)


def test_a_missing_context_is_named():
    rows = [{"E": 0.0, "x": 0.0, "y": 10}]
    with pytest.raises(ValueError, match="context 'B'"):
        fit_graph(_graph(), rows, CONFIG)


def test_cross_validation_picks_each_factors_own_weight_decay():
    # fx is a near-deterministic function of E: a huge penalty flattens it towards the
    # marginal, so the small decay must win; the choice is made per factor.
    config = FitConfig(epochs=80, learning_rate=0.05, folds=3, seed=0)
    selection = select_weight_decays(_graph, _rows(150), grid=(1e-3, 30.0), config=config)
    assert set(selection.chosen) == {"fx", "fy"}
    assert selection.chosen["fx"] == 1e-3
    table = selection.cv_loglik["fx"]
    assert table[1e-3] > table[30.0] + 0.3
    assert selection.folds == 3


def test_selected_decays_reach_the_training_and_the_report():
    config = FitConfig(epochs=60, learning_rate=0.05, folds=2, seed=0)
    report = heldout_report(_graph, _rows(120), config, weight_decay_grid=(1e-3, 30.0))
    assert set(report.weight_decays) == {"fx", "fy"}
    assert report.weight_decays["fx"] == 1e-3
    with pytest.raises(ValueError, match="no neural factor named"):
        fit_graph(_graph(), _rows(20), config, {"nope": 0.1})


def test_cross_validation_rejects_a_bad_grid():
    with pytest.raises(ValueError, match="grid"):
        select_weight_decays(_graph, _rows(30), grid=(-1.0,), config=CONFIG)


@pytest.mark.parametrize(
    "field, kw",
    [
        ("epochs", {"epochs": 0}),
        ("holdout_fraction", {"holdout_fraction": 1.0}),
        ("folds", {"folds": 1}),
        ("weight_decay", {"weight_decay": -0.1}),
    ],
)
def test_bad_fit_config_names_the_field(field, kw):
    with pytest.raises(ValueError, match=field):
        FitConfig(**kw)
