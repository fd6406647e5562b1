"""Compiled float64 stepping of six-oscillator networks, one at a time.

The simulator advances one network by 1/240 s every physics step; the numpy reference
(:func:`cpg.dynamics.integrate`) spends ~150 us of Python overhead per such call. These
kernels run the same float64 arithmetic (Eq. 2-5 with the uniform phase psi, the legacy
penalty, the midpoint rule with the coupling held over a step, the gain cap and the
tie-break) in a few
microseconds: ``advance_network`` behind ``CPG.advance`` and
``compiled_convergence_times``, the ``numba64`` T_P backend (both formulations).
``tests/cpg/test_network.py`` and ``tests/cpg/test_fast.py`` check them against the
reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cpg.config import CPGConfig
from cpg.dynamics import DIVERGENCE_LIMIT, TIE_BREAK_RAD, OscillatorBatch
from cpg.geometry import uniform_phase_table
from cpg.stability import stability_steps

__all__ = ["advance_network", "compiled_convergence_times", "phase_tables"]

_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True)
def _lookup(table, angle):
    """Linear interpolation of a uniform-grid table over [0, 2 pi], as geometry._lookup."""
    if not (angle >= 0.0 and angle <= _TWO_PI):  # NaN (a diverged state): never index with it
        return math.nan
    cells = table.shape[0] - 1
    x = angle * (cells / _TWO_PI)
    i = min(math.floor(x), cells - 1)
    w = x - i
    i = int(i)
    return table[i] + w * (table[i + 1] - table[i])


@njit(cache=True)
def _turn(angle):
    angle = angle % _TWO_PI
    return 0.0 if angle >= _TWO_PI else angle


@njit(cache=True)
def _phase(x, y, a, b, d, psi_table):
    """The uniform phase psi (geometry.uniform_phase); for d = 2 Eq. 2-3's theta
    = atan2(f_y, -f_x) in (-pi, pi]; 0 at the origin."""
    r = (abs(x / a) ** d + abs(y / b) ** d) ** (1.0 / d)
    if not r > 0.0:
        return 0.0 if r == 0.0 else math.nan
    if d == 2.0:
        fx = _sign(x) * abs(x / (r * a)) ** (d / 2.0)
        fy = _sign(y) * abs(y / (r * b)) ** (d / 2.0)
        return math.atan2(fy, -fx)
    psi = _lookup(psi_table, _turn(math.atan2(y / b, -(x / a))))
    return 0.0 if psi >= _TWO_PI else psi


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
def _point(psi, a, b, d, polar_table):
    """The point (m) at uniform phase psi on the curve (geometry.point_at_uniform_phase)."""
    if d == 2.0:
        c = math.cos(psi)
        s = math.sin(psi)
        return -a * _sign(c) * abs(c) ** (2.0 / d), b * _sign(s) * abs(s) ** (2.0 / d)
    polar = _lookup(polar_table, _turn(psi))
    c = math.cos(polar)
    s = math.sin(polar)
    rho = (abs(c) ** d + abs(s) ** d) ** (-1.0 / d)
    return a * (-rho * c), b * (rho * s)


@njit(cache=True)
def _phases(z, a, b, d, theta, psi_table):
    for i in range(6):
        theta[i] = _phase(z[i, 0], z[i, 1], a[i], b[i], d, psi_table)


@njit(cache=True)
def _step(z, theta, a, b, d, k, omega, legacy, gamma, gain_c, lam, dt, tie, factor, extra,
          polar_table):  # fmt: skip
    """One midpoint step of z (6, 2) in place; theta (6,) are the uniform phases at its start."""
    for i in range(6):
        if legacy:
            ex = 0.0
            ey = 0.0
            for j in ((i + 5) % 6, (i + 1) % 6):
                px, py = _point(theta[j] + k[i] - k[j], a[i], b[i], d, polar_table)
                ex += px - z[i, 0]
                ey += py - z[i, 1]
            factor[i] = 1.0
            extra[i, 0] = lam * ex
            extra[i, 1] = lam * ey
        else:
            delta = k[i] + theta[0] - theta[i]
            delta = delta - _TWO_PI * math.floor((delta + math.pi - tie) / _TWO_PI)
            factor[i] = math.exp(gain_c * delta)
            extra[i, 0] = 0.0
            extra[i, 1] = 0.0
    for i in range(6):
        x = z[i, 0]
        y = z[i, 1]
        vx, vy = _velocity(x, y, a[i], b[i], d, factor[i], omega, gamma, dt)
        xm = x + 0.5 * dt * (vx + extra[i, 0])
        ym = y + 0.5 * dt * (vy + extra[i, 1])
        vx, vy = _velocity(xm, ym, a[i], b[i], d, factor[i], omega, gamma, dt)
        z[i, 0] = x + dt * (vx + extra[i, 0])
        z[i, 1] = y + dt * (vy + extra[i, 1])


@njit(cache=True)
def _diverged(z, a, b, limit):
    for i in range(6):
        if not abs(z[i, 0] / a[i]) + abs(z[i, 1] / b[i]) <= limit:
            return True
    return False


@njit(cache=True)
def _stable(z, theta, a, b, d, k, eps_h, eps_theta):
    for i in range(6):
        h = abs(z[i, 0] / a[i]) ** d + abs(z[i, 1] / b[i]) ** d
        if not abs(1.0 - h) <= eps_h:
            return False
        error = math.pi - np.mod(math.pi - (theta[i] - theta[0] - k[i]), _TWO_PI)
        if not abs(error) <= eps_theta:
            return False
    return True


@njit(cache=True)
def _advance(z, a, b, d, k, omega, legacy, gamma, gain_c, lam, dt, steps, limit, tie, psi_table,
             polar_table):  # fmt: skip
    """Advance z (6, 2) in place by ``steps`` steps of dt; False if it diverged."""
    theta = np.empty(6)
    factor = np.ones(6)
    extra = np.zeros((6, 2))
    for _ in range(steps):
        _phases(z, a, b, d, theta, psi_table)
        _step(z, theta, a, b, d, k, omega, legacy, gamma, gain_c, lam, dt, tie, factor, extra,
              polar_table)  # fmt: skip
        if _diverged(z, a, b, limit):
            return False
    return True


@njit(cache=True)
def _convergence_times(z_all, a_all, b_all, d_all, k_all, omega_all, legacy, gamma, gain_c, lam,
                       dt, limit, tie, eps_h, eps_theta, n_horizon, n_dwell, t_out, psi_tables,
                       polar_tables, table_rows):  # fmt: skip
    """T_P step index per candidate into t_out (-1 = none), same rule as the reference."""
    theta = np.empty(6)
    factor = np.ones(6)
    extra = np.zeros((6, 2))
    for n in range(z_all.shape[0]):
        z = z_all[n]
        a = a_all[n]
        b = b_all[n]
        k = k_all[n]
        d = d_all[n]
        psi_table = psi_tables[table_rows[n]]
        polar_table = polar_tables[table_rows[n]]
        entry = -1
        t_out[n] = -1.0
        for s in range(n_horizon + n_dwell + 1):
            if _diverged(z, a, b, limit):
                break
            _phases(z, a, b, d, theta, psi_table)
            if _stable(z, theta, a, b, d, k, eps_h, eps_theta):
                if entry < 0:
                    entry = s
                if s - entry >= n_dwell:
                    t_out[n] = entry
                    break
            else:
                entry = -1
                if s >= n_horizon:
                    break
            _step(z, theta, a, b, d, k, omega_all[n], legacy, gamma, gain_c, lam, dt, tie,
                  factor, extra, polar_table)  # fmt: skip


def phase_tables(d_values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Uniform-phase tables for the kernels: (T, cells + 1) psi and polar stacks, and the
    (N,) row of each candidate's d in them (a dummy row for d = 2, which needs none)."""
    shapes = sorted({float(v) for v in d_values} - {2.0})
    tables = [uniform_phase_table(v) for v in shapes]
    if not tables:
        dummy = np.zeros((1, 2))
        return dummy, dummy, np.zeros(len(d_values), dtype=np.int64)
    psi = np.stack([t.psi for t in tables])
    polar = np.stack([t.polar for t in tables])
    index = {v: i for i, v in enumerate(shapes)}
    rows = np.array([index.get(float(v), 0) for v in d_values], dtype=np.int64)
    return psi, polar, rows


