"""Tables and figures of an evaluation, computed from its ``episodes.jsonl`` records alone.

* ``table1.md`` / ``table1.csv`` — the paper's Table I layout: one block per terrain,
  rows = controllers, columns = paths, each cell "mean crosstrack m (success %)".
* ``table1_intervals.md`` — the same cells with their 95 % intervals: a seeded bootstrap
  interval of the mean crosstrack and the Wilson interval of the success rate
  (:mod:`sim.evaluation.intervals`), so two cells can be compared honestly.
* ``paths_<terrain>.png`` — the paper's Tables III/IV: one panel per (controller, path)
  with the desired path and every executed path of the cell.
* Success is reported under the primary rule (the record's ``success``) and the two
  alternatives of :mod:`sim.evaluation.success_rules` (within 0.5 m of the end; progress
  >= 98 % within 0.5 m of the path): a second block of ``table1.md``, two more columns
  of ``table1.csv`` and of ``table1_intervals.md``; ``success_rules.md`` lists the cells
  where a comparison of two controllers (Wilson intervals apart or overlapping) changes
  with the rule (:mod:`sim.evaluation.rule_changes`).
* Path plots draw each episode's obstacles, regenerated from its terrain label and seed
  with the run's ``settings.json`` (:mod:`gaitgraph.record_terrain`; none without it),
  and mark failed episodes (dashed, x at the end).
* ``table2.md`` — the paper's Table II layout for a fault protocol: rows = conditions,
  columns = (terrain, path).
* For the benchmark's terrain cells (labels ``<family>@<level>``): ``benchmark.md`` /
  ``.csv`` and ``difficulty.png`` (:mod:`gaitgraph.benchmark_report`) instead of the
  path plots.

Mean crosstrack of a cell = the mean over its episodes of each episode's mean 1 Hz
crosstrack (m); success = the percentage of episodes that reached the path's end.
Bootstrap intervals are seeded by the set of records the mean is over
(:func:`sim.evaluation.intervals.bootstrap_records`): the same records, the same interval
here and in ``benchmark.md``.
"""

from __future__ import annotations

import csv
import io
import math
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
    "rule_changes_markdown",
    "rule_flags",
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


def rule_flags(record: dict) -> dict[str, bool]:
    """{rule: success} of a record (:data:`sim.evaluation.success_rules.RULES`); the
    ``success_<rule>`` fields when the record carries them (computed once by
    :func:`write_report`), else recomputed from its trajectory."""
    from sim.evaluation.success_rules import RULES, success_flags

    alternatives = RULES[1:]
    if all(f"success_{rule}" in record for rule in alternatives):
        return {"primary": bool(record["success"]),
                **{rule: bool(record[f"success_{rule}"]) for rule in alternatives}}  # fmt: skip
    return success_flags(record)


def _with_rules(records: Sequence[dict], goal_tolerance_m: float = 0.3) -> list[dict]:
    """The records with ``success_<rule>``, ``progress_98_censored`` and
    ``end_progress_fraction`` (:func:`sim.evaluation.success_rules.record_verdicts`, one
    projection per record) filled in where missing."""
    from sim.evaluation.success_rules import RULES, record_verdicts

    out = []
    for rec in records:
        names = [f"success_{r}" for r in RULES[1:]]
        names += ["progress_98_censored", "end_progress_fraction"]
        if all(n in rec for n in names):
            out.append(dict(rec))
            continue
        verdicts = record_verdicts(rec, goal_tolerance_m)
        extra = {f"success_{k}": v for k, v in verdicts["flags"].items() if k != "primary"}
        extra["progress_98_censored"] = verdicts["stopped_at_goal"]
        extra["end_progress_fraction"] = verdicts["end_progress_fraction"]
        out.append({**extra, **rec})
    return out


