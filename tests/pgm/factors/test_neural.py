from __future__ import annotations

import numpy as np
import pytest
import torch

from pgm import NeuralFactor, SpecError
from pgm.factors.neural import FactorNetwork


def _bound(hidden=(5,), seed=0):
    return NeuralFactor("k3", ["k3", "k2"], context=["E", "B"], hidden=hidden, seed=seed).bind(
        [6, 4]
    )


@pytest.mark.parametrize(
    "hidden", [(), (5,), (7, 3)], ids=["softmax-regression", "one-layer", "two-layers"]
)
def test_numpy_tables_equal_the_torch_forward(hidden):
    f = _bound(hidden)
    ctx = np.array([[0.03, -0.4], [0.08, 0.9]])
    table = f.table(ctx)
    assert table.shape == (2, 6, 4)
    # log-softmax over the own variable: each column sums to probability 1
    np.testing.assert_allclose(np.exp(table).sum(axis=1), 1.0, atol=1e-9)
    grid = np.array([[i, j] for i in range(6) for j in range(4)])
    for p in range(2):
        direct = f.log_potentials(grid, np.repeat(ctx[p : p + 1], len(grid), axis=0))
        np.testing.assert_allclose(table[p][grid[:, 0], grid[:, 1]], direct, atol=1e-5)


def test_hidden_sizes_shape_the_network():
    linears = [m for m in _bound((7, 3)).network.mlp if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(2 + 4, 7), (7, 3), (3, 6)]
    assert len([m for m in _bound(()).network.mlp if isinstance(m, torch.nn.Linear)]) == 1


def test_initialisation_is_seeded_and_leaves_the_global_rng_alone():
    state = torch.random.get_rng_state()
    a, b, c = _bound(seed=1), _bound(seed=1), _bound(seed=2)
    assert torch.equal(torch.random.get_rng_state(), state)
    ctx = np.array([[0.05, 0.2]])
    np.testing.assert_array_equal(a.table(ctx), b.table(ctx))
    assert not np.allclose(a.table(ctx), c.table(ctx))


def test_tables_follow_in_place_weight_updates():
    f = _bound()
    ctx = np.array([[0.05, 0.2]])
    before = f.table(ctx).copy()
    with torch.no_grad():
        f.network.mlp[0].weight.add_(0.5)
    after = f.table(ctx)
    assert not np.allclose(before, after)
    grid = np.array([[2, 1]])
    np.testing.assert_allclose(after[0, 2, 1], f.log_potentials(grid, ctx), atol=1e-5)


def test_context_shift_and_scale_are_applied():
    f = _bound()
    ctx = np.array([[0.05, 0.2]])
    with torch.no_grad():
        f.network.context_shift.copy_(torch.tensor([0.05, 0.2]))
        f.network.context_scale.copy_(torch.tensor([2.0, 4.0]))
    zero_input = torch.zeros(1, 2)
    onehot = torch.zeros(1, 4)
    onehot[0, 1] = 1
    expected = torch.log_softmax(f.network.mlp(torch.cat([zero_input, onehot], 1)), 1)
    np.testing.assert_allclose(f.table(ctx)[0, :, 1], expected[0].detach().numpy(), atol=1e-5)


def test_a_factor_without_inputs_is_a_learned_prior():
    f = NeuralFactor("p", ["x"]).bind([3])
    table = f.table(np.zeros((1, 0)))
    assert table.shape == (1, 3)
    np.testing.assert_allclose(np.exp(table).sum(), 1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"hidden": [0]}, "positive integers"),
        ({"hidden": "10"}, "list of layer widths"),
        ({"seed": 1.5}, "seed must be an integer"),
        ({"context": ["E", "E"]}, "duplicate names in context"),
    ],
    ids=["zero-width", "string-hidden", "float-seed", "duplicate-context"],
)
def test_bad_neural_factors_are_rejected(kwargs, match):
    with pytest.raises(SpecError, match=match):
        NeuralFactor("f", ["a", "b"], **kwargs)


def test_a_network_of_the_wrong_shape_is_rejected():
    wrong = FactorNetwork(num_context=2, num_onehot=3, num_out=6, hidden=(5,))
    with pytest.raises(SpecError, match="weight 'mlp.0.weight' has shape"):
        NeuralFactor("k3", ["k3", "k2"], context=["E", "B"], hidden=(5,), network=wrong).bind(
            [6, 4]
        )
