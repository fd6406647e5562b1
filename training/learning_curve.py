"""The learning curve of a reinforcement-learning run (``log.csv`` → PNG), in blocks.

Each update trains on ``episodes_per_update`` episodes of π's **samples**, update u
running the env variants (u · episodes_per_update + k) mod V (:func:`training.rl.episode_seeds`),
so one update's figures swing with the variants it ran (the saw-tooth of a per-update
curve is the schedule, not learning). The curve therefore shows **block means** over
consecutive, non-overlapping blocks of ``block_updates`` updates: by default the
schedule's period, V / gcd(episodes_per_update, V) updates (33 for ``configs/rl.toml``),
over which every variant runs equally often. A last, shorter block is drawn hollow
(its variants are not balanced).

* Return: the mean of the block's per-update mean returns, with a 95 % t interval over
  those updates.
* Success: the share of the block's training episodes (π's samples, not the controller's
  top-k) that ended in success under the env's rule (the base within 0.3 m of the path's
  end before the time limit, without tipping over or getting stuck), with its Wilson
  95 % interval over the block's episodes.

The per-update values are drawn faintly behind the blocks.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["block_means", "plot_learning_curve", "read_log", "schedule_period"]


def schedule_period(episodes_per_update: int, variants: int) -> int:
    """Updates after which every variant has run equally often: V / gcd(E, V)."""
    if episodes_per_update < 1 or variants < 1:
        raise ValueError("episodes_per_update and variants: expected ints >= 1")
    return variants // math.gcd(episodes_per_update, variants)


def read_log(file: str | Path) -> list[dict[str, float]]:
    """The rows of a run's ``log.csv`` (numbers as floats; ``update``, ``episodes`` ints)."""
    rows = []
    with open(file, newline="") as fh:
        for row in csv.DictReader(fh):
            parsed: dict[str, float] = {k: float(v) for k, v in row.items() if v not in ("", None)}
            for key in ("update", "episodes"):
                if key not in parsed:
                    raise ValueError(f"{file}: a row without {key!r}")
                parsed[key] = int(parsed[key])
            rows.append(parsed)
    return rows


def block_means(log: Sequence[Mapping[str, Any]], block_updates: int) -> list[dict[str, Any]]:
    """One dict per block of ``block_updates`` consecutive updates: ``first``, ``last``
    (update numbers), ``complete`` (a full block), ``return_mean``/``_low``/``_high``
    (95 % t interval over the updates), ``successes``, ``episodes`` and
    ``success_rate``/``_low``/``_high`` (Wilson 95 %)."""
    from scipy.stats import t as student_t

    from sim.evaluation.intervals import wilson

    if block_updates < 1:
        raise ValueError(f"block_updates: expected an int >= 1, got {block_updates!r}")
    out = []
    for start in range(0, len(log), block_updates):
        block = log[start : start + block_updates]
        returns = np.array([float(r["mean_return"]) for r in block])
        mean = float(returns.mean())
        if len(returns) > 1:
            half = (
                student_t.ppf(0.975, len(returns) - 1)
                * returns.std(ddof=1)
                / math.sqrt(len(returns))
            )
        else:
            half = math.nan
        episodes = sum(int(r["episodes"]) for r in block)
        successes = sum(round(float(r["success_rate"]) * int(r["episodes"])) for r in block)
        rate, low, high = wilson(successes, episodes)
        out.append(
            {
                "first": int(block[0]["update"]),
                "last": int(block[-1]["update"]),
                "complete": len(block) == block_updates,
                "return_mean": mean,
                "return_low": mean - half,
                "return_high": mean + half,
                "successes": successes,
                "episodes": episodes,
                "success_rate": rate,
                "success_low": low,
                "success_high": high,
            }
        )
    return out


def plot_learning_curve(
    log: Sequence[Mapping[str, Any]], path: str | Path, block_updates: int = 10
) -> Path:
    """Write the curve of ``log`` (the rows of ``log.csv``) to the PNG ``path``: block
    means with their 95 % intervals over the faint per-update values (module docstring)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    fig = Figure(figsize=(9.5, 4.0))
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    x = [r["update"] for r in log]
    ax1.plot(x, [r["mean_return"] for r in log], ".", color="0.7", ms=3, label="per update")
    ax2.plot(x, [r["success_rate"] for r in log], ".", color="0.7", ms=3, label="per update")
    for b in block_means(log, block_updates) if log else []:
        centre = (b["first"] + b["last"]) / 2
        half = (b["last"] - b["first"]) / 2
        face = "tab:blue" if b["complete"] else "white"
        for ax, key, colour in ((ax1, "return", "tab:blue"), (ax2, "success", "tab:green")):
            mean = b[f"{key}_mean"] if key == "return" else b["success_rate"]
            low, high = b[f"{key}_low"], b[f"{key}_high"]
            err = [[mean - low], [high - mean]] if math.isfinite(low) else None
            ax.errorbar(
                [centre], [mean], yerr=err, xerr=[[half], [half]], fmt="o", color=colour,
                mfc=face if key == "return" else (colour if b["complete"] else "white"),
                capsize=3, lw=1.2,
            )  # fmt: skip
    ax1.set_xlabel("update")
    ax1.set_ylabel("mean episode return")
    ax1.set_title(f"return: blocks of {block_updates} updates, 95 % t interval", fontsize=9)
    ax2.set_xlabel("update")
    ax2.set_ylabel("success of π's training samples")
    ax2.set_title(
        f"share of the block's training episodes reaching the end\n(env rule, 0.3 m), "
        f"Wilson 95 %; blocks of {block_updates} updates",
        fontsize=9,
    )
    ax2.set_ylim(-0.05, 1.05)
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    fig.text(
        0.5, 0.01, "hollow: a last, shorter block (its terrain variants not balanced)",
        ha="center", va="bottom", fontsize=8,
    )  # fmt: skip
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=100)
    return path