def cell_table(records: Sequence[dict], key: str = "controller") -> dict[tuple, dict]:
    """(row key value, path, terrain) → {"episodes", "crosstrack_mean_m", "success_rate",
    "success_rates": {rule: rate}, "successes": {rule: count}}."""
    from sim.evaluation.success_rules import RULES

    groups: dict[tuple, list[dict]] = {}
    for rec in records:
        groups.setdefault((rec[key], str(rec["path"]), rec["terrain"]), []).append(rec)
    out = {}
    for k, recs in groups.items():
        errs = [r["crosstrack_mean_m"] for r in recs]
        errs = [e for e in errs if e is not None and math.isfinite(e)]
        flags = [rule_flags(r) for r in recs]
        counts = {rule: sum(f[rule] for f in flags) for rule in RULES}
        out[k] = {
            "episodes": len(recs),
            "crosstrack_mean_m": float(np.mean(errs)) if errs else None,
            "success_rate": counts["primary"] / len(recs),
            "success_rates": {rule: n / len(recs) for rule, n in counts.items()},
            "successes": counts,
            "progress_98_censored": sum(bool(r.get("progress_98_censored")) for r in recs),
        }
    return out


def _fmt(cell: dict | None) -> str:
    if cell is None:
        return "–"
    err = "n/a" if cell["crosstrack_mean_m"] is None else f"{cell['crosstrack_mean_m']:.2f} m"
    return f"{err} ({100 * cell['success_rate']:.0f})"


def _fmt_rules(cell: dict | None) -> str:
    from sim.evaluation.success_rules import RULES

    if cell is None:
        return "–"
    text = " / ".join(f"{100 * cell['success_rates'][rule]:.0f}" for rule in RULES)
    censored = cell["progress_98_censored"]
    return text + (f" (c {censored})" if censored else "")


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
        "percentage of episodes that reached the end of the path (primary rule: the base "
        "within 0.3 m of its last waypoint before the time limit, without tipping over or "
        "getting stuck)."
    )
    lines += ["", "**Success under the three rules** (%: primary / within 0.5 m of the end / "
              "progress ≥ 98 % within 0.5 m of the path). (c N): N episodes succeeded under the "
              "primary rule and ended there, at about 96 % of the path's length, before "
              "progress could reach 98 % (the episode stops at the primary goal): their "
              "progress verdict is censored and counted as a success.", ""]  # fmt: skip
    for terrain in terrains:
        lines.append(f"*{TERRAIN_LABELS.get(terrain, terrain)}*")
        lines.append("")
        lines.append("| | " + " | ".join(_path_label(p) for p in paths) + " |")
        lines.append("|---|" + "---|" * len(paths))
        for c in controllers:
            row = [_fmt_rules(cells.get((c, p, terrain))) for p in paths]
            lines.append(f"| {CONTROLLER_LABELS.get(c, c)} | " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines)


def _wilson_pct(successes: int, n: int) -> str:
    from sim.evaluation.intervals import wilson

    rate, low, high = wilson(successes, n)
    return f"{100 * rate:.0f} % [{100 * low:.0f}, {100 * high:.0f}]"


def _interval_cell(recs: Sequence[dict]) -> str:
    from sim.evaluation.intervals import bootstrap_records

    mean, low, high = bootstrap_records(recs, "crosstrack_mean_m")
    err = "n/a" if not math.isfinite(mean) else f"{mean:.2f} [{low:.2f}, {high:.2f}] m"
    return f"{err}, {_wilson_pct(sum(bool(r['success']) for r in recs), len(recs))}"


