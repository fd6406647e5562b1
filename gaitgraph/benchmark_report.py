"""The benchmark's tables and figure, computed from its ``episodes.jsonl`` records alone.

* ``benchmark.csv`` — one row per (controller, family, level, path), and per (controller,
  family, level) pooled over the paths (``path = "all"``): episodes, success with its
  Wilson 95 % interval, and for crosstrack, cost of transport, time to goal, mean speed
  and chassis contact the mean with a seeded bootstrap 95 % interval; the camera's E
  error (median and 90th percentile of |E − E_true| over the cell's replans).
* ``benchmark.md`` — the pooled rows, one table per family (flat ground first).
* ``difficulty.png`` — success, crosstrack and cost of transport against level, one line
  with its interval band per controller, one column of panels per family; flat ground
  is level 0 of every family.

A record's terrain is its ``family`` and ``level_m`` when present, else read from its
label (``flat`` or ``<family>@<level>``). Derived metrics missing from a record are
computed by :func:`sim.evaluation.metrics.episode_metrics`. Bootstrap seeds are a fixed function of
the cell (CRC-32 of its key), so a report is the same every time it is rebuilt.
"""

from __future__ import annotations

import csv
import io
import math
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "METRICS",
    "add_metrics",
    "benchmark_csv",
    "benchmark_markdown",
    "benchmark_rows",
    "plot_difficulty",
    "terrain_of",
    "write_benchmark",
]

#: mean metrics with bootstrap intervals: record key -> (table heading, unit)
METRICS = {
    "crosstrack_mean_m": ("crosstrack", "m"),
    "cost_of_transport": ("cost of transport", ""),
    "time_to_goal_s": ("time to goal", "s"),
    "mean_speed_mps": ("speed", "m/s"),
    "chassis_contact_fraction": ("chassis contact", ""),
}
_LABELS = {"baseline": "Baseline", "kent2021": "Kent et al. [7]", "proposed": "Proposed"}
_COLOURS = {"baseline": "C0", "kent2021": "C1", "proposed": "C2"}  # the same in every figure


def terrain_of(record: dict) -> tuple[str, float]:
    """(family, level m) of a record."""
    if "family" in record and "level_m" in record:
        return str(record["family"]), float(record["level_m"])
    label = str(record["terrain"])
    if label == "flat":
        return "flat", 0.0
    family, sep, level = label.rpartition("@")
    try:
        return (family, float(level)) if sep else (label, math.nan)
    except ValueError:
        return label, math.nan


def add_metrics(record: dict, mass_kg: float) -> dict:
    """The record with the derived metrics of :mod:`sim.evaluation.metrics` filled in where
    missing."""
    from sim.evaluation.metrics import episode_metrics

    derived = episode_metrics(record, mass_kg).as_dict()
    return {**derived, **{k: v for k, v in record.items() if v is not None or k not in derived}}


def _e_errors(records: Sequence[dict]) -> np.ndarray:
    errors = [
        abs(float(r["E"]) - float(r["E_true"]))
        for rec in records
        for r in rec.get("replans", [])
        if r.get("E") is not None and r.get("E_true") is not None
    ]
    return np.asarray(errors, dtype=float)


def _filter_counts(records: Sequence[dict]) -> tuple[int, int, int, int]:
    """(candidates scored, candidates that passed, replans that dropped at least one,
    replans that scored any) over the replans of ``records``."""
    scored = passed = dropping = filtered = 0
    for rec in records:
        for r in rec.get("replans", []):
            n, s = int(r.get("candidates") or 0), int(r.get("survivors") or 0)
            if n:
                scored, passed, filtered = scored + n, passed + s, filtered + 1
                dropping += s < n
    return scored, passed, dropping, filtered


