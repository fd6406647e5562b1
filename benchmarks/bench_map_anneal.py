"""The MAP search's annealing, side by side: numpy (``pgm.infer.anneal``) against the
compiled kernel (``pgm.infer.tempering``), on one UAI model.

``benchmarks/bench_map_anneal.py MODEL.uai [--sweeps N] [--replicas R] [--repeat K]``

Both run the same number of sweeps with the same replicas on the model's floored,
merged tables (as ``map_search`` gives them), each with its own temperatures (numpy:
its defaults, 0.8 → 0.1 times the merged tables' spread, as the earlier ``map_search``
ran it; compiled: ``map_search``'s ``T_START`` → ``T_END`` times the unfloored,
unmerged tables' spread), one after the other, ``--repeat`` times alternating. Printed
per engine: the process CPU seconds (median over the repeats), nanoseconds per
variable visit (CPU seconds / (sweeps × replicas × free variables)) and the best log10
value reached in each repeat. CPU time, not wall time: the machine is shared.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("model")
    ap.add_argument("--sweeps", type=int, default=200)
    ap.add_argument("--replicas", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from pgm.formats import read_evidence, read_graph
    from pgm.infer.anneal import anneal, spread
    from pgm.infer.loopy_bp import merge_subsumed
    from pgm.infer.map_search import T_END, T_START
    from pgm.infer.mplp import floored
    from pgm.infer.tempering import flatten, tempering
    from pgm.tables import evaluate

    graph = read_graph(args.model)
    tables = evaluate(graph, None).observe(read_evidence(f"{args.model}.evid"))
    work = merge_subsumed(floored(tables))
    flat = flatten(work)
    scale = spread(tables)
    free = sum(1 for s in work.sizes if s > 1)
    tempering(work, sweeps=1, replicas=1, flat=flat)  # the kernel loaded (or compiled)
    engines = {
        "numpy (anneal)": lambda seed: (
            anneal(work, sweeps=args.sweeps, replicas=args.replicas, seed=seed).log_value
        ),
        "compiled (tempering)": lambda seed: (
            tempering(
                work,
                sweeps=args.sweeps,
                replicas=args.replicas,
                t_min=T_END,
                t_max=T_START,
                exchange=False,
                seed=seed,
                scale=scale,
                flat=flat,
            ).log_value
        ),
    }
    cpu: dict[str, list[float]] = {k: [] for k in engines}
    best: dict[str, list[float]] = {k: [] for k in engines}
    for seed in range(args.repeat):
        for name, run in engines.items():
            c0 = time.process_time()
            value = run(seed)
            cpu[name].append(time.process_time() - c0)
            best[name].append(value / math.log(10))
    visits = args.sweeps * args.replicas * free
    print(f"{args.model}: {free} free variables, {args.sweeps} sweeps x {args.replicas} replicas")
    print("| engine | CPU s (median) | ns per visit | best log10 per repeat |")
    print("|---|---|---|---|")
    for name in engines:
        med = statistics.median(cpu[name])
        values = ", ".join(f"{v:.2f}" for v in best[name])
        print(f"| {name} | {med:.3f} | {1e9 * med / visits:.0f} | {values} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
