"""Memory: k-best within k × the top-1 peak, and eliminations refused beyond the budget."""

from __future__ import annotations

import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from pgm import FactorGraph, MemoryBudgetError, TabularFactor, Variable, evaluate, infer, marginals
from pgm.infer import Exact, search
from pgm.infer.kbest_plan import MIN_BLOCK_ENTRIES


def _grid(rows, cols, states, seed=0):
    rng = np.random.default_rng(seed)
    name = "v{}_{}".format
    variables = [
        Variable(name(r, c), list(range(states))) for r in range(rows) for c in range(cols)
    ]
    factors = []
    for r in range(rows):
        for c in range(cols):
            for dr, dc in ((0, 1), (1, 0)):
                if r + dr < rows and c + dc < cols:
                    scope = [name(r, c), name(r + dr, c + dc)]
                    table = rng.normal(size=(states, states))
                    factors.append(TabularFactor(f"f{len(factors)}", scope, table))
    return FactorGraph(variables, factors)


def _traced_peak(fn) -> int:
    """Peak bytes tracemalloc sees allocated during one call of ``fn`` (numpy reports
    its arrays to tracemalloc)."""
    assert not tracemalloc.is_tracing()
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("top_k", [1, 5, 16])
def test_the_reported_peak_bounds_what_a_search_holds(graph_case, top_k):
    # stats["peak_bytes"] is what the budget is checked against before anything is
    # allocated: it must be at least what the search really holds (numpy arrays and
    # Python objects alike), or a search the budget admits could run out of memory
    graph, context, _ = graph_case
    tables = evaluate(graph, context)
    got = search(Exact(), graph, tables, top_k)  # plans (cached per evidence pattern)
    peak = _traced_peak(lambda: search(Exact(), graph, tables, top_k))
    assert peak <= got.stats["peak_bytes"]
    assert got.stats["peak_bytes"] >= 8 * got.stats["largest_table"]


@pytest.mark.parametrize("shape", [(5, 5, 5), (6, 6, 4)], ids=["5x5x5", "6x6x4"])
def test_top5_holds_at_most_5x_what_top1_holds_on_a_grid(shape):
    # loopy grids whose buckets multiply k-lists over cliques of 10^3-10^4 states; the
    # previous elimination (k-list products built whole, then maxed out) held 6.0x and
    # 5.3x top-1's memory here (tracemalloc), now about 3x
    graph = _grid(*shape)
    tables = evaluate(graph, None)
    one, five = search(Exact(), graph, tables, 1), search(Exact(), graph, tables, 5)
    peak1 = _traced_peak(lambda: search(Exact(), graph, tables, 1))
    peak5 = _traced_peak(lambda: search(Exact(), graph, tables, 5))
    assert peak5 <= 5 * peak1
    assert five.stats["peak_bytes"] <= 5 * one.stats["peak_bytes"]
    assert peak1 <= one.stats["peak_bytes"] and peak5 <= five.stats["peak_bytes"]
    assert five.log_potentials[0] == one.log_potentials[0]
    assert np.all(np.diff(five.log_potentials) <= 0) and len(five) == 5


@pytest.mark.parametrize("top_k", [5, 16, 40])
def test_kbest_peak_on_a_loopy_grid(top_k):
    # width-3 cliques of 3-state variables, buckets that multiply two k-best lists
    graph = _grid(3, 4, 3)
    one = infer(graph, None, 1, "exact").stats["largest_table"]
    got = infer(graph, None, top_k, "exact")
    want = infer(graph, None, top_k, "enumerate")
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-9)
    # all-pairs products would have needed k² lists on the largest clique (here the
    # k-list merges of cliques this small run in one pass of about k·ln k pairs each;
    # blocks are cut only above MIN_BLOCK_ENTRIES)
    assert got.stats["largest_table"] < top_k * top_k * one
    assert got.stats["largest_table"] <= max(top_k * one, MIN_BLOCK_ENTRIES)


def test_exact_refuses_beyond_the_budget_with_width_and_size():
    graph = _grid(5, 5, 3)
    ok = infer(graph, None, 4, "exact")
    width, peak = ok.stats["induced_width"], ok.stats["peak_bytes"]
    with pytest.raises(MemoryBudgetError) as e:
        infer(graph, None, 4, "exact", memory_budget=peak - 1)
    msg = str(e.value)
    assert f"induced width {width}" in msg and f"largest table {e.value.entries} entries" in msg
    assert f"would hold {peak / 1e9:.3g} GB at once" in msg and "'beam'" in msg
    assert e.value.bytes_needed == peak >= 8 * e.value.entries
    assert e.value.budget == peak - 1
    # exactly at its peak it is admitted
    assert len(infer(graph, None, 4, "exact", memory_budget=peak)) == 4


def test_a_graph_no_machine_could_eliminate_is_refused_not_a_memory_error():
    graph = _grid(30, 30, 4)  # induced width ≈ 30: 4**31 entries
    for run in (lambda: infer(graph, None, 1, "exact"), lambda: marginals(graph)):
        with pytest.raises(MemoryBudgetError, match="above the memory budget of 2 GB"):
            run()
    # the heuristic still answers
    assert len(infer(graph, None, 1, "beam", width=4)) == 1


_OUT_OF_MEMORY = """
import itertools, re, resource
import subprocess
import sys

import numpy as np
from pgm import FactorGraph, MemoryBudgetError, TabularFactor, Variable, infer, marginals

rng = np.random.default_rng(0)
names = [f"x{i}" for i in range(8)]
graph = FactorGraph(
    [Variable(n, list(range(10))) for n in names],
    [TabularFactor(f"f{a}{b}", [a, b], rng.normal(size=(10, 10)))
     for a, b in itertools.combinations(names, 2)],
)
# Eliminating the first variable of this 8-clique builds 10**7 (x k) entries: within a
# 100 GB budget, but not within an address space capped 150 MB above what is in use.
vm = int(re.search(r"VmSize:\\s+(\\d+) kB", open("/proc/self/status").read()).group(1)) * 1024
resource.setrlimit(resource.RLIMIT_AS, (vm + 150 * 2**20, resource.RLIM_INFINITY))
for query in ("exact", "marginals"):
    try:
        if query == "exact":
            infer(graph, None, top_k=5, backend="exact", memory_budget=10**11)
        else:
            marginals(graph, None, memory_budget=10**11)
    except MemoryBudgetError as exc:
        print(query, "refused:", exc.induced_width, exc.entries)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS and /proc")
def test_running_out_of_memory_is_a_budget_error_never_a_bare_memory_error():
    done = subprocess.run(
        [sys.executable, "-c", _OUT_OF_MEMORY], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "MemoryError" not in done.stderr
    assert "exact refused: 7" in done.stdout
    assert "marginals refused: 7" in done.stdout
