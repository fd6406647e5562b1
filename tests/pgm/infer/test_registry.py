from __future__ import annotations

import pytest

from pgm import BACKENDS, FactorGraph, SpecError, TabularFactor, Variable, infer, make_backend


@pytest.fixture
def tiny():
    return FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", [10, 20])],
        [
            TabularFactor("fa", ["a"], [0.0, 2.0, 1.0]),
            TabularFactor("fab", ["a", "b"], [[0.0, 0.5], [0.0, -3.0], [1.5, 0.0]]),
        ],
    )


def test_registry_lists_the_five_backends():
    assert sorted(BACKENDS) == ["beam", "enumerate", "exact", "pyro", "sample"]


def test_unknown_backend_lists_the_known_ones(tiny):
    with pytest.raises(SpecError, match="unknown backend 'nope'; known backends: beam, enumerate"):
        infer(tiny, None, 1, "nope")


def test_unknown_option_names_the_options():
    with pytest.raises(SpecError, match="has no option 'depth'.*width"):
        make_backend("beam", depth=3)


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_contract_on_the_hand_checked_graph(tiny, backend):
    # brute force: (a=2,b=10) 2.5; (a=1,b=10) 2.0; (a=2,b=20) 1.0
    got = infer(tiny, None, 2, backend)
    assert got.backend == backend
    assert got.assignments[0] == {"a": 2, "b": 10}
    assert got.log_potentials[0] == pytest.approx(2.5)
    assert got.probs.sum() == pytest.approx(1.0)
    assert "search_ms" in got.stats and "tables_ms" in got.stats
    if backend in ("enumerate", "exact", "beam", "sample"):
        assert got.assignments[1] == {"a": 1, "b": 10}


@pytest.mark.parametrize("top_k", [0, -1, 1.5], ids=["zero", "negative", "float"])
def test_bad_top_k_is_rejected(tiny, top_k):
    with pytest.raises(SpecError, match="top_k"):
        infer(tiny, None, top_k)
