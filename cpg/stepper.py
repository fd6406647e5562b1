"""Compiled float64 stepping of one six-oscillator network, for ``CPG.advance``.

The simulator advances one network by 1/240 s every physics step; the numpy reference
(:func:`cpg.dynamics.integrate`) spends ~150 us of Python overhead per such call. This
kernel runs the same float64 arithmetic (Eq. 2-5, the legacy penalty, the midpoint rule
with the coupling held over a step, the gain cap and the tie-break) in a few
microseconds; ``tests/cpg/test_network.py`` checks it against the reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cpg.config import CPGConfig
from cpg.dynamics import DIVERGENCE_LIMIT, TIE_BREAK_RAD, OscillatorBatch

__all__ = ["advance_network"]

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True)
def _phase(x, y, a, b, d):
    """Eq. 2-3, theta = atan2(f_y, -f_x); 0 at the origin."""
    r = (abs(x / a) ** d + abs(y / b) ** d) ** (1.0 / d)
    if not r > 0.0:
        return 0.0 if r == 0.0 else math.nan
    fx = _sign(x) * abs(x / (r * a)) ** (d / 2.0)
    fy = _sign(y) * abs(y / (r * b)) ** (d / 2.0)
    return math.atan2(fy, -fx)


@njit(cache=True)
def _velocity(x, y, a, b, d, factor, omega, gamma, dt):
    """Eq. 4 limit-cycle terms (m/s), as :func:`cpg.dynamics.limit_cycle_velocity`."""
    u = x / a
    v = y / b
    h = abs(u) ** d + abs(v) ** d
    m = max(abs(u), abs(v))
    at_origin = m == 0.0
    if at_origin:
        m = 1.0
    gu = _sign(u) * abs(u / m) ** (d - 1.0)
    gv = _sign(v) * abs(v / m) ** (d - 1.0)
    if at_origin:
        gv = 1.0
    g_norm = math.hypot(gu, gv)
    tangential = factor * omega / g_norm
    vx = tangential * a * gv
    vy = -tangential * b * gu
    dh_du = m ** (d - 1.0) * g_norm * d
    gain = min(gamma, d / (dt * max(dh_du, 1e-300)))
    qx = gu / a
    qy = gv / b
    normal = gain * (1.0 - h) * g_norm / (d * (qx * qx + qy * qy))
    return vx + normal * qx, vy + normal * qy


@njit(cache=True)
def _point(theta, a, b, d):
    c = math.cos(theta)
    s = math.sin(theta)
    return -a * _sign(c) * abs(c) ** (2.0 / d), b * _sign(s) * abs(s) ** (2.0 / d)


@njit(cache=True)
def _advance(z, a, b, d, k, omega, legacy, gamma, gain_c, lam, dt, steps, limit, tie):
    """Advance z (6, 2) in place by ``steps`` steps of dt; False if it diverged."""
    theta = np.empty(6)
    factor = np.ones(6)
    extra = np.zeros((6, 2))
    for _ in range(steps):
        for i in range(6):
            theta[i] = _phase(z[i, 0], z[i, 1], a[i], b[i], d)
        for i in range(6):
            if legacy:
                ex = 0.0
                ey = 0.0
                for j in ((i + 5) % 6, (i + 1) % 6):
                    px, py = _point(theta[j] + k[i] - k[j], a[i], b[i], d)
                    ex += px - z[i, 0]
                    ey += py - z[i, 1]
                extra[i, 0] = lam * ex
                extra[i, 1] = lam * ey
            else:
                delta = k[i] + theta[0] - theta[i]
                delta = delta - _TWO_PI * math.floor((delta + math.pi - tie) / _TWO_PI)
                factor[i] = math.exp(gain_c * delta)
        for i in range(6):
            x = z[i, 0]
            y = z[i, 1]
            vx, vy = _velocity(x, y, a[i], b[i], d, factor[i], omega, gamma, dt)
            vx += extra[i, 0]
            vy += extra[i, 1]
            xm = x + 0.5 * dt * vx
            ym = y + 0.5 * dt * vy
            vx, vy = _velocity(xm, ym, a[i], b[i], d, factor[i], omega, gamma, dt)
            z[i, 0] = x + dt * (vx + extra[i, 0])
            z[i, 1] = y + dt * (vy + extra[i, 1])
        for i in range(6):
            if not abs(z[i, 0] / a[i]) + abs(z[i, 1] / b[i]) <= limit:
                return False
    return True


def advance_network(
    state: np.ndarray,
    batch: OscillatorBatch,
    formulation: str,
    config: CPGConfig,
    duration_s: float,
) -> np.ndarray:
    """State (6, 2) m after ``duration_s`` s of one network (``batch`` of one candidate).

    Steps of equal length <= config.dt_s, as :func:`cpg.dynamics.integrate`; the result
    holds NaN if the state diverged.
    """
    steps = math.ceil(duration_s / config.dt_s - 1e-9)
    z = np.array(state, dtype=np.float64)
    if steps == 0:
        return z
    ok = _advance(
        z,
        np.ascontiguousarray(batch.a[0]),
        np.ascontiguousarray(batch.b[0]),
        float(batch.d[0, 0]),
        np.ascontiguousarray(batch.k[0]),
        float(batch.omega[0, 0]),
        formulation == "legacy",
        config.gamma,
        config.coupling_gain,
        config.legacy_coupling,
        duration_s / steps,
        steps,
        DIVERGENCE_LIMIT,
        TIE_BREAK_RAD,
    )
    if not ok:
        z[:] = np.nan
    return z
