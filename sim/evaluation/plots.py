"""Desired path vs executed trajectories (the paper's Tables III/IV, Fig. 8).

Figures are drawn on a bare ``matplotlib.figure.Figure`` and written with the Agg
canvas, so nothing here imports ``pyplot`` or switches the process-wide backend; the
file type follows the extension (``.png``, ``.pdf``, ``.svg``).

Trajectories are arrays (T, 4) of rows ``[t, x, y, yaw]`` (the episode record), (T, 3)
``[t, x, y]``, or (T, 2) ``[x, y]``; positions in m.

Obstacles (optional) are arrays (M, 6) of rows ``[cx, cy, size_x, size_y, height, yaw]``
(:mod:`sim.world.terrain`), drawn as grey footprints, darker for taller (one shade scale
per panel, up to its tallest box); several episodes' terrains on one panel are drawn
over each other, each fainter. Failed episodes (``failed``) are drawn dashed with an x
where they ended.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.world.paths import Path

__all__ = ["PathPanel", "draw_paths", "plot_path_grid", "plot_paths"]

_SUCCESS_RADIUS_M = 0.3


def _xy_of(trajectory: np.ndarray, index: int) -> np.ndarray:
    traj = np.asarray(trajectory, dtype=float)
    if traj.ndim != 2 or traj.shape[1] not in (2, 3, 4) or traj.shape[0] < 1:
        raise ValueError(
            f"trajectories[{index}]: expected shape (T, 4) [t, x, y, yaw], (T, 3) or (T, 2) "
            f"[x, y], got {traj.shape}"
        )
    return traj[:, :2] if traj.shape[1] == 2 else traj[:, 1:3]


@dataclass(frozen=True)
class PathPanel:
    """One panel: a desired path, the executed trajectories and their legend labels."""

    path: Path
    trajectories: Sequence[np.ndarray] = ()
    labels: Sequence[str] | None = None
    title: str | None = None
    legend: bool = True
    obstacles: Sequence[np.ndarray] = ()
    failed: Sequence[bool] | None = None


def _box_corners(rows: np.ndarray) -> np.ndarray:
    """(M, 4, 2) footprint corners of obstacle rows (M, 6)."""
    c, s = np.cos(rows[:, 5]), np.sin(rows[:, 5])
    half = rows[:, 2:4] / 2
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    local = signs[None] * half[:, None, :]  # (M, 4, 2) in the box frame
    x = local[..., 0] * c[:, None] - local[..., 1] * s[:, None]
    y = local[..., 0] * s[:, None] + local[..., 1] * c[:, None]
    return np.stack([x, y], axis=-1) + rows[:, None, :2]


def _draw_obstacles(ax, obstacles: Sequence[np.ndarray]) -> None:
    from matplotlib.collections import PolyCollection

    sets = [np.asarray(o, dtype=float).reshape(-1, 6) for o in obstacles if o is not None]
    sets = [o for o in sets if len(o)]
    if not sets:
        return
    top = max(float(o[:, 4].max()) for o in sets)
    alpha = max(0.08, 0.7 / len(sets))
    for rows in sets:
        shade = 0.75 - 0.55 * rows[:, 4] / top if top > 0 else np.full(len(rows), 0.5)
        colours = [(g, g, g, alpha) for g in shade]
        ax.add_collection(
            PolyCollection(_box_corners(rows), facecolors=colours, edgecolors="none", zorder=1)
        )


def draw_paths(
    ax,
    path: Path,
    trajectories: Sequence[np.ndarray] = (),
    labels: Sequence[str] | None = None,
    title: str | None = None,
    legend: bool = True,
    obstacles: Sequence[np.ndarray] = (),
    failed: Sequence[bool] | None = None,
) -> None:
    """Draw ``obstacles`` (footprints, see the module docstring), ``path`` (dashed), its
    end's 0.3 m success circle and ``trajectories`` on ``ax``; trajectory i is dashed with
    an x at its end when ``failed[i]``."""
    if labels is not None and len(labels) != len(trajectories):
        raise ValueError(
            f"labels: expected {len(trajectories)} labels (one per trajectory), got {len(labels)}"
        )
    if failed is not None and len(failed) != len(trajectories):
        raise ValueError(
            f"failed: expected {len(trajectories)} flags (one per trajectory), got {len(failed)}"
        )
    xys = [_xy_of(t, i) for i, t in enumerate(trajectories)]
    _draw_obstacles(ax, obstacles)
    ax.plot(path.xy[:, 0], path.xy[:, 1], "k--", lw=1.5, label="desired", zorder=3)
    ax.plot(*path.xy[0], "ko", ms=5, zorder=4)
    end_circle = np.linspace(0.0, 2.0 * np.pi, 90)
    ax.plot(
        path.end[0] + _SUCCESS_RADIUS_M * np.cos(end_circle),
        path.end[1] + _SUCCESS_RADIUS_M * np.sin(end_circle),
        color="0.5",
        lw=0.8,
        zorder=2,
    )
    marked = False
    for i, xy in enumerate(xys):
        label = labels[i] if labels is not None else ("executed" if i == 0 else None)
        fail = bool(failed[i]) if failed is not None else False
        colour = f"C{i % 10}"
        ax.plot(xy[:, 0], xy[:, 1], "--" if fail else "-", lw=1.0, alpha=0.85, label=label,
                color=colour)  # fmt: skip
        if fail:
            ax.plot(*xy[-1], "x", color=colour, ms=7, mew=1.8, zorder=5,
                    label=None if marked or labels is not None else "failed: end")  # fmt: skip
            marked = True
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3, alpha=0.5)
    if title:
        ax.set_title(title)
    if legend:
        ax.legend(loc="best", fontsize="small", frameon=False)


def _save(fig, out_file: str | os.PathLike) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    name = os.fspath(out_file)
    directory = os.path.dirname(name)
    if directory and not os.path.isdir(directory):
        raise FileNotFoundError(f"out_file: directory {directory!r} does not exist")
    FigureCanvasAgg(fig)
    fig.savefig(name, dpi=120)


def plot_paths(
    path: Path,
    trajectories: Sequence[np.ndarray],
    out_file: str | os.PathLike,
    title: str | None = None,
    labels: Sequence[str] | None = None,
    obstacles: Sequence[np.ndarray] = (),
    failed: Sequence[bool] | None = None,
) -> None:
    """Write one figure of ``path`` against the executed ``trajectories`` (and the
    ``obstacles``, the ``failed`` marks: :func:`draw_paths`) to ``out_file``."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 4.5), layout="constrained")
    draw_paths(fig.add_subplot(), path, trajectories, labels, title, True, obstacles, failed)
    _save(fig, out_file)


def plot_path_grid(
    panels: Sequence[Sequence[PathPanel]],
    out_file: str | os.PathLike,
    title: str | None = None,
    panel_size_in: tuple[float, float] = (3.6, 3.2),
) -> None:
    """Write a grid of panels (rows x columns, e.g. controllers x paths) to ``out_file``."""
    from matplotlib.figure import Figure

    rows = len(panels)
    cols = max((len(row) for row in panels), default=0)
    if rows == 0 or cols == 0:
        raise ValueError("panels: expected at least one row with at least one panel")
    fig = Figure(figsize=(panel_size_in[0] * cols, panel_size_in[1] * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for r, row in enumerate(panels):
        for c in range(cols):
            ax = axes[r][c]
            if c >= len(row):
                ax.set_axis_off()
                continue
            panel = row[c]
            draw_paths(ax, panel.path, panel.trajectories, panel.labels, panel.title,
                       panel.legend, panel.obstacles, panel.failed)  # fmt: skip
    if title:
        fig.suptitle(title)
    _save(fig, out_file)