def _rules_interval_cell(recs: Sequence[dict]) -> str:
    from sim.evaluation.success_rules import RULES

    flags = [rule_flags(r) for r in recs]
    text = "; ".join(_wilson_pct(sum(f[rule] for f in flags), len(recs)) for rule in RULES[1:])
    censored = sum(bool(r.get("progress_98_censored")) for r in recs)
    return text + (f" (c {censored})" if censored else "")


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
                row.append(_interval_cell(recs) if recs else "–")
            lines.append(f"| {CONTROLLER_LABELS.get(c, c)} | " + " | ".join(row) + " |")
        lines.append("")
    lines.append(
        "Mean crosstrack error (m) with its bootstrap 95 % interval (seeded by the set of "
        "records), and the percentage of episodes that reached the end of the path "
        "(primary rule) with its Wilson 95 % interval."
    )
    lines += ["", "**Success under the alternative rules** (Wilson 95 %: within 0.5 m of the "
              "end; progress ≥ 98 % within 0.5 m of the path; (c N): N primary successes that "
              "stopped at the primary goal before 98 % progress: censored, counted as successes)",
              ""]  # fmt: skip
    for terrain in terrains:
        lines += [f"*{TERRAIN_LABELS.get(terrain, terrain)}*", ""]
        lines.append("| | " + " | ".join(_path_label(p) for p in paths) + " |")
        lines.append("|---|" + "---|" * len(paths))
        for c in controllers:
            row = [
                _rules_interval_cell(recs) if (recs := groups.get((c, p, terrain))) else "–"
                for p in paths
            ]
            lines.append(f"| {CONTROLLER_LABELS.get(c, c)} | " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines)


