"""The incremental orders make the same choices as a plain full rescan at every step."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from pgm import FactorGraph, TabularFactor, Variable, orders
from pgm.min_fill_kernel import min_fill_kernel
from pgm.orders import min_fill_order


def _rescan_min_fill(n, scopes, free, sizes=None):
    """Min-fill by recomputing every node's fill at every step (the plain algorithm);
    with ``sizes``, each missing edge (a, b) weighs sizes[a] * sizes[b]."""
    g = nx.Graph()
    g.add_nodes_from(free)
    for s in scopes:
        s = [i for i in s if i in free]
        g.add_edges_from((a, b) for a in s for b in s if a < b)
    order = []
    while g.number_of_nodes():

        def key(v):
            nb = list(g.neighbors(v))
            fill = sum(
                1 if sizes is None else sizes[nb[i]] * sizes[nb[j]]
                for i in range(len(nb))
                for j in range(i + 1, len(nb))
                if not g.has_edge(nb[i], nb[j])
            )
            return (fill, len(nb), v)

        v = min(g.nodes, key=key)
        nb = list(g.neighbors(v))
        g.add_edges_from((a, b) for a in nb for b in nb if a < b)
        g.remove_node(v)
        order.append(v)
    return order


def _random_graph(seed, n=40, factors=60):
    rng = np.random.default_rng(seed)
    variables = [Variable(f"v{i}", [0, 1]) for i in range(n)]
    fs = []
    for j in range(factors):
        scope = sorted({int(x) for x in rng.choice(n, size=int(rng.integers(1, 4)), replace=False)})
        fs.append(TabularFactor(f"f{j}", [f"v{i}" for i in scope], np.zeros([2] * len(scope))))
    return FactorGraph(variables, fs)


@pytest.mark.parametrize("seed", range(8))
def test_min_fill_equals_the_full_rescan(seed):
    graph = _random_graph(seed)
    rng = np.random.default_rng(100 + seed)
    scopes = [graph.scope_axes(f) for f in graph.factors]
    for observed in (frozenset(), frozenset(int(x) for x in rng.choice(40, 6, replace=False))):
        free = [i for i in range(40) if i not in observed]
        want = tuple(sorted(observed)) + tuple(_rescan_min_fill(40, scopes, free))
        assert graph.elimination_order(observed) == want


@pytest.mark.parametrize("seed", range(6))
def test_weighted_min_fill_equals_the_full_rescan(seed):
    rng = np.random.default_rng(200 + seed)
    n = 30
    sizes = [int(s) for s in rng.choice([2, 3, 10, 40], size=n)]
    scopes = [
        sorted({int(x) for x in rng.choice(n, size=int(rng.integers(1, 4)), replace=False)})
        for _ in range(45)
    ]
    free = list(range(n))
    want = _rescan_min_fill(n, scopes, free, sizes)
    assert min_fill_order(n, scopes, free, sizes) == want
    assert min_fill_order(n, scopes, free) == _rescan_min_fill(n, scopes, free)


@pytest.mark.parametrize("seed", range(4))
def test_expansion_order_completes_factors_greedily(seed):
    graph = _random_graph(seed, n=25, factors=35)
    order = graph.expansion_order()
    assert sorted(order) == list(range(25))
    scopes = [set(graph.scope_axes(f)) for f in graph.factors]
    adj = graph.interaction_graph()
    component = {v: min(c) for c in nx.connected_components(adj) for v in c}
    seen: set[int] = set()
    for v in order:
        # every unassigned variable of the same component is no better by the rule's key
        def key(u):
            inside = seen | {u}
            done = sum(1 for s in scopes if u in s and s <= inside)
            return (done, sum(1 for w in adj.neighbors(u) if w in seen), -u)

        rivals = [u for u in range(25) if u not in seen and component[u] == component[v]]
        assert key(v) == max(key(u) for u in rivals)
        seen.add(v)


def _random_scopes(rng, n, count, largest=4):
    return [
        sorted({int(x) for x in rng.choice(n, int(rng.integers(1, largest + 1)), replace=False)})
        for _ in range(count)
    ]


@pytest.mark.parametrize("weighted", [False, True], ids=["plain", "weighted"])
@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_min_fill_makes_the_python_loops_choices(seed, weighted):
    # n across a 64-bit word boundary; a kept subset; dense and sparse graphs
    rng = np.random.default_rng(300 + seed)
    n = int(rng.integers(60, 200))
    sizes = [int(s) for s in rng.choice([2, 3, 10, 40], size=n)] if weighted else None
    scopes = _random_scopes(rng, n, int(rng.integers(n // 2, 4 * n)), largest=5)
    keep = sorted(int(i) for i in np.flatnonzero(rng.random(n) < 0.85))
    python = orders._python_min_fill(n, scopes, set(keep), sizes, None)
    assert min_fill_kernel(n, scopes, keep, sizes) == python
    if seed == 0:
        assert python == _rescan_min_fill(n, scopes, keep, sizes)


def test_a_large_graph_takes_the_compiled_path_with_the_same_order(monkeypatch):
    # banded (each scope within 8 consecutive variables): a low width keeps the Python
    # reference fast at this size, and the bits straddle 65 words per row
    rng = np.random.default_rng(7)
    n = orders._KERNEL_NODES + 37
    ahead = [i + 1 + rng.choice(8, int(rng.integers(0, 3)), replace=False) for i in range(n - 9)]
    scopes = [sorted({i, *(int(x) for x in later)}) for i, later in enumerate(ahead)]
    calls = []
    real = orders._kernel_order
    monkeypatch.setattr(orders, "_kernel_order", lambda *a: calls.append(1) or real(*a))
    order = min_fill_order(n, scopes, range(n))
    assert calls == [1]
    assert order == orders._python_min_fill(n, scopes, set(range(n)), None, None)


def test_too_much_python_work_hands_over_to_the_compiled_loop(monkeypatch):
    rng = np.random.default_rng(8)
    n = 150
    scopes = _random_scopes(rng, n, 600)
    want = orders._python_min_fill(n, scopes, set(range(n)), None, None)
    calls = []
    real = orders._kernel_order
    monkeypatch.setattr(orders, "_kernel_order", lambda *a: calls.append(1) or real(*a))
    monkeypatch.setattr(orders, "_KERNEL_WORK", 1_000)
    assert min_fill_order(n, scopes, range(n)) == want
    assert calls == [1]
