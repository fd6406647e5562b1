"""pgm.differentiable against brute force over the joint (enumerate and a torch joint)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.stats import chisquare

from pgm import FactorGraph, NeuralFactor, SpecError, TabularFactor, Variable, infer
from pgm.differentiable import GraphDistribution, as_generator
from pgm.tables import evaluate, expand


def _torch_joint(graph: FactorGraph, context: dict) -> torch.Tensor:
    """Σ_f φ_f over the whole joint, ``(B, *sizes)``, in torch (gradients kept): the oracle.

    Built from each factor's own parts, not from :mod:`pgm.differentiable`: a table is
    indexed at every joint state; a network is run on every joint state's inputs (its
    context values, then the one-hot of its other scope variables in scope order, as
    :class:`NeuralFactor` documents) and its own variable's entry is taken.
    """
    sizes = graph.sizes
    states = np.indices(sizes).reshape(len(sizes), -1).T  # (J, n) every joint state
    size = len(next(iter(context.values()))) if context else 1
    rows = [torch.zeros(len(states), dtype=torch.float64) for _ in range(size)]
    for f in graph.factors:
        x = states[:, list(graph.scope_axes(f))]  # (J, m) the scope's value indices
        if isinstance(f, TabularFactor):
            table = torch.tensor(np.array(f.log_potential), dtype=torch.float64)  # a copy
            picked = table[tuple(torch.as_tensor(x[:, j]) for j in range(x.shape[1]))]
            rows = [r + picked for r in rows]
            continue
        others = [np.eye(graph.sizes[a], dtype=np.float32)[x[:, j]]
                  for j, a in enumerate(graph.scope_axes(f)) if j > 0]  # fmt: skip
        onehot = torch.as_tensor(np.concatenate(others, axis=1) if others
                                 else np.zeros((len(x), 0), np.float32))  # fmt: skip
        own = torch.as_tensor(x[:, :1])
        for b in range(size):
            values = [float(context[c][b]) for c in f.context]
            ctx = torch.tensor(values, dtype=torch.float32).expand(len(x), len(values))
            rows[b] = rows[b] + f.network(ctx, onehot).gather(1, own)[:, 0].double()
    return torch.stack(rows).reshape(size, *sizes)


def _batch(context: dict, other: dict) -> dict:
    return {k: [context[k], other[k]] for k in context}


@pytest.mark.graphs(7)
def test_log_partition_equals_enumerate(graph_case):
    graph, context, _ = graph_case
    dist = GraphDistribution(graph, {k: [v] for k, v in context.items()})
    everything = infer(graph, context, graph.joint_size, "enumerate")
    lp = everything.log_potentials
    want = lp.max() + np.log(np.exp(lp - lp.max()).sum())
    assert dist.log_partition().shape == (1,)
    assert float(dist.log_partition()[0].detach()) == pytest.approx(want, abs=2e-5)


@pytest.mark.graphs(7)
def test_log_prob_entropy_and_gradient_equal_brute_force(graph_case):
    graph, context, seed = graph_case
    ctx = _batch(context, {"E": 0.07, "B": -0.3})
    dist = GraphDistribution(graph, ctx)
    joint = _torch_joint(graph, ctx)
    flat = joint.reshape(2, -1)
    log_z = torch.logsumexp(flat, dim=1)
    # the networks run in float32: run per joint state here and per table row in the
    # code, their log-potentials agree to float32 rounding (measured: 3.7e-8 nats at most on log Z)
    torch.testing.assert_close(dist.log_partition(), log_z, atol=1e-6, rtol=0)
    p = torch.softmax(flat, dim=1)
    torch.testing.assert_close(
        dist.entropy(), -(p * torch.log_softmax(flat, dim=1)).sum(1), atol=1e-6, rtol=0
    )
    rng = np.random.default_rng(seed)
    x = torch.as_tensor(np.stack([rng.integers(0, s, size=2) for s in graph.sizes], axis=1))
    flat_index = [int(np.ravel_multi_index(tuple(row), graph.sizes)) for row in x.numpy()]
    brute = flat[torch.arange(2), flat_index] - log_z
    got = dist.log_prob(x)
    torch.testing.assert_close(got, brute, atol=1e-6, rtol=0)
    # the numpy path (pgm.tables) gives the same total log-potential (float32 networks)
    np.testing.assert_allclose(
        dist.score(x).detach().numpy()[:1], evaluate(graph, context).score(x.numpy()[:1]),
        atol=1e-5,
    )  # fmt: skip
    params = [p for f in graph.neural_factors() for p in f.network.parameters()]
    if not params:
        return
    objective_got = got.sum() + 0.3 * dist.entropy().sum()
    objective_want = brute.sum() + 0.3 * (-(p * torch.log_softmax(flat, dim=1)).sum())
    g_got = torch.autograd.grad(objective_got, params, retain_graph=True)
    g_want = torch.autograd.grad(objective_want, params)
    for a, b in zip(g_got, g_want):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)
    assert any(float(a.abs().max()) > 0 for a in g_got)


def test_gradient_against_finite_differences():
    graph = FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", [0, 1]), Variable("c", [0, 1, 2, 3])],
        [
            NeuralFactor("fa", ["a", "b"], context=["E"], hidden=[4], seed=1),
            NeuralFactor("fc", ["c", "a"], context=["E", "B"], seed=2),
            TabularFactor("bc", ["b", "c"], np.arange(8.0).reshape(2, 4) / 5),
        ],
        contexts=["E", "B"],
    )
    ctx = {"E": [0.03], "B": [0.4]}
    x = torch.tensor([[2, 1, 3]])
    weight = graph.factor("fa").network.mlp[0].weight
    (grad,) = torch.autograd.grad(GraphDistribution(graph, ctx).log_prob(x).sum(), [weight])
    i, j = divmod(int(grad.abs().argmax()), grad.shape[1])  # an active unit's weight
    assert abs(float(grad[i, j])) > 1e-3
    eps = 1e-3
    with torch.no_grad():
        old = float(weight[i, j])
        weight[i, j] = old + eps
        up = float(GraphDistribution(graph, ctx).log_prob(x)[0])
        weight[i, j] = old - eps
        down = float(GraphDistribution(graph, ctx).log_prob(x)[0])
        weight[i, j] = old
    assert float(grad[i, j]) == pytest.approx((up - down) / (2 * eps), rel=1e-2)


def test_sampling_frequencies_match_pi_by_chi_square():
    rng = np.random.default_rng(5)
    graph = FactorGraph(
        [Variable(n, list(range(s))) for n, s in (("a", 3), ("b", 2), ("c", 4))],
        [
            TabularFactor("ab", ["a", "b"], rng.normal(size=(3, 2))),
            TabularFactor("bc", ["c", "b"], rng.normal(size=(4, 2))),
            TabularFactor("ac", ["a", "c"], rng.normal(size=(3, 4))),  # a loop
            NeuralFactor("c", ["c"], context=["E"], hidden=[3], seed=4),
        ],
        contexts=["E"],
    )
    dist = GraphDistribution(graph, {"E": [0.05]})
    n = 24_000
    draws = dist.sample(as_generator(11), n)[:, 0, :].numpy()
    assert draws.shape == (n, 3)
    counts = np.bincount(np.ravel_multi_index(draws.T, graph.sizes), minlength=graph.joint_size)
    probs = torch.softmax(_torch_joint(graph, {"E": [0.05]}).reshape(-1), 0).detach().numpy()
    result = chisquare(counts, probs * n)
    assert result.pvalue > 1e-3
    # a wrong target is rejected: the test has power
    wrong = np.roll(probs, 1)
    assert chisquare(counts, wrong / wrong.sum() * n).pvalue < 1e-6
    # seeded: the same generator seed gives the same draws
    again = dist.sample(as_generator(11), n)[:, 0, :].numpy()
    np.testing.assert_array_equal(draws, again)


def test_batch_rows_are_independent_contexts():
    graph = FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", [0, 1])],
        [NeuralFactor("ab", ["a", "b"], context=["B"], hidden=[5], seed=3),
         NeuralFactor("b", ["b"], context=["B"], seed=4)],
        contexts=["B"],
    )  # fmt: skip
    both = GraphDistribution(graph, {"B": [0.1, 0.9]})
    for i, b in enumerate((0.1, 0.9)):
        one = GraphDistribution(graph, {"B": [b]})
        torch.testing.assert_close(both.entropy()[i : i + 1], one.entropy())
        torch.testing.assert_close(both.log_partition()[i : i + 1], one.log_partition())


def test_fig5_log_partition_and_entropy_against_the_whole_joint(fig5_trained):
    """The 6.2 M-state fig5 joint once (≈ 0.6 s): log Z, entropy and one log π."""
    graph = fig5_trained
    context = {"E": 0.035, "B": 0.4}
    tables = evaluate(graph, context)
    everything = tuple(range(len(graph.sizes)))
    joint = np.zeros(graph.sizes)
    for axes, t in zip(tables.axes, tables.tables):
        joint = joint + expand(t, axes, everything)
    assert joint.size == 2 * 6**5 * 5 * 5 * 4 * 4
    top = joint.max()
    log_z = top + np.log(np.exp(joint - top).sum())
    p = np.exp(joint - log_z)
    entropy = float(-(p * (joint - log_z)).sum())
    dist = GraphDistribution(graph, {k: [v] for k, v in context.items()})
    assert float(dist.log_partition()[0].detach()) == pytest.approx(log_z, abs=1e-5)
    assert float(dist.entropy()[0].detach()) == pytest.approx(entropy, abs=1e-4)
    best = np.array(np.unravel_index(int(joint.argmax()), graph.sizes))
    got = float(dist.log_prob(torch.as_tensor(best)[None])[0].detach())
    assert got == pytest.approx(top - log_z, abs=1e-5)


@pytest.fixture(scope="module")
def fig5_trained():
    from training.models import load_pretrained

    graph = load_pretrained("fig5")
    if graph is None:
        pytest.fail("the shipped fig5 model is missing (training/data/models/fig5.json)")
    return graph


def test_bad_inputs_are_named():
    graph = FactorGraph(
        [Variable("a", [0, 1])],
        [NeuralFactor("a", ["a"], context=["E"])],
        contexts=["E", "B"],
    )
    with pytest.raises(SpecError, match="no value given for \\['E'\\]"):
        GraphDistribution(graph, {})
    with pytest.raises(SpecError, match="'X' is not declared"):
        GraphDistribution(graph, {"E": [0.0], "X": [1.0]})
    with pytest.raises(SpecError, match="2 rows, expected 1"):
        GraphDistribution(graph, {"E": [0.0], "B": [1.0, 2.0]})
    dist = GraphDistribution(graph, {"E": [0.0, 0.1]})
    with pytest.raises(SpecError, match="shape \\[2, 1\\]"):
        dist.log_prob(torch.zeros(3, 1, dtype=torch.long))
    with pytest.raises(SpecError, match="outside the domains"):
        dist.log_prob(torch.tensor([[0], [2]]))
    with pytest.raises(SpecError, match="torch.Generator"):
        dist.sample(0)


def test_hard_zeros_are_impossible_and_keep_gradients_finite():
    table = np.array([[0.0, -np.inf, 0.3], [-np.inf, 1.0, -np.inf]])
    graph = FactorGraph(
        [Variable("a", [0, 1]), Variable("b", [0, 1, 2])],
        [TabularFactor("ab", ["a", "b"], table), NeuralFactor("b", ["b"], context=["E"], seed=5)],
        contexts=["E"],
    )
    dist = GraphDistribution(graph, {"E": [0.02]})
    joint = _torch_joint(graph, {"E": [0.02]}).reshape(-1)
    torch.testing.assert_close(dist.log_partition()[0], torch.logsumexp(joint, 0))
    p = torch.softmax(joint, 0)
    want = -(torch.where(p > 0, p * torch.log(p), torch.zeros_like(p))).sum()
    torch.testing.assert_close(dist.entropy()[0], want)
    draws = dist.sample(as_generator(0), 2000)[:, 0, :]
    assert not bool(((draws[:, 0] == 0) & (draws[:, 1] == 1)).any())  # never a hard zero
    assert float(dist.log_prob(torch.tensor([[1, 0]]))[0].detach()) == -np.inf
    params = list(graph.factor("b").network.parameters())
    grads = torch.autograd.grad(dist.entropy().sum() + dist.log_partition().sum(), params)
    assert all(bool(torch.all(torch.isfinite(g))) for g in grads)
