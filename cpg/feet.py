"""Oscillator state -> foot targets in the body frame (SPEC §4)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["foot_targets"]


def foot_targets(state: np.ndarray, nominal_feet_xy: np.ndarray, body_height: float) -> np.ndarray:
    """Six foot targets (6, 3) in m in the body frame (x forward, y left, z up).

    ==================  ======  ====================================================
    argument            shape   meaning
    ==================  ======  ====================================================
    ``state``           (6, 2)  oscillator (x, y) per leg, m: x fore-aft, y lift
    ``nominal_feet_xy`` (6, 2)  each leg's nominal foot point in the body frame, m
    ``body_height``     --      h, m (> 0): the ground is at z = -h
    ==================  ======  ====================================================

    Target i is ``(nominal_x + x_i, nominal_y, -h + max(y_i, 0))``: the oscillator's x
    moves the foot along the body's x axis, its y lifts it; in stance (y < 0) the foot
    stays on the ground.
    """
    z = np.asarray(state, dtype=np.float64)
    nominal = np.asarray(nominal_feet_xy, dtype=np.float64)
    if z.shape != (6, 2):
        raise ValueError(f"state must have shape (6, 2), got shape {z.shape}")
    if nominal.shape != (6, 2):
        raise ValueError(f"nominal_feet_xy must have shape (6, 2), got shape {nominal.shape}")
    if not np.all(np.isfinite(z)):
        raise ValueError("state must be finite (the CPG diverged?)")
    if not np.all(np.isfinite(nominal)):
        raise ValueError("nominal_feet_xy must be finite")
    body_height = float(body_height)
    if not math.isfinite(body_height) or body_height <= 0.0:
        raise ValueError(f"body_height must be > 0 m, got {body_height!r}")
    targets = np.empty((6, 3))
    targets[:, 0] = nominal[:, 0] + z[:, 0]
    targets[:, 1] = nominal[:, 1]
    targets[:, 2] = -body_height + np.maximum(z[:, 1], 0.0)
    return targets
