"""Wall time of the ablation report (gaitgraph.ablation_report) at the size of issue 19's
ablation: 5 terrains (flat, ramp 0.10 and 0.20 m, boards 0.10 and 0.15 m) × 3 paths × 10
repeats per variant, 16 comparisons.

    .venv/bin/python benchmarks/ablation_report.py [--comparisons 16] [--resamples 10000]

The records are the committed benchmark's (docs/results/benchmark: baseline, kent2021 and
proposed on the same seeds), restricted to those terrains; variant i is a copy of one of
the three controllers under the name ``v<i>``, so the pairs, the metrics and the replans
are real and the work per comparison is that of the real design. Prints the seconds spent
in computing the rows and in writing the four files.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

TERRAINS = ("flat", "ramp_along_path@0.10", "ramp_along_path@0.20", "boards@0.10", "boards@0.15")
CONTROLLERS = ("proposed", "kent2021", "baseline")


def main() -> None:
    from gaitgraph.ablation_config import Comparison
    from gaitgraph.ablation_report import comparison_rows, write_ablation
    from gaitgraph.episode_store import read_records

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--comparisons", type=int, default=16)
    parser.add_argument("--resamples", type=int, default=10_000)
    args = parser.parse_args()
    folder = Path(__file__).resolve().parents[1] / "docs" / "results" / "benchmark"
    base = [r for r in read_records(folder) if r["terrain"] in TERRAINS]
    by_controller = {c: [r for r in base if r["controller"] == c] for c in CONTROLLERS}
    records, comparisons = [], []
    for i in range(args.comparisons + 1):
        source = CONTROLLERS[i % len(CONTROLLERS)]
        records += [{**r, "controller": f"v{i}"} for r in by_controller[source]]
        if i:
            comparisons.append(Comparison(f"effect {i}", f"family {i % 3}", "v0", f"v{i}"))
    print(f"{len(records)} records, {len(comparisons)} comparisons, {len(TERRAINS)} terrains")
    start = time.perf_counter()
    rows = comparison_rows(records, comparisons, args.resamples)
    rows_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        write_ablation(records, comparisons, out, resamples=args.resamples)
        write_s = time.perf_counter() - start
    print(f"comparison_rows: {len(rows)} rows in {rows_s:.2f} s")
    print(f"write_ablation (rows + replan table + md/csv + forest.png): {write_s:.2f} s")


if __name__ == "__main__":
    main()
