"""Tables and figures of an evaluation, computed from its ``episodes.jsonl`` records alone.

* ``table1.md`` / ``table1.csv`` — the paper's Table I layout: one block per terrain,
  rows = controllers, columns = paths, each cell "mean crosstrack m (success %)".
* ``table1_intervals.md`` — the same cells with their 95 % intervals: a seeded bootstrap
  interval of the mean crosstrack and the Wilson interval of the success rate
  (:mod:`sim.evaluation.intervals`), so two cells can be compared honestly.
* ``paths_<terrain>.png`` — the paper's Tables III/IV: one panel per (controller, path)
  with the desired path and every executed path of the cell.
* ``table2.md`` — the paper's Table II layout for a fault protocol: rows = conditions,
  columns = (terrain, path).
* For the benchmark's terrain cells (labels ``<family>@<level>``): ``benchmark.md`` /
  ``.csv`` and ``difficulty.png`` (:mod:`gaitgraph.benchmark_report`) instead of the
  path plots.

Mean crosstrack of a cell = the mean over its episodes of each episode's mean 1 Hz
crosstrack (m); success = the percentage of episodes that reached the path's end.
"""

from __future__ import annotations

import csv
import io
import math
import zlib
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "CONTROLLER_LABELS",
    "cell_table",
    "table1_markdown",
    "table1_csv",
    "table1_intervals_markdown",
    "table2_markdown",
    "plot_cells",
    "write_report",
]

CONTROLLER_LABELS = {"baseline": "Baseline", "kent2021": "Kent et al. [7]", "proposed": "Proposed"}
TERRAIN_LABELS = {"flat": "Flat Terrain", "nonflat": "Non-flat Terrain"}


def _ordered(values: Iterable[str]) -> list[str]:
    seen: list[str] = []
    for v in values:
        if v not in seen:
            seen.append(v)
    return seen


def cell_table(records: Sequence[dict], key: str = "controller") -> dict[tuple, dict]:
    """(row key value, path, terrain) → {"episodes", "crosstrack_mean_m", "success_rate"}."""
    groups: dict[tuple, list[dict]] = {}
    for rec in records:
        groups.setdefault((rec[key], str(rec["path"]), rec["terrain"]), []).append(rec)
    out = {}
    for k, recs in groups.items():
        errs = [r["crosstrack_mean_m"] for r in recs]
        errs = [e for e in errs if e is not None and math.isfinite(e)]
        out[k] = {
            "episodes": len(recs),
            "crosstrack_mean_m": float(np.mean(errs)) if errs else None,
            "success_rate": sum(bool(r["success"]) for r in recs) / len(recs),
        }
    return out


def _fmt(cell: dict | None) -> str:
    if cell is None:
        return "–"
    err = "n/a" if cell["crosstrack_mean_m"] is None else f"{cell['crosstrack_mean_m']:.2f} m"
    return f"{err} ({100 * cell['success_rate']:.0f})"


def _path_label(path: str) -> str:
    return f"Path {path}" if path.isdigit() else path


def table1_markdown(records: Sequence[dict]) -> str:
    cells = cell_table(records)
    controllers = _ordered(r["controller"] for r in records)
    paths = _ordered(str(r["path"]) for r in records)
    terrains = _ordered(r["terrain"] for r in records)
    lines = []
    for terrain in terrains:
        lines.append(f"**{TERRAIN_LABELS.get(terrain, terrain)}**")
        lines.append("")
        lines.append("| | " + " | ".join(_path_label(p) for p in paths) + " |")
        lines.append("|---|" + "---|" * len(paths))
        for c in controllers:
            row = [_fmt(cells.get((c, p, terrain))) for p in paths]
            lines.append(f"| {CONTROLLER_LABELS.get(c, c)} | " + " | ".join(row) + " |")
        lines.append("")
    lines.append(
        "Mean crosstrack error (m) over the episodes of each cell; in parentheses the "
        "percentage of episodes that reached the end of the path."
    )
    return "\n".join(lines) + "\n"


def _interval_cell(recs: Sequence[dict], seed: int) -> str:
    from sim.evaluation.intervals import bootstrap_mean, wilson

    errs = [r["crosstrack_mean_m"] for r in recs]
    mean, low, high = bootstrap_mean(errs, seed=seed)
    rate, s_low, s_high = wilson(sum(bool(r["success"]) for r in recs), len(recs))
    err = "n/a" if not math.isfinite(mean) else f"{mean:.2f} [{low:.2f}, {high:.2f}] m"
    return f"{err}, {100 * rate:.0f} % [{100 * s_low:.0f}, {100 * s_high:.0f}]"


