"""The CLI says when a backend fell back to exact, and compare-backends does not credit it.

``pgm.infer`` answers with ``exact``'s candidates when a backend finds no assignment of
positive probability (``stats["fallback"] == "exact"``). These graphs are built by hand
so that a beam of width 1 dead-ends on a hard zero: ``fa`` makes ``a = 0`` look best on
its own, and ``fab`` forbids every ``b`` once ``a = 0``. By hand: the only assignments
of positive probability have ``a = 1``; the MAP is ``a = 1, b = 0`` (total 0.0 with
``fab[1] = [0, -1]``, plus ``fa[1]``).
"""

from __future__ import annotations

import json
import time

import numpy as np
import torch

from pgm import FactorGraph, NeuralFactor, TabularFactor, Variable, save_graph

NEG_INF = -np.inf
FAB = np.array([[NEG_INF, NEG_INF], [0.0, -1.0]])  # a = 0: no b; a = 1: b = 0 best


def _dead_end_graph(tmp_path):
    """Tables only: a beam of width 1 keeps a = 0 (5.0 > 0.0) and then meets only zeros."""
    graph = FactorGraph(
        [Variable("a", [0, 1]), Variable("b", [0, 1])],
        [TabularFactor("fa", ["a"], np.array([5.0, 0.0])), TabularFactor("fab", ["a", "b"], FAB)],
    )
    path = tmp_path / "dead_end.toml"  # TOML writes a hard zero as -inf
    save_graph(graph, path)
    return path


def _context_dead_end_graph(tmp_path):
    """As above, but a = 0 looks best alone only where the context u < 0.5.

    ``pa`` is a softmax regression with logits (5 - 10 u, -5 + 10 u): below u = 0.5 the
    width-1 beam keeps a = 0 and dead-ends (fallback); above, it keeps a = 1 and finds
    the MAP a = 1, b = 0 itself.
    """
    graph = FactorGraph(
        [Variable("a", [0, 1]), Variable("b", [0, 1])],
        [
            NeuralFactor("pa", ["a"], context=["u"], hidden=[]),
            TabularFactor("fab", ["a", "b"], FAB),
        ],
        contexts=["u"],
    )
    (pa,) = graph.neural_factors()
    pa.network.load_state_dict(
        {
            **pa.network.state_dict(),
            "mlp.0.weight": torch.tensor([[-10.0], [10.0]]),
            "mlp.0.bias": torch.tensor([5.0, -5.0]),
        }
    )
    path = tmp_path / "context_dead_end.json"
    save_graph(graph, path)  # the weights go beside it (safetensors)
    return path


def test_infer_json_says_the_beam_fell_back_to_exact(tmp_path, cli_main):
    path = _dead_end_graph(tmp_path)
    args = ["infer", "--graph", str(path), "--backend", "beam", "--json"]
    code, out, _ = cli_main(*args, "--option", "width=1")
    assert code == 0
    result = json.loads(out)
    assert result["fallback"] == "exact" and result["backend"] == "beam"
    assert result["candidates"][0]["assignment"] == {"a": 1, "b": 0}
    # a beam wide enough to hold a = 1 answers itself: no fallback field
    code, out, _ = cli_main(*args, "--option", "width=2")
    assert code == 0
    result = json.loads(out)
    assert "fallback" not in result
    assert result["candidates"][0]["assignment"] == {"a": 1, "b": 0}


def test_infer_table_output_notes_the_fallback(tmp_path, cli_main):
    path = _dead_end_graph(tmp_path)
    code, out, err = cli_main(
        "infer", "--graph", str(path), "--backend", "beam", "--option", "width=1"
    )
    assert code == 0
    assert out.splitlines()[0].startswith("backend beam (fallback: exact): 1 candidates")
    (note,) = err.strip().splitlines()
    assert "backend 'beam' found no assignment of positive probability" in note
    assert "exact's (fallback)" in note
    code, out, err = cli_main("infer", "--graph", str(path), "--backend", "exact")
    assert code == 0 and err == "" and "fallback" not in out