def compiled_convergence_times(
    z: np.ndarray, batch: OscillatorBatch, formulation: str, config: CPGConfig
) -> np.ndarray:
    """T_P (N,) in s, float64, either formulation; the backend ``numba64``.

    One candidate after the other (no SIMD): meant for small batches and for the legacy
    formulation, where it replaces the numpy reference's per-step Python overhead.
    """
    n_horizon, n_dwell = stability_steps(config)
    steps_out = np.full(len(batch), -1.0)
    _convergence_times(
        np.array(z, dtype=np.float64),
        np.ascontiguousarray(batch.a),
        np.ascontiguousarray(batch.b),
        np.ascontiguousarray(batch.d[:, 0]),
        np.ascontiguousarray(batch.k),
        np.ascontiguousarray(batch.omega[:, 0]),
        formulation == "legacy",
        config.gamma,
        config.coupling_gain,
        config.legacy_coupling,
        config.dt_s,
        DIVERGENCE_LIMIT,
        TIE_BREAK_RAD,
        config.eps_h,
        config.eps_theta,
        n_horizon,
        n_dwell,
        steps_out,
        *phase_tables(batch.d[:, 0]),
    )
    return np.where(steps_out >= 0.0, steps_out * config.dt_s, np.inf)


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
    psi_tables, polar_tables, _ = phase_tables(batch.d[:1, 0])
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
        psi_tables[0],
        polar_tables[0],
    )
    if not ok:
        z[:] = np.nan
    return z