def _row(controller: str, family: str, level: float, path: str, recs: list[dict]) -> dict:
    from sim.evaluation.intervals import bootstrap_mean, wilson

    key = f"{controller}|{family}|{level:.4f}|{path}"
    seed = zlib.crc32(key.encode())
    successes = sum(bool(r["success"]) for r in recs)
    row: dict = {
        "controller": controller,
        "family": family,
        "level_m": level,
        "path": path,
        "episodes": len(recs),
    }
    row["success_rate"], row["success_low"], row["success_high"] = wilson(successes, len(recs))
    for metric in METRICS:
        values = [r.get(metric) for r in recs]
        mean, low, high = bootstrap_mean(values, seed=seed)
        row[metric], row[f"{metric}_low"], row[f"{metric}_high"] = mean, low, high
        row[f"{metric}_n"] = sum(v is not None and math.isfinite(v) for v in values)
    scored, passed, dropping, filtered = _filter_counts(recs)
    # Controllers without a filter (baseline, kent2021) score no candidates: no figure.
    row["filter_pass_rate"] = passed / scored if scored else math.nan
    row["replans_dropping_fraction"] = dropping / filtered if filtered else math.nan
    errors = _e_errors(recs)
    row["replans_with_E_true"] = len(errors)
    row["E_error_median_m"] = float(np.median(errors)) if len(errors) else math.nan
    row["E_error_p90_m"] = float(np.quantile(errors, 0.9)) if len(errors) else math.nan
    return row


def benchmark_rows(records: Sequence[dict]) -> list[dict]:
    """Per-path and pooled rows (see the module docstring), ordered by controller (first
    seen), family (flat first), level, then path ("all" last)."""
    groups: dict[tuple, list[dict]] = {}
    order: list[str] = []
    for rec in records:
        family, level = terrain_of(rec)
        controller = str(rec["controller"])
        if controller not in order:
            order.append(controller)
        for path in (str(rec["path"]), "all"):
            groups.setdefault((controller, family, level, path), []).append(rec)

    def sort_key(item):
        (controller, family, level, path), _ = item
        return (order.index(controller), family != "flat", family, level, path == "all", path)

    return [_row(*key, recs) for key, recs in sorted(groups.items(), key=sort_key)]


def benchmark_csv(rows: Sequence[dict]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]) if rows else ["controller"])
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_value(v) for k, v in row.items()})
    return buffer.getvalue()


def _csv_value(value):
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.6g}"
    return value


def _interval(mean: float, low: float, high: float, digits: int, percent: bool = False) -> str:
    if not math.isfinite(mean):
        return "–"
    scale = 100.0 if percent else 1.0
    unit = " %" if percent else ""
    return f"{mean * scale:.{digits}f}{unit} [{low * scale:.{digits}f}, {high * scale:.{digits}f}]"


def benchmark_markdown(rows: Sequence[dict]) -> str:
    """The pooled rows as one Markdown table per family."""
    pooled = [r for r in rows if r["path"] == "all"]
    families = []
    for r in pooled:
        if r["family"] not in families:
            families.append(r["family"])
    families.sort(key=lambda f: f != "flat")
    lines = [
        "# Benchmark",
        "",
        "Pooled over the paths. Success: rate with its Wilson 95 % interval; the other "
        "columns: mean [seeded bootstrap 95 % interval] over the episodes where the metric "
        "is defined (time to goal: successes; cost of transport: episodes that moved). "
        "E error: median / 90th percentile of |E − E_true| over the replans (m). "
        "Filter: the share of scored candidates that converged within the horizon, and "
        "in parentheses the share of replans at which the filter dropped at least one "
        "(controllers without a filter: –).",
        "",
    ]
    for family in families:
        lines += [f"## {family}", ""]
        lines.append(
            "| controller | level (m) | episodes | success | crosstrack (m) "
            "| cost of transport | time to goal (s) | speed (m/s) | chassis contact "
            "| E error (m) | filter |"
        )
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in [r for r in pooled if r["family"] == family]:
            e_error = (
                f"{r['E_error_median_m']:.4f} / {r['E_error_p90_m']:.4f}"
                if math.isfinite(r["E_error_median_m"])
                else "–"
            )
            cells = [
                _LABELS.get(r["controller"], r["controller"]),
                f"{r['level_m']:.2f}",
                str(r["episodes"]),
                _interval(r["success_rate"], r["success_low"], r["success_high"], 0, True),
                _interval(*(r[k] for k in _keys("crosstrack_mean_m")), 3),
                _interval(*(r[k] for k in _keys("cost_of_transport")), 2),
                _interval(*(r[k] for k in _keys("time_to_goal_s")), 1),
                _interval(*(r[k] for k in _keys("mean_speed_mps")), 2),
                _interval(*(r[k] for k in _keys("chassis_contact_fraction")), 3),
                e_error,
                (
                    f"{r['filter_pass_rate']:.2f} ({r['replans_dropping_fraction'] * 100:.0f} %)"
                    if math.isfinite(r["filter_pass_rate"])
                    else "–"
                ),
            ]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _keys(metric: str) -> tuple[str, str, str]:
    return metric, f"{metric}_low", f"{metric}_high"


