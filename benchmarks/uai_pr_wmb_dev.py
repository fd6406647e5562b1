"""The tightened weighted mini-bucket bound and its importance sampling on UAI problems.

    python benchmarks/uai_pr_wmb_dev.py FILE.uai[.gz] [...] [--entries 18,20]
        [--wmb-seconds 4] [--is-seconds 6] [--seed 0] [--exact]

For each model (its ``.evid`` beside it) and each mini-bucket size (2^k states): the
uniform-weight bound, the tightened bound after ``--wmb-seconds``, then importance
sampling with its proposal for ``--is-seconds``: log10 Ẑ, the 95 % lower bound, samples
and effective sample size, each against the truth: the ``.PR`` reference beside the
model when there is one, else (``--exact``) our exact contraction's log Z. Used to fix
the settings of ``solve``'s PR approximation on development problems (docs/pgm.md).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from pgm.formats import read_evidence, read_graph, read_result
from pgm.infer.uai_task import solve, tables_order
from pgm.infer.wmb import wmb
from pgm.infer.wmb_sampling import wmb_importance
from pgm.tables import evaluate

LOG10 = math.log(10.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--entries", default="18", help="comma-separated log2 mini-bucket sizes")
    ap.add_argument("--wmb-seconds", type=float, default=4.0)
    ap.add_argument("--is-seconds", type=float, default=6.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--exact", action="store_true", help="truth by exact contraction")
    args = ap.parse_args(argv)
    print(
        "| problem | 2^k | uniform − truth | tightened − truth | iterations | WMB s "
        "| IS log10 Ẑ − truth | lower − truth | samples | ESS | IS s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for model in args.models:
        stem = model[: -len(".gz")] if model.endswith(".gz") else model
        graph = read_graph(model)
        evidence = read_evidence(f"{stem}.evid")
        if Path(f"{stem}.PR").is_file() and not args.exact:
            truth = read_result(f"{stem}.PR").log10_z
        else:
            truth = solve(graph, evidence, "PR").log10_z
        tables = evaluate(graph, None).observe(evidence)
        order = tables_order(graph, tables)
        for k in (int(e) for e in args.entries.split(",")):
            t0 = time.process_time()
            bound = wmb(
                tables, order, max_entries=1 << k, time_limit=args.wmb_seconds, max_iter=100
            )
            t1 = time.process_time()
            est = wmb_importance(tables, bound, seed=args.seed, time_limit=args.is_seconds,
                                 samples=10**7)  # fmt: skip
            t2 = time.process_time()
            print(
                f"| {Path(stem).name} | {k} | {bound.initial / LOG10 - truth:.2f} "
                f"| {bound.upper / LOG10 - truth:.2f} | {bound.iterations} ({bound.stopped}) "
                f"| {t1 - t0:.1f} | {est.log_z / LOG10 - truth:+.3f} "
                f"| {est.lower / LOG10 - truth:+.2f} | {est.samples} | {est.ess:.0f} "
                f"| {t2 - t1:.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
