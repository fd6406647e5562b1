"""The Eq. 7 vector field that scores a rollout's path for a desired curvature.

Eq. 7 of the paper, for desired curvature ``c`` (1/m):

=====================  ==========================================================
Φ(x, y)                c²x² + (cy − 1)²            (Φ = 1 is the desired circle)
W(x, y)                (1 − Φ) ∇Φ
F(x, y)                ⟨∂Φ/∂y + W_x / 2c,  −∂Φ/∂x + W_y / 2c⟩
=====================  ==========================================================

Φ = 1 is the circle of radius 1/c through the origin with centre (0, 1/c). As written,
F runs *clockwise* around that centre and points along −x at the origin. Dividing by
2c (F and F/2c have the same direction, which is all the normalised field needs) gives a
form with a finite limit:

    F/2c = ⟨(cy − 1) + (1 − Φ)·x/2,  −c·x + (1 − Φ)(cy − 1)/(2c)⟩,   1 − Φ = c(2y − c(x² + y²))

so (1 − Φ)/(2c) = y − c(x² + y²)/2 and, as c → 0, F/2c → (−1, −y): the straight line
along −x with a pull back to y = 0. :func:`field` evaluates this form, so ``c = 0`` works.

Field frame versus robot frame: a rollout starts at the origin heading along F̂(0, 0)
(−x in the field frame). The robot's own start frame has x forward and y left, and
κ > 0 turns left (SPEC §3). :func:`robot_to_field` maps the robot frame into the field
frame by the reflection (x, y) → (−x, y): the heading +x becomes −x, and the left-turning
circle of curvature c (centre (0, 1/c) on the robot's left) becomes the field's circle.
A reflection is needed, not a rotation, because F circulates clockwise.
"""

from __future__ import annotations

import numpy as np

__all__ = ["phi", "field", "unit_field", "robot_to_field", "line_integral"]


def _check_curvature(curvature: float) -> float:
    c = float(curvature)
    if not np.isfinite(c) or c < 0.0:
        raise ValueError(f"curvature: expected a finite value >= 0 (1/m), got {curvature!r}")
    return c


def phi(x: np.ndarray, y: np.ndarray, curvature: float) -> np.ndarray:
    """Φ(x, y) = c²x² + (cy − 1)² of Eq. 7 (dimensionless); Φ = 1 on the desired circle."""
    c = _check_curvature(curvature)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return c * c * x * x + (c * y - 1.0) ** 2


def field(x: np.ndarray, y: np.ndarray, curvature: float) -> np.ndarray:
    """F(x, y)/2c of Eq. 7: same direction as F, finite at c = 0.

    Parameters
    ----------
    x, y : array_like, m
        Points in the field frame (any broadcastable shapes).
    curvature : float, 1/m
        Desired curvature c ≥ 0.

    Returns
    -------
    numpy.ndarray, shape ``broadcast(x, y).shape + (2,)``
    """
    c = _check_curvature(curvature)
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    one_minus_phi_over_2c = y - 0.5 * c * (x * x + y * y)  # (1 − Φ)/(2c), exact for c > 0
    fx = (c * y - 1.0) + c * one_minus_phi_over_2c * x
    fy = -c * x + one_minus_phi_over_2c * (c * y - 1.0)
    return np.stack([fx, fy], axis=-1)


def unit_field(x: np.ndarray, y: np.ndarray, curvature: float) -> np.ndarray:
    """F̂ = F/‖F‖, shape ``(..., 2)``; zero where F vanishes (the circle's centre)."""
    f = field(x, y, curvature)
    norm = np.linalg.norm(f, axis=-1, keepdims=True)
    return np.divide(f, norm, out=np.zeros_like(f), where=norm > 1e-12)


def robot_to_field(xy_robot: np.ndarray) -> np.ndarray:
    """Map points (N, 2) from the robot's start frame (x forward, y left) to the field frame."""
    xy = np.asarray(xy_robot, dtype=float)
    return np.stack([-xy[..., 0], xy[..., 1]], axis=-1)


def line_integral(path_xy: np.ndarray, curvature: float) -> float:
    """∫ F̂ · dr along a polyline in the field frame (m), midpoint rule per segment.

    A path that runs along the desired circle scores its length; moving against the
    field scores negative.

    Parameters
    ----------
    path_xy : array_like, shape (N, 2), m
        The executed path in the field frame, N ≥ 1 (a single point scores 0).
    curvature : float, 1/m
    """
    p = np.asarray(path_xy, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"path_xy: expected an array of shape (N, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("path_xy: expected finite coordinates, got NaN or inf")
    if len(p) < 2:
        return 0.0
    mid = 0.5 * (p[1:] + p[:-1])
    dr = np.diff(p, axis=0)
    fhat = unit_field(mid[:, 0], mid[:, 1], curvature)
    return float(np.sum(fhat * dr))
