"""Figures of the training pipeline: the Eq. 7 field (Fig. 7) and GA convergence curves."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from training.field import unit_field

__all__ = ["plot_field", "plot_convergence"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_field(curvature: float, out_file: str | Path, extent_m: float | None = None) -> Path:
    """Draw the normalised Eq. 7 field for ``curvature`` (1/m) with its circle, like Fig. 7.

    The axes are the field frame of :mod:`training.field` (the robot starts at the origin
    heading along −x). ``extent_m`` is the half-width of the square drawn (default: the
    circle's diameter, at least 3 m).
    """
    plt = _pyplot()
    c = float(curvature)
    radius = 1.0 / c if c > 0 else np.inf
    half = extent_m if extent_m is not None else max(3.0, 2.2 * radius if c > 0 else 3.0)
    cy = radius if c > 0 else 0.0
    xs = np.linspace(-half, half, 25)
    ys = np.linspace(cy - half, cy + half, 25)
    gx, gy = np.meshgrid(xs, ys)
    f = unit_field(gx, gy, c)
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.quiver(gx, gy, f[..., 0], f[..., 1], angles="xy", color="0.35", width=0.003)
    if c > 0:
        t = np.linspace(0, 2 * np.pi, 200)
        ax.plot(radius * np.cos(t), cy + radius * np.sin(t), "C3", lw=2, label="Φ = 1")
    else:
        ax.axhline(0.0, color="C3", lw=2, label="Φ = 1 (c = 0)")
    ax.plot([0], [0], "ko", label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, field frame)")
    ax.set_ylabel("y (m, field frame)")
    ax.set_title(f"Eq. 7 field, c = {c:g} 1/m")
    ax.legend(loc="upper right")
    out = Path(out_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_convergence(
    curves: Mapping[str, Sequence[float]], out_file: str | Path, title: str = ""
) -> Path:
    """Best fitness per generation, one line per GA run (label → values per generation)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5))
    for label, values in curves.items():
        ax.plot(np.arange(len(values)), values, lw=1, label=label)
    ax.set_xlabel("generation")
    ax.set_ylabel("best fitness (m)")
    ax.set_title(title or "GA convergence")
    if 0 < len(curves) <= 12:
        ax.legend(fontsize=7)
    out = Path(out_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out
