"""The benchmark's tables and figure, computed from its ``episodes.jsonl`` records alone.

* ``benchmark.csv`` — one row per (controller, family, level, path), and per (controller,
  family, level) pooled over the paths (``path = "all"``): episodes; success with its
  Wilson 95 % interval under the primary rule and the two alternatives of
  :mod:`sim.evaluation.success_rules` (``success_end_0.5m_*``, ``success_progress_98_*``);
  for crosstrack, cost of transport, time to goal, mean speed and chassis contact the
  mean with a bootstrap 95 % interval, and crosstrack and cost of transport again over
  the successful episodes only (``*_success``); the failure modes (``failures_<mode>``,
  :mod:`sim.evaluation.failure_modes`) with the median and quartiles of where along the
  path the failed episodes ended (``failure_progress_*``, fraction of the path); the
  chosen step height b and body height h over the replans (median, 10th / 90th
  percentile, share of replans with b <= the level); the camera's E error (median and
  90th percentile of |E − E_true| over the cell's replans).
* ``benchmark.md`` — per family (flat ground first): the pooled rows, the per-path rows,
  and the failure modes with b and h against the level.
* ``difficulty.png`` — success, crosstrack and cost of transport against level, one line
  with its interval band per controller (success: Wilson 95 %; means: bootstrap 95 %),
  one column of panels per family; flat ground is level 0 of every family.

A record's terrain is its ``family`` and ``level_m`` when present, else read from its
label (``flat`` or ``<family>@<level>``). Derived metrics missing from a record are
computed by :func:`sim.evaluation.metrics.episode_metrics`. Each bootstrap is seeded by
the set of records its mean is over (:func:`sim.evaluation.intervals.bootstrap_records`),
so the same records give the same interval in every table, every time.
"""

from __future__ import annotations

