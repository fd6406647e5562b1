"""One controller with several factor-graph models on the benchmark, side by side, with tests.

Each ``--model LABEL=SOURCE`` names a results folder of ``gaitgraph evaluate`` (its
``episodes.jsonl``) or an ``episodes.jsonl[.gz]`` file; the episodes of ``--controller``
(default ``proposed``) in each are relabelled ``"<controller> (LABEL)"`` and written
together into ``--out``: the benchmark's tables and figure
(:func:`gaitgraph.benchmark_report.write_benchmark`), the relabelled records
(``episodes.jsonl.gz``) and ``comparison.md``: per terrain cell (family, level; pooled
over the paths), each model against the first (the reference):

* success — counts, the difference in rate, and the two-sided p-value of Fisher's exact
  test, with Holm's step-down correction over all the cells of that comparison (the
  family-wise error rate at 5 %); "yes" marks a difference significant after correction;
* crosstrack (m) — the difference of the means with a seeded percentile bootstrap 95 %
  interval (episodes resampled within each model); "yes" when the interval excludes 0
  (uncorrected for the number of cells: read it as a per-cell figure).

The models must have run the same episodes (same cells and seeds): the script refuses
otherwise, naming the first cell that differs. Nothing here depends on which model wins;
the test and the correction are fixed in this file.

    python benchmarks/compare_models.py --out docs/results/benchmark_rl \\
        --model GA=docs/results/benchmark/episodes.jsonl.gz \\
        --model GA+RL=results/bench_ga_rl --model RL=results/bench_rl_only
"""

from __future__ import annotations

import argparse
import gzip
import json
import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy.stats import fisher_exact

from gaitgraph.benchmark_report import terrain_of, write_benchmark
from gaitgraph.episode_store import read_records
from gaitgraph.protocol import episode_key
from sim.world.robot import RobotGeometry

BOOTSTRAP_SAMPLES = 10_000
ALPHA = 0.05


def cell_of(record: dict) -> tuple[str, float]:
    family, level = terrain_of(record)
    return family, round(level, 4)


def _episode_keys(records: list[dict]) -> set:
    """The episode keys without the controller (each model is one controller)."""
    return {episode_key(r)[1:] for r in records}


def _holm(p_values: list[float]) -> list[float]:
    """Holm-adjusted p-values (same order as given)."""
    order = np.argsort(p_values)
    adjusted = np.empty(len(p_values))
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, (len(p_values) - rank) * p_values[index])
        adjusted[index] = min(1.0, running)
    return adjusted.tolist()


def _bootstrap_difference(a: np.ndarray, b: np.ndarray, key: str) -> tuple[float, float]:
    rng = np.random.default_rng(zlib.crc32(key.encode()))
    da = rng.choice(a, size=(BOOTSTRAP_SAMPLES, a.size)).mean(axis=1)
    db = rng.choice(b, size=(BOOTSTRAP_SAMPLES, b.size)).mean(axis=1)
    low, high = np.percentile(db - da, [2.5, 97.5])
    return float(low), float(high)


def _by_cell(records: list[dict]) -> dict:
    cells = defaultdict(list)
    for r in records:
        cells[cell_of(r)].append(r)
    return cells


def compare(reference: tuple[str, list], other: tuple[str, list]) -> list[str]:
    """The comparison.md rows of ``other`` against ``reference`` (label, records)."""
    ref_cells, cells = _by_cell(reference[1]), _by_cell(other[1])
    keys = sorted(ref_cells, key=lambda c: (c[0] != "flat", c))  # flat ground first
    tests = []
    for key in keys:
        a, b = ref_cells[key], cells[key]
        sa, sb = sum(r["success"] for r in a), sum(r["success"] for r in b)
        _, p = fisher_exact([[sa, len(a) - sa], [sb, len(b) - sb]])
        tests.append((key, a, b, sa, sb, float(p)))
    adjusted = _holm([t[5] for t in tests])
    rows = []
    for (key, a, b, sa, sb, p), p_holm in zip(tests, adjusted, strict=True):
        ca = np.array([r["crosstrack_mean_m"] for r in a], dtype=float)
        cb = np.array([r["crosstrack_mean_m"] for r in b], dtype=float)
        low, high = _bootstrap_difference(ca, cb, f"{other[0]}|{key}")
        rows.append(
            f"| {other[0]} vs {reference[0]} | {key[0]} | {key[1]:.2f} | {sb}/{len(b)} vs "
            f"{sa}/{len(a)} | {100 * (sb / len(b) - sa / len(a)):+.0f} pp | {p:.3g} | "
            f"{p_holm:.3g} | {'yes' if p_holm < ALPHA else 'no'} | "
            f"{cb.mean() - ca.mean():+.3f} [{low:+.3f}, {high:+.3f}] | "
            f"{'yes' if low > 0 or high < 0 else 'no'} |"
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", action="append", required=True, metavar="LABEL=SOURCE")
    parser.add_argument("--controller", default="proposed")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    models = []
    for item in args.model:
        label, sep, source = item.partition("=")
        if not sep or not label or not source:
            parser.error(f"--model: expected LABEL=SOURCE, got {item!r}")
        records = [r for r in read_records(source) if r["controller"] == args.controller]
        if not records:
            parser.error(f"--model {label}: no {args.controller!r} episodes in {source}")
        for r in records:
            r["controller"] = f"{args.controller} ({label})"
        models.append((label, records))
    reference_keys = _episode_keys(models[0][1])
    for label, records in models[1:]:
        missing = sorted(reference_keys ^ _episode_keys(records))
        if missing:
            parser.error(f"--model {label}: not the same episodes as {models[0][0]}: {missing[0]}")
    out = Path(args.out)
    records = [r for _, recs in models for r in recs]
    write_benchmark(records, out, RobotGeometry().total_mass_kg)
    with gzip.open(out / "episodes.jsonl.gz", "wt") as handle:
        handle.writelines(json.dumps(r) + "\n" for r in records)
    lines = [
        "| comparison | family | level (m) | successes | Δ success | Fisher p | Holm p | "
        "significant | Δ crosstrack (m) [95 %] | significant |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for other in models[1:]:
        lines += compare(models[0], other)
    (out / "comparison.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
