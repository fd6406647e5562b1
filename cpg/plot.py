"""The paper's Fig. 2 (ellipse vs rectangle from several initial states) and Fig. 3
(convergence from random states) in one figure, for either formulation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cpg.config import CPGConfig, check_formulation
from cpg.dynamics import OscillatorBatch, integrate, wrap_angle
from cpg.geometry import point_at_phase, superellipse, uniform_phase
from cpg.params import GAIT_OFFSETS, GaitParams

__all__ = ["cpg_figure_data", "plot_cpg"]

#: Fig. 3's oscillators: a = 1, b = 2 (the paper's caption; units arbitrary).
FIG3_A, FIG3_B = 1.0, 2.0


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)  # only here, never on import
    import matplotlib.pyplot as plt

    return plt


def cpg_figure_data(
    formulation: str = "proposed",
    gait: str = "tripod",
    *,
    seed: int = 0,
    runs: int = 40,
    duration_s: float = 10.0,
    transient_s: float = 6.0,
    config: CPGConfig = CPGConfig(),  # noqa: B008 - frozen dataclass, immutable default
) -> dict:
    """Trajectories behind the figure (no drawing): Fig. 2 and Fig. 3 runs.

    Returns ``fig2`` {d: (steps+1, states, 2)} (leg 1 from several initial states, a = b = 1),
    ``fig3`` (steps+1, runs, 6, 2) from ``runs`` seeded random states with a = 1, b = 2,
    ``deviation`` (steps+1, runs) = max over legs of |1 - H|, ``phase_error`` likewise in
    rad, ``time`` (steps+1,) in s, ``max_deviation_after_transient`` (float) and
    ``runs_off_curve`` (int, runs with max |1 - H| > eps_h after the transient).
    """
    check_formulation(formulation)
    if gait not in GAIT_OFFSETS:
        raise ValueError(f"gait must be one of {sorted(GAIT_OFFSETS)}, got {gait!r}")
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs!r}")
    rng = np.random.default_rng(seed)
    fig2 = {}
    # Fig. 2: one oscillator's orbit from initial states inside and outside its curve
    starts = np.concatenate(
        [
            point_at_phase(np.linspace(0.0, 2 * math.pi, 4, endpoint=False) + 0.3, 1, 1, 2, 0.15),
            point_at_phase(np.linspace(0.0, 2 * math.pi, 4, endpoint=False) + 1.0, 1, 1, 2, 1.7),
        ]
    )
    for d in (8.0, 2.0):
        p = GaitParams.for_gait(gait, d=d, a1=1.0, a2=1.0, b=1.0)
        z0 = np.repeat(starts[:, None, :], 6, axis=1)  # every leg starts at the same point
        _, hist = integrate(z0, [p] * len(starts), 3.0, formulation, config, record=True)
        fig2[d] = hist[:, :, 0, :]
    p3 = GaitParams.for_gait(gait, d=2.0, a1=FIG3_A, a2=FIG3_A, b=FIG3_B)
    z0 = rng.uniform(-1.5, 1.5, size=(runs, 6, 2)) * np.array([FIG3_A, FIG3_B])
    _, hist = integrate(z0, [p3] * runs, duration_s, formulation, config, record=True)
    batch = OscillatorBatch.from_params([p3] * runs, config)
    h = superellipse(hist, batch.a, batch.b, batch.d)
    deviation = np.abs(1.0 - h).max(axis=2)
    theta = uniform_phase(hist, batch.a, batch.b, batch.d)  # (steps+1, runs, 6); d = 2: Eq. 2
    errors = np.abs(wrap_angle(theta - theta[..., :1] - batch.k)).max(axis=2)
    time = np.arange(hist.shape[0]) * (duration_s / (hist.shape[0] - 1))
    after = time >= transient_s
    return {
        "fig2": fig2,
        "fig3": hist,
        "params": p3,
        "deviation": deviation,
        "phase_error": errors,
        "time": time,
        "transient_s": transient_s,
        "max_deviation_after_transient": float(deviation[after].max()),
        "runs_off_curve": int((deviation[after].max(axis=0) > config.eps_h).sum()),
    }


def plot_cpg(
    out_file: str | Path,
    formulation: str = "proposed",
    gait: str = "tripod",
    *,
    seed: int = 0,
    config: CPGConfig = CPGConfig(),  # noqa: B008 - frozen dataclass, immutable default
) -> dict:
    """Draw Fig. 2 (top) and Fig. 3 (bottom) for one formulation and gait into a PNG.

    Returns the summary ``{"out", "formulation", "gait", "max_deviation_after_transient",
    "runs_off_curve"}`` (runs whose max |1 - H| after the transient exceeds eps_h).
    """
    out = Path(out_file)
    if out.suffix.lower() != ".png":
        raise ValueError(f"out must be a .png file, got {str(out)!r}")
    if not out.parent.exists():
        raise FileNotFoundError(f"output folder does not exist: {str(out.parent)!r}")
    data = cpg_figure_data(formulation, gait, seed=seed, config=config)
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 9.5))
    psi = np.linspace(0.0, 2 * math.pi, 400)
    for ax, d, title in (
        (axes[0, 0], 8.0, "rectangle, d = 8"),
        (axes[0, 1], 2.0, "ellipse, d = 2"),
    ):
        curve = point_at_phase(psi, 1.0, 1.0, d)
        ax.plot(curve[:, 0], curve[:, 1], "k--", lw=1.5, label="H = 1")
        traj = data["fig2"][d]
        for j in range(traj.shape[1]):
            ax.plot(traj[:, j, 0], traj[:, j, 1], lw=1.0)
            ax.plot(traj[0, j, 0], traj[0, j, 1], "o", ms=4, color="k")
        ax.set_title(f"Fig. 2: {title} (a = b = 1), several initial states")
        ax.set_aspect("equal")
        ax.set_xlabel("x (fore-aft)")
        ax.set_ylabel("y (lift)")
        ax.legend(loc="upper right", fontsize=8)
    hist, time = data["fig3"], data["time"]
    after = time >= data["transient_s"]
    ax = axes[1, 0]
    curve = point_at_phase(psi, FIG3_A, FIG3_B, 2.0)
    tail = hist[after]  # (steps, runs, 6, 2): one line per run and leg
    ax.plot(tail[..., 0].reshape(len(tail), -1), tail[..., 1].reshape(len(tail), -1), lw=0.8)
    ax.plot(curve[:, 0], curve[:, 1], "k--", lw=1.5, label="specified, a = 1, b = 2")
    ax.set_aspect("equal")
    ax.set_title(
        f"Fig. 3 ({formulation}, {gait}): orbits after {data['transient_s']:g} s; "
        f"{data['runs_off_curve']} of {hist.shape[1]} runs off the curve"
    )
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[1, 1]
    every = slice(None, None, 4)  # 60 Hz is plenty for the eye
    ax.semilogy(time[every], np.maximum(data["deviation"][every], 1e-7), lw=1.0, color="C0")
    ax.semilogy(time[every], np.maximum(data["phase_error"][every], 1e-7), lw=1.0, color="C3")
    ax.axhline(config.eps_h, color="C0", ls=":", label=f"eps_H = {config.eps_h:g}")
    ax.axhline(config.eps_theta, color="C3", ls=":", label=f"eps_theta = {config.eps_theta:g} rad")
    ax.plot([], [], color="C0", label="max_i |1 - H_i|")
    ax.plot([], [], color="C3", label="max_i |phase error| (rad)")
    ax.set_xlabel("t (s)")
    ax.set_title(f"Fig. 3: convergence from {hist.shape[1]} random states (seed {seed})")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return {
        "out": str(out),
        "formulation": formulation,
        "gait": gait,
        "max_deviation_after_transient": data["max_deviation_after_transient"],
        "runs_off_curve": data["runs_off_curve"],
    }
