"""Min-fill orders on UAI models: the Python loop against the compiled kernel, side by side.

For each ``.uai`` file: the interaction graph of its tables, then
``pgm.orders._python_min_fill`` (the Python loop, never handing over) and
``pgm.min_fill_kernel.min_fill_kernel`` on the same inputs, plain and weighted by domain
size; the seconds of each (one call; the kernel's compilation or cache load is paid
before timing), their ratio, and whether the two orders are identical (they must be).
``pgm.orders.min_fill_order`` picks between them (module constants there).

Run: .venv/bin/python benchmarks/bench_orders.py [MODEL.uai ...]
(default: the committed development subset, ``tests/data/uai2014/MAR/*.uai.gz``)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pgm import orders
from pgm.formats.uai import read_uai
from pgm.min_fill_kernel import min_fill_kernel

DEFAULT_MODELS = Path(__file__).resolve().parent.parent / "tests" / "data" / "uai2014" / "MAR"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", type=Path)
    args = parser.parse_args()
    models = args.models or sorted(DEFAULT_MODELS.glob("*.uai.gz"))
    min_fill_kernel(3, [[0, 1], [1, 2]], [0, 1, 2], [2, 3, 2])  # compile or load once
    print("| model | variables | tables | fill | Python s | kernel s | ratio | same order |")
    print("|---|---|---|---|---|---|---|---|")
    for path in models:
        graph = read_uai(path)
        scopes = [graph.scope_axes(f) for f in graph.factors]
        n = len(graph.variables)
        sizes = [v.size for v in graph.variables]
        for kind, weights in (("plain", None), ("weighted", sizes)):
            t0 = time.perf_counter()
            python = orders._python_min_fill(n, scopes, set(range(n)), weights, None)
            t1 = time.perf_counter()
            kernel = min_fill_kernel(n, scopes, range(n), weights)
            t2 = time.perf_counter()
            print(
                f"| {path.name.split('.')[0]} | {n} | {len(scopes)} | {kind} | {t1 - t0:.3f} | "
                f"{t2 - t1:.4f} | {(t1 - t0) / (t2 - t1):.1f} | {python == kernel} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