def table1_csv(records: Sequence[dict]) -> str:
    cells = cell_table(records)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["terrain", "controller", "path", "episodes", "crosstrack_mean_m", "success_pct",
                "success_end_0.5m_pct", "success_progress_98_pct"])  # fmt: skip
    for (controller, path, terrain), cell in cells.items():
        err = cell["crosstrack_mean_m"]
        rates = cell["success_rates"]
        w.writerow(
            [
                terrain,
                controller,
                path,
                cell["episodes"],
                "" if err is None else f"{err:.4f}",
                f"{100 * cell['success_rate']:.1f}",
                f"{100 * rates['end_0.5m']:.1f}",
                f"{100 * rates['progress_98']:.1f}",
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


def plot_cells(
    records: Sequence[dict], out_dir: Path, key: str = "controller", manifest: dict | None = None
) -> list[Path]:
    """One PNG per terrain: rows = ``key`` values, columns = paths (Tables III/IV), with
    the episodes' obstacles (regenerated with ``manifest``, the run's settings.json; none
    without it) and the failed episodes marked."""
    from gaitgraph.record_terrain import record_obstacles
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
                recs = [r for r in recs if r["trajectory"]]
                if not recs:
                    continue
                path = SimPath(_path_label(p), np.asarray(recs[0]["path_xy"], dtype=float))
                trajs = [np.asarray(r["trajectory"], dtype=float) for r in recs]
                obstacles = [o for r in recs if (o := record_obstacles(r, manifest)) is not None]
                failed = [not r["success"] for r in recs]
                label = CONTROLLER_LABELS.get(row_value, row_value)
                title = f"{label}, {_path_label(p)} ({len(recs) - sum(failed)}/{len(recs)})"
                panels.append(PathPanel(path, trajs, None, title, False, obstacles, failed))
            if panels:
                grid.append(panels)
        if not grid:
            continue
        out = out_dir / f"paths_{terrain}.png"
        note = "; grey: obstacles (darker = taller)" if manifest and terrain != "flat" else ""
        plot_path_grid(
            grid, out,
            title=f"{TERRAIN_LABELS.get(terrain, terrain)}\nsolid: success, dashed with x at "
                  f"its end: failed (primary rule); (successes/episodes){note}",
        )  # fmt: skip
        written.append(out)
    return written


def _rule_entries(records: Sequence[dict]) -> list[dict]:
    """One entry per (controller, path, terrain) for :func:`sim.evaluation.rule_changes`."""
    from sim.evaluation.intervals import wilson
    from sim.evaluation.success_rules import RULES

    entries = []
    for (controller, path, terrain), cell in cell_table(records).items():
        n = cell["episodes"]
        entries.append(
            {
                "cell": f"{terrain}, {_path_label(path)}",
                "controller": CONTROLLER_LABELS.get(controller, controller),
                "success": {rule: wilson(cell["successes"][rule], n) for rule in RULES},
            }
        )
    return entries


def _benchmark_entries(rows: Sequence[dict]) -> list[dict]:
    from sim.evaluation.success_rules import RULES

    entries = []
    for r in rows:
        path = "pooled" if r["path"] == "all" else _path_label(str(r["path"]))
        success = {"primary": (r["success_rate"], r["success_low"], r["success_high"])}
        for rule in RULES[1:]:
            success[rule] = tuple(r[f"success_{rule}_{k}"] for k in ("rate", "low", "high"))
        entries.append(
            {
                "cell": f"{r['family']} {r['level_m']:.2f} m, {path}",
                "controller": CONTROLLER_LABELS.get(r["controller"], r["controller"]),
                "success": success,
            }
        )
    return entries


def rule_changes_markdown(records: Sequence[dict], benchmark_rows: Sequence[dict] = ()) -> str:
    """``success_rules.md``: the cells where comparing two controllers' success (Wilson 95 %
    intervals apart or overlapping, and which is higher) changes with the rule, for
    Table I's cells and, when given, the benchmark's rows (per path and pooled)."""
    from sim.evaluation.rule_changes import verdict_changes, verdict_changes_markdown
    from sim.evaluation.success_rules import RULE_LABELS, RULES

    labels = {"primary": "0.3 m (primary)", "end_0.5m": "0.5 m", "progress_98": "progress 98 %"}
    won = sum(bool(r["success"]) for r in records)
    censored = sum(bool(r.get("progress_98_censored")) for r in records)
    lines = [
        "# Success rules: where a verdict changes",
        "",
        "Rules: " + "; ".join(f"**{labels[r]}**: {RULE_LABELS[r]}" for r in RULES) + ". "
        "A vs B under each rule: success rates with Wilson 95 % intervals; `>` or `<`: "
        "the intervals do not overlap, `≈`: they overlap. Listed: every cell and pair "
        "of controllers whose verdict is not the same under all three rules.",
        "",
        f"Censored: {censored} of {won} primary successes ended at the primary goal (the "
        "episode stops there, at about 96 % of the path's length) before progress could "
        "reach 98 %; under the progress rule they count as successes (censored), so that "
        "rule separates controllers only through the episodes that did not reach the "
        "primary goal.",
        "",
    ]
    if benchmark_rows:  # its per-path rows are Table I's cells: listed once, with the pooled
        changes = verdict_changes(_benchmark_entries(benchmark_rows), RULES)
        lines += ["## Benchmark rows (per path and pooled)", ""]
    else:
        changes = verdict_changes(_rule_entries(records), RULES)
        lines += ["## Per (controller, path, terrain)", ""]
    lines.append(verdict_changes_markdown(changes, RULES, labels))
    return "\n".join(lines)


def write_report(records: Sequence[dict], out_dir: str | Path, faults: bool = False) -> list[Path]:
    """Write the tables (and path plots) of ``records`` into ``out_dir``; return the files.
    The run's ``out_dir/settings.json``, when there, gives the path plots their obstacles."""
    from gaitgraph.episode_store import read_manifest

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = read_manifest(out)
    tolerance = float((manifest or {}).get("settings", {}).get("episode.goal_tolerance_m", 0.3))
    records = _with_rules(records, tolerance)
    files = []
    if faults:
        (out / "table2.md").write_text(table2_markdown(records))
        files.append(out / "table2.md")
        files += plot_cells(records, out, key="condition", manifest=manifest)
        return files
    (out / "table1.md").write_text(table1_markdown(records))
    (out / "table1.csv").write_text(table1_csv(records))
    (out / "table1_intervals.md").write_text(table1_intervals_markdown(records))
    files += [out / "table1.md", out / "table1.csv", out / "table1_intervals.md"]
    rows: list[dict] = []
    if any("@" in str(r["terrain"]) for r in records):  # benchmark cells (gaitgraph.benchmark)
        from gaitgraph.benchmark_report import write_benchmark
        from sim.world.robot import RobotGeometry

        rows = write_benchmark(records, out, RobotGeometry().total_mass_kg)
        files += [out / n for n in ("benchmark.md", "benchmark.csv", "difficulty.png")]
    else:
        files += plot_cells(records, out, manifest=manifest)
    (out / "success_rules.md").write_text(rule_changes_markdown(records, rows))
    return files + [out / "success_rules.md"]