def plot_difficulty(rows: Sequence[dict], out_file: str | Path) -> None:
    """Success, crosstrack and cost of transport against level: a line and interval band
    per controller, a column of panels per family (flat ground at level 0 of each)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pooled = [r for r in rows if r["path"] == "all"]
    families = [f for f in dict.fromkeys(r["family"] for r in pooled) if f != "flat"] or ["flat"]
    controllers = list(dict.fromkeys(r["controller"] for r in pooled))
    panels = [
        ("success_rate", "success", 100.0),
        ("crosstrack_mean_m", "crosstrack (m)", 1.0),
        ("cost_of_transport", "cost of transport", 1.0),
    ]
    fig = Figure(figsize=(4.2 * len(families), 8.4))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(panels), len(families), squeeze=False, sharex="col")
    for col, family in enumerate(families):
        for controller in controllers:
            cell = [
                r
                for r in pooled
                if r["controller"] == controller and r["family"] in (family, "flat")
            ]
            cell.sort(key=lambda r: r["level_m"])
            x = np.array([r["level_m"] for r in cell])
            for row, (metric, label, scale) in enumerate(panels):
                low_key = "success_low" if metric == "success_rate" else f"{metric}_low"
                high_key = "success_high" if metric == "success_rate" else f"{metric}_high"
                y = np.array([r[metric] for r in cell], dtype=float) * scale
                lo = np.array([r[low_key] for r in cell], dtype=float) * scale
                hi = np.array([r[high_key] for r in cell], dtype=float) * scale
                ax = axes[row, col]
                colour = _COLOURS.get(controller, f"C{3 + controllers.index(controller)}")
                name = _LABELS.get(controller, controller)
                (line,) = ax.plot(x, y, marker="o", color=colour, label=name)
                ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
                ax.set_ylabel(label + (" (%)" if metric == "success_rate" else ""))
                ax.grid(True, alpha=0.3)
        for row, (metric, _, _) in enumerate(panels):
            if not any(math.isfinite(r[metric]) for r in pooled if r["family"] in (family, "flat")):
                axes[row, col].text(
                    0.5, 0.5, "not recorded", ha="center", va="center",
                    transform=axes[row, col].transAxes, color="0.4",
                )  # fmt: skip
        axes[0, col].set_title(family)
        axes[-1, col].set_xlabel("level: maximum obstacle height (m)")
        axes[0, col].set_ylim(-5, 105)
    axes[0, 0].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(str(out_file), dpi=110)


def write_benchmark(records: Sequence[dict], out_dir: str | Path, mass_kg: float) -> list[dict]:
    """Write benchmark.csv, benchmark.md and difficulty.png into ``out_dir``; returns the rows."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = benchmark_rows([add_metrics(r, mass_kg) for r in records])
    (out / "benchmark.csv").write_text(benchmark_csv(rows))
    (out / "benchmark.md").write_text(benchmark_markdown(rows))
    if rows:
        plot_difficulty(rows, out / "difficulty.png")
    return rows
