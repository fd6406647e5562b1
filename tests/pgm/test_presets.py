from __future__ import annotations

import math

import numpy as np
import pytest

from pgm import NeuralFactor, SpecError, fig5_graph, infer, kent2021_graph

THIRDS = [i * math.pi / 3 for i in range(6)]
# SPEC §3 default domains, written out here as plain data (pgm does not import cpg)
DOMAINS = {
    "d": [2.0, 8.0],
    **{f"k{i}": THIRDS for i in range(2, 7)},
    "a1": [0.05, 0.075, 0.10, 0.125, 0.15],
    "a2": [0.05, 0.075, 0.10, 0.125, 0.15],
    "b": [0.05, 0.10, 0.15, 0.20],
    "h": [0.12, 0.16, 0.20, 0.24],
}


def _linear_widths(f: NeuralFactor) -> list[int]:
    return [m.out_features for m in f.network.mlp if hasattr(m, "out_features")]


def test_fig5_structure():
    g = fig5_graph(DOMAINS)
    assert g.joint_size == 6_220_800
    assert g.contexts == ("E", "B")
    scopes = {f.name: (f.scope, f.context, f.hidden) for f in g.factors}
    assert scopes["h"] == (("h",), ("E",), ())
    assert scopes["b"] == (("b",), ("E",), ())
    assert scopes["d"] == (("d",), ("E",), ())
    assert scopes["a1"] == (("a1",), ("B",), ())
    assert scopes["a2"] == (("a2", "a1"), ("B",), ())
    assert scopes["k2"] == (("k2",), ("E", "B"), (10,))
    for i in range(3, 7):
        assert scopes[f"k{i}"] == ((f"k{i}", f"k{i - 1}"), ("E", "B"), (10,))
    assert _linear_widths(g.factor("k4")) == [10, 6]


def test_kent2021_has_no_d_and_larger_networks():
    g = kent2021_graph({k: v for k, v in DOMAINS.items() if k != "d"})
    assert "d" not in g.variable_names and len(g.variables) == 9
    assert _linear_widths(g.factor("k4")) == [32, 32, 6]
    assert _linear_widths(g.factor("h")) == [16, 4]


def test_presets_are_seeded():
    ctx = {"E": 0.03, "B": 0.4}
    a = infer(fig5_graph(DOMAINS, seed=0), ctx, 4)
    b = infer(fig5_graph(DOMAINS, seed=0), ctx, 4)
    c = infer(fig5_graph(DOMAINS, seed=1), ctx, 4)
    np.testing.assert_array_equal(a.log_potentials, b.log_potentials)
    assert not np.allclose(a.log_potentials, c.log_potentials)


def test_domains_are_plain_data_and_checked():
    small = {**DOMAINS, "a1": [0.05, 0.1], "k3": [0.0, math.pi]}
    g = fig5_graph(small)
    assert g.variable("a1").values == (0.05, 0.1) and g.variable("k3").size == 2
    with pytest.raises(SpecError, match=r"no values for \['h'\]"):
        fig5_graph({k: v for k, v in DOMAINS.items() if k != "h"})


def test_exact_equals_enumerate_on_fig5():
    g = fig5_graph(DOMAINS)
    ctx = {"E": 0.07, "B": -0.6}
    want = infer(g, ctx, 16, "enumerate")
    got = infer(g, ctx, 16, "exact")
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-9)