import csv
import io
import math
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
    missing, its success under each rule (``success_<rule>``, the alternatives of
    :mod:`sim.evaluation.success_rules`), ``progress_98_censored`` and
    ``end_progress_fraction`` (one :func:`~sim.evaluation.success_rules.record_verdicts`)."""
    from sim.evaluation.metrics import episode_metrics
    from sim.evaluation.success_rules import record_verdicts

    derived = episode_metrics(record, mass_kg).as_dict()
    names = [f"success_{rule}" for rule in ALTERNATIVE_RULES]
    if not all(n in record for n in (*names, "progress_98_censored", "end_progress_fraction")):
        verdicts = record_verdicts(record)
        for rule in ALTERNATIVE_RULES:
            derived[f"success_{rule}"] = verdicts["flags"][rule]
        derived["progress_98_censored"] = verdicts["stopped_at_goal"]
        derived["end_progress_fraction"] = verdicts["end_progress_fraction"]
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


#: rules of the alternative success columns (the primary one is ``success_*``)
ALTERNATIVE_RULES = ("end_0.5m", "progress_98")
#: metrics also reported over the successful episodes only (``<metric>_success``)
SUCCESS_ONLY = ("crosstrack_mean_m", "cost_of_transport")


def _row(controller: str, family: str, level: float, path: str, recs: list[dict]) -> dict:
    from sim.evaluation.failure_modes import failure_counts, height_summary
    from sim.evaluation.intervals import bootstrap_records, wilson

    successes = sum(bool(r["success"]) for r in recs)
    row: dict = {
        "controller": controller,
        "family": family,
        "level_m": level,
        "path": path,
        "episodes": len(recs),
    }
    row["success_rate"], row["success_low"], row["success_high"] = wilson(successes, len(recs))
    for rule in ALTERNATIVE_RULES:
        k = sum(bool(r[f"success_{rule}"]) for r in recs)
        rate, low, high = wilson(k, len(recs))
        row[f"success_{rule}_rate"], row[f"success_{rule}_low"] = rate, low
        row[f"success_{rule}_high"] = high
    row["progress_98_censored"] = sum(bool(r["progress_98_censored"]) for r in recs)
    won = [r for r in recs if r["success"]]
    for metric, group, suffix in (
        *((m, recs, "") for m in METRICS),
        *((m, won, "_success") for m in SUCCESS_ONLY),
    ):
        name = metric + suffix
        mean, low, high = bootstrap_records(group, metric)
        row[name], row[f"{name}_low"], row[f"{name}_high"] = mean, low, high
        row[f"{name}_n"] = sum(
            r.get(metric) is not None and math.isfinite(r[metric]) for r in group
        )
    for mode, n in failure_counts(recs).items():
        row[f"failures_{mode}"] = n
    ends = [float(r["end_progress_fraction"]) for r in recs if not r["success"]]
    quartiles = np.quantile(ends, [0.25, 0.5, 0.75]) if ends else [math.nan] * 3
    row["failure_progress_p25"], row["failure_progress_median"] = quartiles[0], quartiles[1]
    row["failure_progress_p75"] = quartiles[2]
    row.update(height_summary(recs, level))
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


def _success(r: dict, rule: str = "primary") -> str:
    prefix = "success" if rule == "primary" else f"success_{rule}"
    rate_key = "success_rate" if rule == "primary" else f"{prefix}_rate"
    return _interval(r[rate_key], r[f"{prefix}_low"], r[f"{prefix}_high"], 0, True)


def _progress(r: dict) -> str:
    censored = r["progress_98_censored"]
    return _success(r, "progress_98") + (f" (c {censored})" if censored else "")


def _mean(r: dict, metric: str, digits: int) -> str:
    return _interval(*(r[k] for k in _keys(metric)), digits)


def _spread(median: float, low: float, high: float, digits: int) -> str:
    if not math.isfinite(median):
        return "–"
    return f"{median:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def _table(head: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(cells) + " |" for cells in body] + [""]


def _pooled_cells(r: dict) -> list[str]:
    e_error = (
        f"{r['E_error_median_m']:.4f} / {r['E_error_p90_m']:.4f}"
        if math.isfinite(r["E_error_median_m"])
        else "–"
    )
    filt = (
        f"{r['filter_pass_rate']:.2f} ({r['replans_dropping_fraction'] * 100:.0f} %)"
        if math.isfinite(r["filter_pass_rate"])
        else "–"
    )
    return [
        _LABELS.get(r["controller"], r["controller"]),
        f"{r['level_m']:.2f}",
        str(r["episodes"]),
        _success(r),
        _success(r, "end_0.5m"),
        _progress(r),
        _mean(r, "crosstrack_mean_m", 3),
        _mean(r, "crosstrack_mean_m_success", 3),
        _mean(r, "cost_of_transport", 2),
        _mean(r, "cost_of_transport_success", 2),
        _mean(r, "time_to_goal_s", 1),
        _mean(r, "mean_speed_mps", 2),
        _mean(r, "chassis_contact_fraction", 3),
        e_error,
        filt,
    ]


def _path_cells(r: dict) -> list[str]:
    return [
        _LABELS.get(r["controller"], r["controller"]),
        f"{r['level_m']:.2f}",
        str(r["path"]),
        str(r["episodes"]),
        _success(r),
        _success(r, "end_0.5m"),
        _progress(r),
        _mean(r, "crosstrack_mean_m", 3),
        _mean(r, "crosstrack_mean_m_success", 3),
        _mean(r, "cost_of_transport", 2),
    ]


def _failure_cells(r: dict) -> list[str]:
    share = r["b_le_level_fraction"]
    return [
        _LABELS.get(r["controller"], r["controller"]),
        f"{r['level_m']:.2f}",
        str(r["episodes"]),
        str(r["episodes"] - round(r["success_rate"] * r["episodes"])),
        str(r["failures_stuck"]),
        str(r["failures_time_limit"]),
        str(r["failures_tipped"]),
        str(r["failures_other"]),
        _spread(
            r["failure_progress_median"], r["failure_progress_p25"], r["failure_progress_p75"], 2
        ),
        _spread(r["b_median_m"], r["b_p10_m"], r["b_p90_m"], 3),
        _spread(r["h_median_m"], r["h_p10_m"], r["h_p90_m"], 3),
        "–" if not math.isfinite(share) else f"{100 * share:.0f} %",
    ]


_POOLED_HEAD = (
    "controller", "level (m)", "episodes", "success", "success, 0.5 m of the end",
    "success, progress ≥ 98 %", "crosstrack (m)", "crosstrack, successes (m)",
    "cost of transport", "cost of transport, successes", "time to goal (s)", "speed (m/s)",
    "chassis contact", "E error (m)", "filter",
)  # fmt: skip
_PATH_HEAD = (
    "controller", "level (m)", "path", "episodes", "success", "success, 0.5 m of the end",
    "success, progress ≥ 98 %", "crosstrack (m)", "crosstrack, successes (m)",
    "cost of transport",
)  # fmt: skip
_FAILURE_HEAD = (
    "controller", "level (m)", "episodes", "failed", "stuck", "time limit", "tipped",
    "other", "failed at progress", "step height b (m)", "body height h (m)", "b ≤ level",
)  # fmt: skip


def benchmark_markdown(rows: Sequence[dict]) -> str:
    """Per family: the pooled rows, the per-path rows, and the failure modes."""
    pooled = [r for r in rows if r["path"] == "all"]
    families = list(dict.fromkeys(r["family"] for r in pooled))
    families.sort(key=lambda f: f != "flat")
    lines = [
        "# Benchmark",
        "",
        "Success: rate with its Wilson 95 % interval, under the primary rule (the base "
        "within 0.3 m of the path's end before the time limit, without tipping over or "
        "getting stuck) and the two alternatives fixed in advance (within 0.5 m of the "
        "end; progress ≥ 98 % of the path's length within 0.5 m of the path), both "
        "recomputed from the trajectories (sim.evaluation.success_rules). (c N): N "
        "episodes succeeded under the primary rule and ended there, at about 96 % of the "
        "path's length, before progress could reach 98 % (the episode stops at the primary "
        "goal): their progress verdict is censored and counted as a success. The other "
        "columns: mean [bootstrap 95 % interval, seeded by the set of records] over the "
        "episodes where the metric is defined (time to goal: successes; cost of transport: "
        "episodes that moved; the *successes* columns: the successful episodes only). "
        "E error: median / 90th percentile of |E − E_true| over the replans (m). "
        "Filter: the share of scored candidates that converged within the horizon, and "
        "in parentheses the share of replans at which the filter dropped at least one "
        "(controllers without a filter: –).",
        "",
        "Failure modes (primary rule): stuck, time limit, tipped over, other (a non-finite "
        "state); *failed at progress*: median [quartiles] of where the failed episodes "
        "ended, as a fraction of the path's length (progress: the running maximum of the "
        "base's projection onto the path while within 0.5 m of it). Step height b and "
        "body height h: median [10th, 90th percentile] over the replans; *b ≤ level*: the "
        "share of replans whose b is at most the level (the maximum obstacle height).",
        "",
    ]
    for family in families:
        fam = [r for r in pooled if r["family"] == family]
        per_path = [r for r in rows if r["family"] == family and r["path"] != "all"]
        lines += [f"## {family}", ""]
        lines += _table(_POOLED_HEAD, [_pooled_cells(r) for r in fam])
        lines += [f"### {family}: per path", ""]
        lines += _table(_PATH_HEAD, [_path_cells(r) for r in per_path])
        lines += [f"### {family}: failure modes, b and h", ""]
        lines += _table(_FAILURE_HEAD, [_failure_cells(r) for r in fam])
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
        ("success_rate", "success, primary rule", 100.0),
        ("crosstrack_mean_m", "mean crosstrack (m)", 1.0),
        ("cost_of_transport", "mean cost of transport", 1.0),
    ]
    fig = Figure(figsize=(4.2 * len(families), 8.8))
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
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.text(
        0.5, 0.012,
        "Bands: success — Wilson 95 % interval; crosstrack and cost of transport — "
        "bootstrap 95 % interval of the mean. Pooled over the paths.",
        ha="center", va="bottom", fontsize=8,
    )  # fmt: skip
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
