"""pgm on the Fig. 5 preset with the default domains (6,220,800 joint states).

Prints median latencies (ms, one thread) over random contexts E ~ U[0, 0.1] m,
B ~ U[-1, 1] 1/m (seeded) of: one evaluation of all factor networks, exact top-1 and
top-16 search, beam widths 4/16/64 with top-1 agreement against exact, pyro MAP, and the
whole step (networks + exact top-16 search). The networks are the untrained seed-0
initialisation unless trained weights ship in training/data/models/fig5.*.

Then, on the shipped networks (asia, alarm) and, when pgmpy is installed, on munin
(1,041 variables, pgmpy's example model): the time to build the graph and compute its
min-fill order (one core, process time), the induced width, exact's planned peak
(``stats["peak_bytes"]``) and largest array, and the tracemalloc peak of a top-1 and a
top-5 search (the k-best goal is top-5 ≤ 5 × top-1).
Run: .venv/bin/python benchmarks/bench_pgm.py
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import torch
from goal_report import peak_memory_mb, record_goal

import pgm
from cpg import DEFAULT_DOMAINS
from gaitgraph.commands.pgm_commands import load_cli_graph

NUM_CONTEXTS = 200
NUM_PYRO = 40
GOALS = {"exact top-16 search": 1.0, "whole step: networks + exact top-16": 2.0}
#: exact top-16's ratio goal: its median latency / pyro's MAP search's (same run). The
#: absolute goal, 1 ms, on the reference machine of 2026-12-16, where pyro's MAP of the
#: same tables took about 6 ms (docs/pgm.md: 5.9-8.0 ms at load <= 4.6): 1 / 6
#: (docs/testing.md)
RATIO_GOAL = 1.0 / 6.0


def _median_ms(fn, items) -> float:
    fn(items[0])  # warm-up
    times = []
    for item in items:
        t0 = time.perf_counter()
        fn(item)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def main() -> None:
    torch.set_num_threads(1)
    graph = load_cli_graph("fig5", None)
    assert graph.joint_size == int(np.prod([len(v) for k, v in DEFAULT_DOMAINS.items()]))
    rng = np.random.default_rng(0)
    contexts = [
        pgm.Context.point({"E": float(rng.uniform(0, 0.1)), "B": float(rng.uniform(-1, 1))})
        for _ in range(NUM_CONTEXTS)
    ]
    print(f"fig5 preset: {graph}")
    tables = [pgm.evaluate(graph, c) for c in contexts]
    exact = pgm.make_backend("exact")
    rows = []
    rows.append(
        (
            "all factor networks, one evaluation",
            _median_ms(lambda c: pgm.evaluate(graph, c), contexts),
        )
    )
    ref1 = [pgm.search(exact, graph, t, 1) for t in tables]
    ref16 = [pgm.search(exact, graph, t, 16) for t in tables]
    rows.append(
        ("exact top-1 search", _median_ms(lambda t: pgm.search(exact, graph, t, 1), tables))
    )
    rows.append(
        ("exact top-16 search", _median_ms(lambda t: pgm.search(exact, graph, t, 16), tables))
    )
    rows.append(
        (
            "whole step: networks + exact top-16",
            _median_ms(lambda c: pgm.infer(graph, c, 16, exact), contexts),
        )
    )
    agreement: dict[str, float] = {}
    regret: dict[str, float] = {}
    for width in (4, 16, 64):
        beam = pgm.make_backend("beam", width=width)
        rows.append(
            (
                f"beam width {width} search",
                _median_ms(lambda t, be=beam: pgm.search(be, graph, t, 1), tables),
            )
        )
        found = [pgm.search(beam, graph, t, 1) for t in tables]
        hits = [np.array_equal(f.indices[0], r.indices[0]) for f, r in zip(found, ref1)]
        gaps = [r.log_potentials[0] - f.log_potentials[0] for f, r in zip(found, ref1)]
        agreement[f"beam width {width}"] = float(np.mean(hits))
        regret[f"beam width {width}"] = float(np.mean(gaps))
    pyro_be = pgm.make_backend("pyro")
    rows.append(
        (
            "pyro MAP search",
            _median_ms(lambda t: pgm.search(pyro_be, graph, t, 1), tables[:NUM_PYRO]),
        )
    )
    agreement["pyro MAP"] = float(
        np.mean(
            [
                np.array_equal(pgm.search(pyro_be, graph, t, 1).indices[0], r.indices[0])
                for t, r in zip(tables[:NUM_PYRO], ref1)
            ]
        )
    )
    print(f"median latency over {NUM_CONTEXTS} contexts ({NUM_PYRO} for pyro), one thread:")
    for name, ms in rows:
        goal = f"   (goal <= {GOALS[name]} ms)" if name in GOALS else ""
        print(f"  {name:<36} {ms:8.3f} ms{goal}")
    print(f"top-1 agreement with exact ({NUM_CONTEXTS} contexts; {NUM_PYRO} for pyro):")
    for name, frac in agreement.items():
        goal = "   (goal >= 99%)" if name == "beam width 16" else ""
        gap = f"   mean top-1 regret {regret[name]:.2e} nats" if name in regret else ""
        print(f"  {name:<36} {100 * frac:7.1f} %{goal}{gap}")
    largest = ref16[0].stats["largest_table"]
    print(f"exact top-16 peak intermediate array: {largest} entries (joint: {graph.joint_size})")
    # measured: the peak of numpy allocations of one top-16 search (tables precomputed),
    # the worst over a few contexts, against k x the largest factor table of the graph
    peaks = [peak_memory_mb(lambda t=t: pgm.search(exact, graph, t, 16)) for t in tables[:5]]
    traced_mb = max(p[1] for p in peaks)
    rss_mb = max(p[2] for p in peaks)
    largest_factor_mb = max(t.nbytes for t in tables[0].tables) / 1e6
    joint_mb = graph.joint_size * 8 / 1e6
    print(
        f"exact top-16 peak memory: tracemalloc {traced_mb:.3f} MB, RSS growth {rss_mb:.3f} MB; "
        f"largest factor table {1e3 * largest_factor_mb:.2f} kB x 16 = "
        f"{16e3 * largest_factor_mb:.1f} kB; "
        f"the float64 joint would be {joint_mb:.0f} MB"
    )
    exact16 = dict(rows)["exact top-16 search"]
    goal = "exact top-16 on the Fig. 5 preset"
    record_goal(
        f"{goal}: median latency",
        exact16,
        "ms",
        GOALS["exact top-16 search"],
        "<=",
        reference=dict(rows)["pyro MAP search"],
        reference_name=f"pyro MAP search, median of {NUM_PYRO}",
        ratio_limit=RATIO_GOAL,
    )
    # "never the joint": the measured peak of the whole call (Python objects included)
    # against the joint's float64 table; "<= largest factor x k": the largest array the
    # search allocated, as the backend counts it, against k x the largest factor table
    record_goal(
        f"{goal}: peak memory of the call vs the float64 joint",
        max(traced_mb, rss_mb),
        "MB",
        joint_mb,
        "<=",
    )
    largest_factor = max(t.size for t in tables[0].tables)
    record_goal(
        f"{goal}: largest intermediate array vs largest factor x k",
        max(r.stats["largest_table"] for r in ref16),
        "entries",
        16 * largest_factor,
        "<=",
    )
    record_goal(
        "beam width 16 top-1 agrees with exact (issue 10, production inference)",
        100 * agreement["beam width 16"],
        "%",
        99.0,
        ">=",
    )
    enum = pgm.make_backend("enumerate")
    same = all(
        np.array_equal(pgm.search(enum, graph, t, 16).indices, r.indices)
        for t, r in zip(tables[:3], ref16)
    )
    print(f"exact top-16 == enumerate top-16 on 3 contexts: {same}")


def _munin_graph() -> pgm.FactorGraph | None:
    """munin's structure (uniform tables: the order depends on the scopes only), or None."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from pgmpy.utils import get_example_model

            model = get_example_model("munin")
    except Exception:  # pgmpy missing or the model not available offline
        return None
    states = {n: model.get_cardinality(n) for n in model.nodes()}
    variables = [pgm.Variable(n, list(range(s))) for n, s in sorted(states.items())]
    factors = [
        pgm.TabularFactor(f"p_{c.variable}", list(c.variables), np.zeros(c.values.shape))
        for c in model.get_cpds()
    ]
    return pgm.FactorGraph(variables, factors)