def test_compare_backends_does_not_credit_a_fallback_to_the_beam(tmp_path, cli_main):
    path = _dead_end_graph(tmp_path)
    args = ("compare-backends", "--graph", str(path), "--backends", "beam,enumerate",
            "--contexts", "3", "--top-k", "1", "--option", "beam.width=1", "--json")  # fmt: skip
    cli_main(*args)  # once for the imports: the timed call below is a warm one
    started = time.perf_counter()
    code, out, _ = cli_main(*args)
    wall_ms = (time.perf_counter() - started) * 1e3
    assert code == 0
    rows = {r["backend"]: r for r in json.loads(out)["backends"]}
    beam, enum = rows["beam"], rows["enumerate"]
    # every context fell back: nothing of the beam's own to agree or regret
    assert beam["fallbacks"] == 3
    for key in ("top1_agreement", "topk_overlap", "top1_regret", "top1_regret_max"):
        assert beam[key] is None
    # the fallback's time still counts as the beam's (ms, within the whole command's)
    assert 0.0 < beam["median_ms"] < wall_ms and 0.0 < enum["median_ms"] < wall_ms
    assert enum["fallbacks"] == 0 and enum["top1_agreement"] == 1.0 and enum["top1_regret"] == 0.0
    code, out, _ = cli_main(
        "compare-backends", "--graph", str(path), "--backends", "beam,enumerate",
        "--contexts", "3", "--top-k", "1", "--option", "beam.width=1",
    )  # fmt: skip
    assert code == 0
    lines = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
    assert lines["beam"][1:5] == ["-", "-", "-", "-"] and lines["beam"][-1] == "3"
    assert lines["enumerate"][1] == "1.000" and lines["enumerate"][-1] == "0"
    assert "agreement and regret leave them out" in out


def test_compare_backends_counts_fallbacks_per_context(tmp_path, cli_main):
    path = _context_dead_end_graph(tmp_path)
    n, seed = 12, 3
    code, out, _ = cli_main(
        "compare-backends", "--graph", str(path), "--backends", "beam", "--contexts", str(n),
        "--top-k", "1", "--seed", str(seed), "--option", "beam.width=1", "--json",
    )  # fmt: skip
    assert code == 0
    (row,) = json.loads(out)["backends"]
    # the same contexts as the command draws them (u uniform on its default range [0, 1])
    from gaitgraph.backend_comparison import random_contexts

    u = np.array([c["u"] for c in random_contexts({"u": (0.0, 1.0)}, n, seed)])
    expected = int(np.sum(u < 0.5))
    assert 0 < expected < n  # both kinds of context occur, or the test proves little
    assert row["fallbacks"] == expected
    # where the beam answered itself (u > 0.5) it found the MAP: a = 1, b = 0
    assert row["top1_agreement"] == 1.0 and row["top1_regret"] == 0.0


def test_exact_options_reach_the_reference(tmp_path, cli_main):
    path = _dead_end_graph(tmp_path)
    base = ["compare-backends", "--graph", str(path), "--contexts", "2", "--top-k", "1"]
    # exact is not listed, but its option configures the reference: a budget of
    # 100 bytes refuses the search, which only the reference runs here
    code, out, err = cli_main(*base, "--backends", "enumerate", "--option",
                              "exact.memory_budget=100")  # fmt: skip
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "the reference (exact) cannot serve" in err and "memory budget" in err
    code, out, _ = cli_main(*base, "--backends", "enumerate,exact", "--option",
                            "exact.memory_budget=10000000", "--json")  # fmt: skip
    assert code == 0
    result = json.loads(out)
    assert result["reference"] == {"backend": "exact", "options": {"memory_budget": 10_000_000}}
    rows = {r["backend"]: r for r in result["backends"]}
    assert rows["exact"]["options"] == {"memory_budget": 10_000_000}
    assert rows["enumerate"]["top1_agreement"] == 1.0
    code, _, err = cli_main(*base, "--backends", "enumerate", "--option", "beam.width=2")
    assert code == 2 and "for a listed backend or exact (the reference)" in err
