"""``solve(method="auto")`` on UAI 2014 MAR problems: which method ran, error, time.

    python benchmarks/uai_approx_spotcheck.py DIR NAME [NAME ...] [--budget BYTES]

Reads ``DIR/NAME.uai``, ``DIR/NAME.uai.evid`` and the reference ``DIR/NAME.uai.MAR``
(the competition's files, e.g. from the public ``mroavi/uai`` repository's
``uai2014/MAR``), runs ``pgm.solve`` with the memory budget (4 GB by default, as the
issue's trial) and prints per problem: the method, exact or not, BP's report, max and
mean Hellinger distance to the reference marginals, log10 Z (and the mini-bucket upper
bound), wall and CPU time. The ``.evid`` / ``.MAR`` parsing here is minimal (plain and
one-sample ``.evid``); the full readers are ``pgm.formats``' once they ship them.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from pathlib import Path

import numpy as np

import pgm
from pgm.formats import read_uai


def read_evidence(path: Path, graph: pgm.FactorGraph) -> dict:
    tokens = [int(t) for t in path.read_text().split()] if path.is_file() else []
    if not tokens:
        return {}
    if tokens[0] == 1 and len(tokens) == 2 + 2 * tokens[1]:  # one-sample form
        tokens = tokens[1:]
    out = {}
    for k in range(tokens[0]):
        var = graph.variables[tokens[1 + 2 * k]]
        out[var.name] = var.values[tokens[2 + 2 * k]]
    return out


def read_mar(path: Path) -> list[np.ndarray]:
    tokens = path.read_text().split()[1:]
    out, i = [], 1
    for _ in range(int(tokens[0])):
        card = int(tokens[i])
        out.append(np.array([float(t) for t in tokens[i + 1 : i + 1 + card]]))
        i += 1 + card
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path)
    parser.add_argument("names", nargs="+")
    parser.add_argument("--budget", type=int, default=4_000_000_000)
    args = parser.parse_args()
    print(
        "| problem | method | exact | BP iterations / converged | max H | mean H | "
        "log10 Z | upper bound log10 Z | wall s | CPU s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.names:
        graph = read_uai(args.dir / f"{name}.uai")
        evidence = read_evidence(args.dir / f"{name}.uai.evid", graph)
        ref = read_mar(args.dir / f"{name}.uai.MAR")
        t0, c0 = time.perf_counter(), time.process_time()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            answer = pgm.solve(graph, evidence=evidence, memory_budget=args.budget)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        hell = [
            math.sqrt(
                0.5 * float(np.sum((np.sqrt(answer.marginals[v.name]) - np.sqrt(ref[i])) ** 2))
            )
            for i, v in enumerate(graph.variables)
            if v.name not in evidence
        ]
        bp = answer.stats.get("bp")
        report = f"{bp['iterations']} / {bp['converged']}" if bp else "—"
        if caught:
            report += " (warned)"
        ln10 = math.log(10)
        upper = "—" if answer.upper_bound is None else f"{answer.upper_bound / ln10:.3f}"
        print(
            f"| {name} | {answer.method} | {answer.exact} | {report} | {max(hell):.2e} | "
            f"{np.mean(hell):.2e} | {answer.log_partition / ln10:.3f} | {upper} | "
            f"{wall:.1f} | {cpu:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
