"""The stable-state test and the float64 reference integration of T_P (SPEC §4).

Stable state: every leg within ``|1 - H_i| <= eps_h`` of its cycle and every phase error
``|wrap(theta_i - theta_1 - k_i)| <= eps_theta``. :func:`numpy_convergence_times` is the
``numpy`` T_P integrator (both formulations), the reference the compiled ones
(:mod:`cpg.fast`, :mod:`cpg.stepper`) are tested against and fall back to. It sits
below them and below the registry (:mod:`cpg.integrators`), so the imports run one
way: ``convergence -> integrators -> {fast, stepper} -> stability``.
"""

from __future__ import annotations

import numpy as np

from cpg.config import CPGConfig
from cpg.dynamics import OscillatorBatch, diverged_rows, phase_errors, step

__all__ = ["numpy_convergence_times", "stability_steps", "stable_mask"]


def stable_mask(z: np.ndarray, batch: OscillatorBatch, config: CPGConfig) -> np.ndarray:
    """(N,) bool: the stable-state test for states z (N, 6, 2); False for NaN rows."""
    a, b, d = batch.a, batch.b, batch.d
    with np.errstate(all="ignore"):
        h = np.abs(z[..., 0] / a) ** d + np.abs(z[..., 1] / b) ** d
        on_cycle = np.abs(1.0 - h) <= config.eps_h
        locked = np.abs(phase_errors(z, batch)) <= config.eps_theta
    return np.all(on_cycle & locked, axis=1)


def stability_steps(config: CPGConfig) -> tuple[int, int]:
    """(horizon, dwell) in steps: a stable streak starts by the first, lasts the second."""
    return int(round(config.horizon_s / config.dt_s)), int(round(config.dwell_s / config.dt_s))


def numpy_convergence_times(
    z: np.ndarray, batch: OscillatorBatch, formulation: str, config: CPGConfig
) -> np.ndarray:
    """T_P (N,) in s for states z (N, 6, 2) under ``batch``, float64 (``inf``: none).

    ``z`` is advanced in place (the caller passes its own copy).
    """
    horizon_steps, dwell_steps = stability_steps(config)
    n = len(batch)
    t_p = np.full(n, np.inf)
    entry = np.full(n, -1)  # step at which the current stable streak began, -1 = none
    active = np.ones(n, dtype=bool)
    with np.errstate(all="ignore"):
        for s in range(horizon_steps + dwell_steps + 1):
            idx = np.flatnonzero(active)
            sub = _rows(batch, idx)
            z_active = z[idx]
            dead = diverged_rows(z_active, sub)
            stable = stable_mask(z_active, sub, config) & ~dead
            starts = stable & (entry[idx] < 0)
            entry[idx[starts]] = s
            entry[idx[~stable]] = -1
            confirmed = stable & (s - entry[idx] >= dwell_steps)
            t_p[idx[confirmed]] = entry[idx[confirmed]] * config.dt_s
            finished = dead | confirmed | (~stable & (s >= horizon_steps))
            active[idx[finished]] = False
            if not active.any():
                break
            keep = ~finished
            z[idx[keep]] = step(z_active[keep], _rows(sub, keep), formulation, config, config.dt_s)
    return t_p


def _rows(batch: OscillatorBatch, mask: np.ndarray) -> OscillatorBatch:
    """The candidates of ``batch`` selected by a boolean mask or index array."""
    return OscillatorBatch(
        a=batch.a[mask], b=batch.b[mask], d=batch.d[mask], k=batch.k[mask], omega=batch.omega[mask]
    )