def table1_intervals_markdown(records: Sequence[dict]) -> str:
    """Table I with 95 % intervals: crosstrack mean [seeded bootstrap], success [Wilson]."""
    groups: dict[tuple, list[dict]] = {}
    for rec in records:
        groups.setdefault((rec["controller"], str(rec["path"]), rec["terrain"]), []).append(rec)
    controllers = _ordered(r["controller"] for r in records)
    paths = _ordered(str(r["path"]) for r in records)
    terrains = _ordered(r["terrain"] for r in records)
    lines = []
    for terrain in terrains:
        lines += [f"**{TERRAIN_LABELS.get(terrain, terrain)}**", ""]
        lines.append("| | " + " | ".join(_path_label(p) for p in paths) + " |")
        lines.append("|---|" + "---|" * len(paths))
        for c in controllers:
            row = []
            for p in paths:
                recs = groups.get((c, p, terrain))
                # One fixed seed per cell, from its name: the table is the same every run.
                seed = zlib.crc32(f"{c}|{p}|{terrain}".encode())
                row.append(_interval_cell(recs, seed) if recs else "–")
            lines.append(f"| {CONTROLLER_LABELS.get(c, c)} | " + " | ".join(row) + " |")
        lines.append("")
    lines.append(
        "Mean crosstrack error (m) with its seeded bootstrap 95 % interval, and the "
        "percentage of episodes that reached the end of the path with its Wilson 95 % "
        "interval."
    )
    return "\n".join(lines) + "\n"


def table1_csv(records: Sequence[dict]) -> str:
    cells = cell_table(records)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["terrain", "controller", "path", "episodes", "crosstrack_mean_m", "success_pct"])
    for (controller, path, terrain), cell in cells.items():
        err = cell["crosstrack_mean_m"]
        w.writerow(
            [
                terrain,
                controller,
                path,
                cell["episodes"],
                "" if err is None else f"{err:.4f}",
                f"{100 * cell['success_rate']:.1f}",
            ]
        )
    return buf.getvalue()


def table2_markdown(records: Sequence[dict]) -> str:
    """Rows = fault conditions (record key ``condition``), columns = (terrain, path)."""
    cells = cell_table(records, key="condition")
    conditions = _ordered(r["condition"] for r in records)
    paths = _ordered(str(r["path"]) for r in records)
    terrains = _ordered(r["terrain"] for r in records)
    cols = [(t, p) for t in terrains for p in paths]
    head = " | ".join(f"{TERRAIN_LABELS.get(t, t).split()[0]}, {_path_label(p)}" for t, p in cols)
    lines = [f"| condition | {head} |", "|---|" + "---|" * len(cols)]
    for cond in conditions:
        row = [_fmt(cells.get((cond, p, t))) for t, p in cols]
        lines.append(f"| {cond} | " + " | ".join(row) + " |")
    controllers = ", ".join(
        CONTROLLER_LABELS.get(c, c) for c in _ordered(r["controller"] for r in records)
    )
    lines.append("")
    lines.append(
        f"Controller: {controllers}. Mean crosstrack error (m); in parentheses the percentage "
        "of episodes that reached the end of the path."
    )
    return "\n".join(lines) + "\n"


def plot_cells(records: Sequence[dict], out_dir: Path, key: str = "controller") -> list[Path]:
    """One PNG per terrain: rows = ``key`` values, columns = paths (Tables III/IV)."""
    from sim.evaluation.plots import PathPanel, plot_path_grid
    from sim.world.paths import Path as SimPath

    rows_of = _ordered(r[key] for r in records)
    paths = _ordered(str(r["path"]) for r in records)
    written = []
    for terrain in _ordered(r["terrain"] for r in records):
        grid = []
        for row_value in rows_of:
            panels = []
            for p in paths:
                recs = [
                    r
                    for r in records
                    if r[key] == row_value and str(r["path"]) == p and r["terrain"] == terrain
                ]
                if not recs:
                    continue
                path = SimPath(_path_label(p), np.asarray(recs[0]["path_xy"], dtype=float))
                trajs = [np.asarray(r["trajectory"], dtype=float) for r in recs if r["trajectory"]]
                label = CONTROLLER_LABELS.get(row_value, row_value)
                panels.append(PathPanel(path, trajs, None, f"{label}, {_path_label(p)}", False))
            if panels:
                grid.append(panels)
        if not grid:
            continue
        out = out_dir / f"paths_{terrain}.png"
        plot_path_grid(grid, out, title=TERRAIN_LABELS.get(terrain, terrain))
        written.append(out)
    return written


def write_report(records: Sequence[dict], out_dir: str | Path, faults: bool = False) -> list[Path]:
    """Write the tables (and path plots) of ``records`` into ``out_dir``; return the files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if faults:
        (out / "table2.md").write_text(table2_markdown(records))
        files.append(out / "table2.md")
        files += plot_cells(records, out, key="condition")
        return files
    (out / "table1.md").write_text(table1_markdown(records))
    (out / "table1.csv").write_text(table1_csv(records))
    (out / "table1_intervals.md").write_text(table1_intervals_markdown(records))
    files += [out / "table1.md", out / "table1.csv", out / "table1_intervals.md"]
    if any("@" in str(r["terrain"]) for r in records):  # benchmark cells (gaitgraph.benchmark)
        from gaitgraph.benchmark_report import write_benchmark
        from sim.world.robot import RobotGeometry

        write_benchmark(records, out, RobotGeometry().total_mass_kg)
        return files + [out / n for n in ("benchmark.md", "benchmark.csv", "difficulty.png")]
    files += plot_cells(records, out)
    return files
