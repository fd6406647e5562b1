"""The ablation's forest plot (``forest.png``), from the rows of
:func:`gaitgraph.ablation_report.comparison_rows`.

One panel per metric — Δ success (percentage points), Δ crosstrack (m), Δ cost of
transport — a row per comparison (effect: variant − reference, in config order), a
marker per terrain cell (pooled over the paths) with its 95 % interval, filled where the
Holm-adjusted p < 0.05 and hollow otherwise, and a vertical line at 0 (no effect). Drawn
on a bare ``matplotlib.figure.Figure`` with the Agg canvas (no pyplot, no backend switch).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

__all__ = ["plot_forest"]

_PANELS = (
    ("success", "Δ success (pp)", 100.0),
    ("crosstrack", "Δ crosstrack (m)", 1.0),
    ("cot", "Δ cost of transport", 1.0),
)


def _ordered(values) -> list:
    return list(dict.fromkeys(values))


def _draw_panel(ax, pooled, names, terrains, short: str, scale: float) -> None:
    ax.axvline(0.0, color="0.3", linewidth=0.8)
    step = 0.7 / max(1, len(terrains))
    for r in pooled:
        est = r[f"{short}_diff"] * scale
        if not math.isfinite(est):
            continue
        j = terrains.index(r["terrain"])
        y = names.index((r["family"], r["effect"], r["variant"], r["reference"]))
        y += (j - (len(terrains) - 1) / 2) * step  # the cells of one row side by side
        low, high = r[f"{short}_diff_low"] * scale, r[f"{short}_diff_high"] * scale
        colour = f"C{j % 10}"
        ax.errorbar(est, y, xerr=[[est - low], [high - est]], fmt="o", color=colour,
                    mfc=colour if r[f"{short}_significant"] else "white", markersize=5,
                    capsize=2, linewidth=1)  # fmt: skip
    for i in range(1, len(names)):
        if names[i][0] != names[i - 1][0]:  # a new comparison family
            ax.axhline(i - 0.5, color="0.6", linewidth=0.6, linestyle="--")
    ax.grid(True, axis="x", alpha=0.3)


def plot_forest(rows: Sequence[dict], out_file: str | Path) -> None:
    """The forest plot of the pooled rows (module docstring) into ``out_file``; the file
    type follows the extension."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    pooled = [r for r in rows if r["path"] == "all"]
    names = _ordered((r["family"], r["effect"], r["variant"], r["reference"]) for r in pooled)
    terrains = _ordered(r["terrain"] for r in pooled)
    fig = Figure(figsize=(13.0, 2.2 + 0.35 * len(names) * max(2, len(terrains)) ** 0.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(_PANELS), sharey=True, squeeze=False)[0]
    for ax, (short, label, scale) in zip(axes, _PANELS, strict=True):
        _draw_panel(ax, pooled, names, terrains, short, scale)
        ax.set_xlabel(label)
    ticks = [f"{f}: {e}\n({v} − {a})" for f, e, v, a in names]
    axes[0].set_yticks(range(len(names)), ticks, fontsize=8)
    axes[0].set_ylim(len(names) - 0.5, -0.5)
    handles = [Line2D([], [], marker="o", linestyle="none", color=f"C{j % 10}", label=t)
               for j, t in enumerate(terrains)]  # fmt: skip
    handles.append(Line2D([], [], marker="o", linestyle="none", color="0.3", mfc="white",
                          label="hollow: adj. p ≥ 0.05"))  # fmt: skip
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 7), fontsize=8)
    fig.suptitle("Effect of each comparison (variant − reference), 95 % intervals", fontsize=10)
    fig.tight_layout(rect=(0, 0.45 / fig.get_figheight(), 1, 1))  # room for the legend
    fig.savefig(str(out_file), dpi=110)