def networks() -> None:
    from pgm.formats import load_network
    from pgm.infer.kbest_plan import plan_kbest

    print("networks: build + min-fill order (process time, one core), exact's peaks")
    graphs = [(name, lambda name=name: load_network(name)) for name in ("asia", "alarm")]
    graphs.append(("munin", _munin_graph))
    for name, build in graphs:
        graph = build()
        if graph is None:
            print(f"  {name}: skipped (needs pgmpy's example model)")
            continue
        # rebuild from the same variables and factors: time the build and the ordering
        t0 = time.process_time()
        again = pgm.FactorGraph(graph.variables, graph.factors, graph.contexts)
        order = again.elimination_order()
        order_s = time.process_time() - t0
        tables = pgm.evaluate(again, None)
        plan1, plan5 = (plan_kbest(tables.sizes, tables.axes, order, k) for k in (1, 5))
        line = (
            f"  {name:<6} {len(graph.variables):5d} variables  build+order {order_s:7.3f} s"
            f"  width {plan1.induced_width:3d}  planned peak top-1 {plan1.peak_bytes / 1e6:.2f} MB"
            f"  top-5 {plan5.peak_bytes / 1e6:.2f} MB"
        )
        if plan5.peak_bytes <= 2e8:  # run it when it is small enough for this machine
            exact = pgm.make_backend("exact")
            pgm.search(exact, again, tables, 1)  # warm (orders and plans cached)
            pgm.search(exact, again, tables, 5)
            runs = [
                peak_memory_mb(lambda k=k, b=exact, g=again, t=tables: pgm.search(b, g, t, k))
                for k in (1, 5)
            ]
            (one, mb1, _), (five, mb5, _) = runs
            line += (
                f"  largest array top-1 {one.stats['largest_table']}, top-5"
                f" {five.stats['largest_table']};"
                f" tracemalloc peak {mb1:.2f} MB -> {mb5:.2f} MB ({mb5 / mb1:.2f}x; goal <= 5x)"
            )
            if name == "munin":
                record_goal(
                    "pgm exact top-5 on munin: traced peak memory vs 5 x top-1's (issue 14)",
                    mb5,
                    "MB",
                    5 * mb1,
                    "<=",
                )
        if name == "munin":
            record_goal(
                "pgm graph build + min-fill order on munin, one core (issue 14)",
                order_s,
                "s",
                2.0,
                "<=",
            )
        print(line)


if __name__ == "__main__":
    main()
    networks()
