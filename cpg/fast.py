"""Fast path for T_P of the proposed formulation: a float32 numba kernel.

Same equations (with the uniform phase psi), step rule, gain cap, stable-state test and
divergence rule as the
float64 reference (:mod:`cpg.dynamics`, :mod:`cpg.stability`); tested against it.
What makes it fast:

- one kernel, ``@njit(cache=True, fastmath=..., error_model="numpy")``, candidates in
  a structure of arrays so that every inner loop runs over candidates and compiles to
  SIMD code (no division-by-zero checks, no branches: selects);
- the state in normalised coordinates u = x / a, where Eq. 4 needs few divisions;
- converged and diverged candidates leave the active set (stream compaction), so the
  work is the sum of the candidates' T_P, not N x horizon;
- integer powers for d = 2 and d = 8 (the default domain); candidates with any other
  d go to the float64 reference;
- the d = 8 uniform phase by one O(1) table lookup at the polar angle (a 4097-entry
  float32 table, 16 KB, passed in as an array);
- no libm calls in the hot loops: atan2 by a minimax polynomial (error < 1e-5 rad) and
  exp by a polynomial on x / 32 squared five times (relative error < 1e-5 for |x| < 4).

Only the proposed formulation has a fast path; the legacy one (which the paper's
controller never filters) runs on the numpy reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cpg.config import CPGConfig
from cpg.dynamics import DIVERGENCE_LIMIT, TIE_BREAK_RAD, OscillatorBatch
from cpg.geometry import uniform_phase_table
from cpg.stability import numpy_convergence_times, stability_steps

__all__ = ["fast_convergence_times"]

# All of fastmath but "nnan" and "ninf": the divergence test must still see NaN and inf.
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

_PI = np.float32(math.pi)
_HALF_PI = np.float32(math.pi / 2.0)
_TWO_PI = np.float32(2.0 * math.pi)
_INV_TWO_PI = np.float32(1.0 / (2.0 * math.pi))
_CUT = np.float32(math.pi - TIE_BREAK_RAD)


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy")
def _kernel(u, v, rho2, d, omega, k, is8, dt, gamma, gain, eps_h, eps_theta, limit, n_horizon,
            n_dwell, t_out, psi_table):  # fmt: skip
    """Integrate the active candidates until stable, diverged or past n_steps.

    The state is kept in normalised coordinates (u, v) = (x / a, y / b), where Eq. 4
    only depends on rho2 = (a / b)^2 (see _velocity). u, v, rho2, k: (6, N) float32
    (modified in place); d, omega: (N,) float32, one shape d in {2, 8} for all (is8);
    t_out (N,) float64 gets the step index at which a stable streak of n_dwell steps
    began (at most n_horizon), or -1 (diverged / none); psi_table (cells + 1,) float32
    the d = 8 uniform phase at uniform polar angles (unused for d = 2, where psi is
    Eq. 2's theta). Returns the number of candidate-steps integrated.
    """
    f32 = np.float32
    n_total = u.shape[1]
    index = np.arange(n_total)
    entry = np.full(n_total, -1, dtype=np.int64)
    theta = np.empty((6, n_total), dtype=np.float32)
    ok = np.empty(n_total, dtype=np.int8)
    bad = np.empty(n_total, dtype=np.int8)
    half_dt = f32(0.5) * dt
    cells = psi_table.shape[0] - 1
    to_cell = f32(cells / (2.0 * math.pi))
    m_active = n_total
    work = 0
    for s in range(n_horizon + n_dwell + 1):
        for i in range(6):  # uniform phases at the start of the step
            ui = u[i]
            vi = v[i]
            th = theta[i]
            if is8:
                for n in range(m_active):
                    th[n] = _uniform_phase(ui[n], vi[n], psi_table, to_cell, cells)
            else:  # d = 2: psi = theta = the polar angle of (-u, v) (Eq. 2)
                for n in range(m_active):
                    th[n] = _atan2(vi[n], -ui[n])
        theta0 = theta[0]
        work += m_active
        for n in range(m_active):
            ok[n] = 1
            bad[n] = 0
        for i in range(6):
            ui = u[i]
            vi = v[i]
            ki = k[i]
            r2 = rho2[i]
            th = theta[i]
            for n in range(m_active):
                un = ui[n]
                vn = vi[n]
                delta = ki[n] + theta0[n] - th[n]
                delta = delta - _TWO_PI * math.floor((delta + _CUT) * _INV_TWO_PI)
                speed = _exp(gain * delta) * omega[n]
                du, dv, h = _velocity(un, vn, r2[n], d[n], is8, speed, gamma, dt)
                good = (abs(f32(1.0) - h) <= eps_h) & (abs(delta) <= eps_theta)
                ok[n] = ok[n] & np.int8(good)
                # |u| + |v| propagates NaN and inf (a max would drop a NaN operand)
                bad[n] = bad[n] | np.int8(not (abs(un) + abs(vn) <= limit))
                du2, dv2, _ = _velocity(un + half_dt * du, vn + half_dt * dv, r2[n], d[n], is8,
                                        speed, gamma, dt)  # fmt: skip
                ui[n] = un + dt * du2
                vi[n] = vn + dt * dv2
        # the test saw the state at the start of step s, i.e. at time s * dt
        kept = 0
        for n in range(m_active):
            e = entry[n]
            if ok[n] and e < 0:
                e = s
            if not ok[n]:
                e = -1
            if bad[n]:
                t_out[index[n]] = -1.0
            elif ok[n] and s - e >= n_dwell:
                t_out[index[n]] = e
            elif ok[n] or s < n_horizon:
                if kept != n:
                    index[kept] = index[n]
                    d[kept] = d[n]
                    omega[kept] = omega[n]
                    for i in range(6):
                        u[i, kept] = u[i, n]
                        v[i, kept] = v[i, n]
                        rho2[i, kept] = rho2[i, n]
                        k[i, kept] = k[i, n]
                entry[kept] = e
                kept += 1
        m_active = kept
        if m_active == 0:
            break
    return work


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy", inline="always")
def _atan2(y, x):
    """Four-quadrant arctangent, float32, |error| < 1e-5 rad, branch-free; 0 at (0, 0)."""
    ax = abs(x)
    ay = abs(y)
    mx = max(ax, ay)
    mn = min(ax, ay)
    t = mn / max(mx, np.float32(1e-37))
    s = t * t
    r = ((np.float32(-0.0464964749) * s + np.float32(0.15931422)) * s
         - np.float32(0.327622764)) * s * t + t  # fmt: skip
    r = _HALF_PI - r if ay > ax else r
    r = _PI - r if x < np.float32(0.0) else r
    return -r if y < np.float32(0.0) else r


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy", inline="always")
def _exp(x):
    """exp(x), float32, relative error < 1e-5 for |x| < 4 (polynomial, 5 squarings)."""
    t = x * np.float32(1.0 / 32.0)
    c3 = np.float32(1.0 / 6.0)
    c4 = np.float32(1.0 / 24.0)
    c5 = np.float32(1.0 / 120.0)
    p = np.float32(1.0) + t * (
        np.float32(1.0) + t * (np.float32(0.5) + t * (c3 + t * (c4 + t * c5)))
    )
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p * p


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy", inline="always")
def _uniform_phase(u, v, psi_table, to_cell, cells):
    """Uniform phase psi in [0, 2 pi] from normalised coordinates: the table at the
    polar angle of (-u, v), linearly interpolated (O(1): the table is uniform in it)."""
    polar = _atan2(v, -u)
    polar = polar + _TWO_PI if polar < np.float32(0.0) else polar
    x = polar * to_cell
    # a NaN state (the candidate is dropped as diverged this step) must not index out of
    # bounds: clamp in float first, NaN -> 0 (the comparison is False)
    x = x if x >= np.float32(0.0) else np.float32(0.0)
    x = x if x <= np.float32(cells) else np.float32(cells)
    i = min(np.int32(x), np.int32(cells - 1))
    w = x - np.float32(i)
    low = psi_table[i]
    return low + w * (psi_table[i + 1] - low)


@njit(cache=True, fastmath=_FASTMATH, error_model="numpy", inline="always")
def _velocity(u, v, rho2, d, is8, speed, gamma, dt):
    """Eq. 4 in normalised coordinates: (du/dt, dv/dt) in 1/s and H at (u, v).

    With g = dH/du up to a positive factor, the tangential term is speed * (g_v, -g_u)
    / |g| and the normal term (dz/dt = ... q / |q|^2, q = (g_u / a, g_v / b) in the
    reference) becomes (1 - H) |g| (g_u, rho2 g_v) / (g_u^2 + rho2 g_v^2) times the
    capped gain min(gamma, d / (dt |dH/du|)) / d, written with one division.
    """
    f32 = np.float32
    # integer powers for both shapes, then a select (keeps the loop branch-free)
    u2 = u * u
    v2 = v * v
    u6 = u2 * u2 * u2
    v6 = v2 * v2 * v2
    gu = u6 * u if is8 else u  # dH/du / d
    gv = v6 * v if is8 else v
    h = u6 * u2 + v6 * v2 if is8 else u2 + v2
    gg = gu * gu + gv * gv
    # at the origin (or so close that u^7 underflows) lift off along +v, as the reference
    origin = gg < f32(1e-37)
    gv = f32(1.0) if origin else gv
    gg = f32(1.0) if origin else gg
    inv_norm = f32(1.0) / math.sqrt(gg)
    g_norm = gg * inv_norm
    tangential = speed * inv_norm
    denominator = (gu * gu + rho2 * gv * gv) * max(d / gamma, dt * d * g_norm)
    normal = (f32(1.0) - h) * g_norm / denominator
    return tangential * gv + normal * gu, -tangential * gu + normal * rho2 * gv, h


def fast_convergence_times(
    z: np.ndarray,
    batch: OscillatorBatch,
    formulation: str,
    config: CPGConfig,
    *,
    with_work: bool = False,
) -> np.ndarray | tuple[np.ndarray, int]:
    """T_P (N,) in s for states z (N, 6, 2) under ``batch`` (proposed formulation only).

    Candidates with d not in {2, 8} are passed to the float64 reference. With
    ``with_work`` also returns the number of oscillator-steps the kernel integrated.
    """
    if formulation != "proposed":
        raise ValueError(
            f"the numba backend implements formulation 'proposed' only, got {formulation!r}"
        )
    n = len(batch)
    n_horizon, n_dwell = stability_steps(config)
    t_p = np.full(n, np.inf)
    d_values = batch.d[:, 0]
    f32 = np.float32
    work = 0
    psi_table = np.ascontiguousarray(uniform_phase_table(8.0).psi, dtype=f32)
    for value in (2.0, 8.0):
        rows = np.flatnonzero(d_values == value)
        if len(rows) == 0:
            continue
        steps_out = np.full(len(rows), -1.0)
        a, b = batch.a[rows], batch.b[rows]
        with np.errstate(all="ignore"):
            u, v = z[rows, :, 0] / a, z[rows, :, 1] / b
        work += 6 * _kernel(
            np.ascontiguousarray(u.T, dtype=f32),
            np.ascontiguousarray(v.T, dtype=f32),
            np.ascontiguousarray(((a / b) ** 2).T, dtype=f32),
            np.ascontiguousarray(batch.d[rows, 0], dtype=f32),
            np.ascontiguousarray(batch.omega[rows, 0], dtype=f32),
            np.ascontiguousarray(batch.k[rows].T, dtype=f32),
            value == 8.0,
            f32(config.dt_s),
            f32(config.gamma),
            f32(config.coupling_gain),
            f32(config.eps_h),
            f32(config.eps_theta),
            f32(DIVERGENCE_LIMIT),
            n_horizon,
            n_dwell,
            steps_out,
            psi_table,
        )
        converged = steps_out >= 0.0
        t_p[rows[converged]] = steps_out[converged] * config.dt_s
    other = np.flatnonzero((d_values != 2.0) & (d_values != 8.0))
    if len(other):
        sub = OscillatorBatch(
            a=batch.a[other],
            b=batch.b[other],
            d=batch.d[other],
            k=batch.k[other],
            omega=batch.omega[other],
        )
        t_p[other] = numpy_convergence_times(z[other].copy(), sub, formulation, config)
    return (t_p, work) if with_work else t_p
