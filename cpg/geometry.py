"""Super-ellipse geometry of one oscillator (paper Eq. 1-3).

Points are arrays ``z`` of shape (..., 2) holding (x, y) in m; ``a``, ``b`` (m) and
``d`` (--) broadcast against ``z[..., 0]``. The oscillator runs clockwise in the (x, y)
plane (forward, +x, while lifted, y > 0), so the phase is measured from the rear point
(-a, 0) towards the top: Eq. 2 with the x axis reversed, ``theta = atan2(f_y, -f_x)``,
which makes theta grow along the motion (0 lift-off at the rear, pi/2 mid-swing, pi
touch-down at the front, 3 pi/2 mid-stance). See docs/cpg.md.
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np

__all__ = [
    "gradient",
    "gradient_direction",
    "phase",
    "point_at_phase",
    "scale",
    "superellipse",
    "unit_normal",
    "unit_perimeter",
    "unit_tangent",
]

TWO_PI = 2.0 * math.pi
_DEFAULT_SAMPLES = 4096


def _split(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    z = np.asarray(z, dtype=np.float64)
    if z.shape[-1:] != (2,):
        raise ValueError(f"z must have shape (..., 2) holding (x, y), got shape {z.shape}")
    return z[..., 0], z[..., 1]


def superellipse(z: np.ndarray, a, b, d) -> np.ndarray:
    """Eq. 1: ``H = |x/a|^d + |y/b|^d`` (--), shape ``z.shape[:-1]``."""
    x, y = _split(z)
    return np.abs(x / a) ** d + np.abs(y / b) ** d


def scale(z: np.ndarray, a, b, d) -> np.ndarray:
    """Eq. 3: the scale r (--) of the concentric super-ellipse through z, ``H = r^d``."""
    return superellipse(z, a, b, d) ** (1.0 / np.asarray(d, dtype=np.float64))


def gradient(z: np.ndarray, a, b, d) -> np.ndarray:
    """dH/dz in 1/m, shape (..., 2)."""
    x, y = _split(z)
    u, v = x / a, y / b
    d = np.asarray(d, dtype=np.float64)
    gx = d * np.sign(u) * np.abs(u) ** (d - 1.0) / a
    gy = d * np.sign(v) * np.abs(v) ** (d - 1.0) / b
    return np.stack(np.broadcast_arrays(gx, gy), axis=-1)


def gradient_direction(u: np.ndarray, v: np.ndarray, d) -> tuple[np.ndarray, np.ndarray]:
    """dH/du in the normalised coordinates (u, v) = (x/a, y/b), up to a positive factor.

    Scaled by ``d * max(|u|, |v|)^(d-1)`` so that the larger component is +-1: no
    underflow near the origin for large d. At the origin itself, where the gradient
    vanishes, the direction (0, 1) is used (the oscillator lifts off from there).
    """
    d = np.asarray(d, dtype=np.float64)
    m = np.maximum(np.abs(u), np.abs(v))
    at_origin = m == 0.0
    m = np.where(at_origin, 1.0, m)
    gu = np.sign(u) * np.abs(u / m) ** (d - 1.0)
    gv = np.sign(v) * np.abs(v / m) ** (d - 1.0)
    gv = np.where(at_origin, 1.0, gv)
    return gu, gv


def unit_normal(z: np.ndarray, a, b, d) -> np.ndarray:
    """Outward unit normal n = grad H / |grad H| (--), shape (..., 2); (0, 1) at the origin."""
    x, y = _split(z)
    gu, gv = gradient_direction(x / a, y / b, d)
    nx, ny = gu / a, gv / b
    norm = np.hypot(nx, ny)
    return np.stack(np.broadcast_arrays(nx / norm, ny / norm), axis=-1)


def unit_tangent(z: np.ndarray, a, b, d) -> np.ndarray:
    """Unit tangent t = (n_y, -n_x): the direction of motion (clockwise, +x on top)."""
    n = unit_normal(z, a, b, d)
    return np.stack([n[..., 1], -n[..., 0]], axis=-1)


def phase(z: np.ndarray, a, b, d) -> np.ndarray:
    """Eq. 2-3: the phase theta in [0, 2*pi) rad, measured from the rear point (-a, 0).

    ``f = (sign(x)|x/(r a)|^(d/2), sign(y)|y/(r b)|^(d/2))`` maps z onto the unit
    circle; ``theta = atan2(f_y, -f_x)``. The origin (r = 0) gets theta = 0.
    """
    x, y = _split(z)
    d = np.asarray(d, dtype=np.float64)
    r = scale(z, a, b, d)
    safe_r = np.where(r > 0.0, r, 1.0)
    fx = np.sign(x) * np.abs(x / (safe_r * a)) ** (d / 2.0)
    fy = np.sign(y) * np.abs(y / (safe_r * b)) ** (d / 2.0)
    theta = np.mod(np.arctan2(fy, -fx), TWO_PI)
    theta = np.where(theta >= TWO_PI, 0.0, theta)
    return np.where(r > 0.0, theta, 0.0)


def point_at_phase(theta, a, b, d, r=1.0) -> np.ndarray:
    """Inverse of :func:`phase`: the point (m) at phase theta (rad) on the curve of scale r.

    ``x = -r a sign(cos theta)|cos theta|^(2/d)``, ``y = r b sign(sin theta)|sin theta|^(2/d)``;
    shape ``broadcast(theta, a, b, d, r).shape + (2,)``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    c, s = np.cos(theta), np.sin(theta)
    x = -r * a * np.sign(c) * np.abs(c) ** (2.0 / d)
    y = r * b * np.sign(s) * np.abs(s) ** (2.0 / d)
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


def unit_perimeter(d: float, samples: int = _DEFAULT_SAMPLES) -> float:
    """Perimeter (--) of the unit super-ellipse ``|u|^d + |v|^d = 1``.

    A polyline through points spaced evenly in polar angle (smooth in the angle for any
    d >= 1); relative error below 1e-7 at the default sample count; exactly 2 pi for d = 2;
    the values for the default domain (d = 2, 8) are computed once on import.
    """
    if samples == _DEFAULT_SAMPLES and d in _GRID_PERIMETERS:
        return _GRID_PERIMETERS[d]
    return _polyline_perimeter(d, samples)


def _polyline_perimeter(d: float, samples: int) -> float:
    psi = np.linspace(0.0, math.pi / 2.0, samples + 1)
    c, s = np.cos(psi), np.sin(psi)
    rho = (c**d + s**d) ** (-1.0 / d)
    seg = np.hypot(np.diff(rho * c), np.diff(rho * s))
    return float(4.0 * seg.sum())


# The default domain's shapes, computed once (read-only): 2 pi for the ellipse.
_GRID_PERIMETERS = MappingProxyType({2.0: TWO_PI, 8.0: _polyline_perimeter(8.0, _DEFAULT_SAMPLES)})
