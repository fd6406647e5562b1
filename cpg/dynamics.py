"""Oscillator dynamics, batched over candidates x 6 legs (numpy float64 reference).

State arrays ``z`` have shape (N, 6, 2): N candidate parameter sets, legs 1..6,
(x, y) in m. The formulation is a parameter of one integrator API
(:func:`integrate`, :func:`step`):

``proposed`` (paper Eq. 4-5)::

    dz_i/dt = M(k_i + psi_1 - psi_i) * omega_i(z_i) * t_i + gamma_i(z_i) * (1 - H_i) * n_i
    M(delta) = exp(c * wrap(delta)),  wrap to (-pi, pi]

``legacy`` (our reconstruction of Kent et al. [7], SPEC §4)::

    dz_i/dt = omega_i(z_i) * t_i + gamma_i(z_i) * (1 - H_i) * n_i
              + lambda * sum_{j adjacent to i} (z*_ij - z_i)
    z*_ij = point on oscillator i's curve at uniform phase psi_j + k_i - k_j

``psi`` is the uniform (arc-length) phase of :func:`cpg.geometry.uniform_phase`: Eq. 2's
theta for d = 2, our deviation from Eq. 2 for d != 2 (a d = 8 pair locked at a constant
time lag has a theta difference that swings by +-0.73 rad; psi advances uniformly in time
on every limit cycle). See docs/cpg.md "Uniform phase".

``t_i``, ``n_i`` are the unit tangent and normal of leg i's super-ellipse at z_i. The
speed ``omega_i(z) = Omega_d * |A_i t^u|`` with ``A_i = diag(a_i, b_i)``,
``Omega_d = L_d / period`` (``L_d`` the perimeter of the unit super-ellipse) and
``t^u`` the unit tangent in the normalised coordinates ``u = A_i^-1 z``: every leg
sweeps its own curve in one period, as the affine image of the same unit oscillator,
which for d = 2 is exactly ``x = -a cos(2 pi t / T)``, ``y = b sin(2 pi t / T)``.
``gamma_i(z)`` is chosen so that ``dH/dt = gamma (1 - H) |dH/du| / d``, i.e. the scale r
relaxes to 1 at the rate gamma (1/s) for every shape. Integration is the explicit
midpoint rule (RK2) with the coupling (M, or the legacy penalty) held over a step; the
normal gain is capped at ``d / (dt |dH/du|)`` so that one step cannot overshoot the
curve (this only bites far outside the cycle, where explicit steps would diverge for
large d). A candidate whose state turns non-finite is marked diverged and frozen at NaN;
rows never interact, so it cannot poison the others. See docs/cpg.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cpg.config import CPGConfig, check_formulation
from cpg.geometry import (
    gradient_direction,
    point_at_uniform_phase,
    uniform_phase,
    unit_perimeter,
)
from cpg.params import GaitParams, validate_param_array

__all__ = [
    "ADJACENT_LEGS",
    "DIVERGENCE_LIMIT",
    "OscillatorBatch",
    "as_param_array",
    "coupling_factor",
    "diverged_rows",
    "integrate",
    "legacy_penalty",
    "limit_cycle_velocity",
    "phase_errors",
    "step",
    "wrap_angle",
    "wrap_coupling_angle",
]

TWO_PI = 2.0 * math.pi

#: Legacy coupling graph: the ring of hexapod legs 1-2-3-4-5-6-1 (0-based neighbours).
ADJACENT_LEGS: tuple[tuple[int, int], ...] = tuple(((i - 1) % 6, (i + 1) % 6) for i in range(6))

#: |x/a| + |y/b| beyond this counts as blown up (diverged), as do NaN and inf.
DIVERGENCE_LIMIT = 1.0e6


def wrap_angle(angle):
    """Wrap rad to (-pi, pi]."""
    return math.pi - np.mod(math.pi - np.asarray(angle, dtype=np.float64), TWO_PI)


#: The coupling's wrap cuts at pi + TIE_BREAK_RAD, not at pi: a leg exactly half a period
#: off its target (common, offsets on the pi/3 grid) always speeds up, whatever the
#: rounding of its phases, in float64 and float32 alike. See docs/cpg.md.
TIE_BREAK_RAD = 1.0e-3


def wrap_coupling_angle(delta):
    """Wrap rad to [-pi + TIE_BREAK_RAD, pi + TIE_BREAK_RAD)."""
    delta = np.asarray(delta, dtype=np.float64)
    return delta - TWO_PI * np.floor((delta + math.pi - TIE_BREAK_RAD) / TWO_PI)


def coupling_factor(delta, gain: float):
    """Eq. 5: ``M(delta) = exp(gain * wrap(delta))``; > 1 for delta > 0, < 1 for delta < 0.

    ``delta`` in rad, wrapped to (-pi, pi] with the tie at +-pi resolved towards +pi
    (:func:`wrap_coupling_angle`).
    """
    return np.exp(gain * wrap_coupling_angle(delta))


def as_param_array(candidates: np.ndarray | Sequence[GaitParams] | GaitParams) -> np.ndarray:
    """(N, 10) float64 in PARAM_NAMES order from an array or a sequence of GaitParams."""
    if isinstance(candidates, GaitParams):
        return candidates.to_array()[None, :]
    if isinstance(candidates, Sequence) and len(candidates) > 0:
        if all(isinstance(c, GaitParams) for c in candidates):
            return np.stack([c.to_array() for c in candidates])
    return validate_param_array(candidates)


@dataclass(frozen=True)
class OscillatorBatch:
    """Per-oscillator constants of N candidates.

    ====== ======= ==========================================
    field  shape   meaning
    ====== ======= ==========================================
    a      (N, 6)  semi-major axis per leg, m
    b      (N, 6)  semi-minor axis per leg, m
    d      (N, 1)  super-ellipse exponent, --
    k      (N, 6)  offsets [0, k2..k6], rad
    omega  (N, 1)  Omega_d = L_d / period, 1/s (unit-curve speed)
    ====== ======= ==========================================
    """

    a: np.ndarray
    b: np.ndarray
    d: np.ndarray
    k: np.ndarray
    omega: np.ndarray

    @classmethod
    def from_params(cls, candidates, config: CPGConfig) -> OscillatorBatch:
        p = as_param_array(candidates)
        n = p.shape[0]
        a = np.repeat(p[:, 6:8], 3, axis=1)
        b = np.repeat(p[:, 8:9], 6, axis=1)
        d = p[:, 0:1].copy()
        k = np.concatenate([np.zeros((n, 1)), p[:, 1:6]], axis=1)
        omega = np.empty_like(d)
        for value in set(d[:, 0].tolist()):
            omega[d == value] = unit_perimeter(value) / config.period_s
        return cls(a=a, b=b, d=d, k=k, omega=omega)

    def __len__(self) -> int:
        return self.a.shape[0]

    def phases(self, z: np.ndarray) -> np.ndarray:
        """(N, 6) uniform phase psi_i in [0, 2 pi) rad (= Eq. 2's theta_i for d = 2)."""
        return uniform_phase(z, self.a, self.b, self.d)


def phase_errors(z: np.ndarray, batch: OscillatorBatch) -> np.ndarray:
    """(N, 6) ``wrap(psi_i - psi_1 - k_i)`` in rad (0 for leg 1), psi the uniform phase."""
    theta = batch.phases(z)
    return wrap_angle(theta - theta[:, :1] - batch.k)


def limit_cycle_velocity(
    z: np.ndarray, batch: OscillatorBatch, speed_factor: np.ndarray, config: CPGConfig
) -> np.ndarray:
    """(N, 6, 2) m/s: ``speed_factor * omega_i t_i + gamma_i (1 - H_i) n_i`` (Eq. 4 terms).

    ``speed_factor`` (N, 6) is M for the proposed formulation, 1 for the legacy one.
    """
    a, b, d = batch.a, batch.b, batch.d
    u, v = z[..., 0] / a, z[..., 1] / b
    h = np.abs(u) ** d + np.abs(v) ** d
    gu, gv = gradient_direction(u, v, d)
    g_norm = np.hypot(gu, gv)
    # tangential term: the image under A of the unit-speed tangent in u coordinates
    tangential = speed_factor * batch.omega / g_norm
    vx = tangential * a * gv
    vy = -tangential * b * gu
    # normal term along n_i = q / |q|, q = (gu / a, gv / b), with dH/dt = gain (1 - H) |dH/du| / d
    m = np.maximum(np.abs(u), np.abs(v))
    dh_du = m ** (d - 1.0) * g_norm * d  # |dH/du|
    gain = np.minimum(config.gamma, d / (config.dt_s * np.maximum(dh_du, 1e-300)))
    qx, qy = gu / a, gv / b
    normal = gain * (1.0 - h) * g_norm / (d * (qx * qx + qy * qy))
    vx = vx + normal * qx
    vy = vy + normal * qy
    return np.stack([vx, vy], axis=-1)


def legacy_penalty(
    z: np.ndarray, theta: np.ndarray, batch: OscillatorBatch, config: CPGConfig
) -> np.ndarray:
    """(N, 6, 2) m/s: ``lambda * sum_j (z*_ij - z_i)`` over the adjacent legs j.

    ``theta`` (N, 6) are the uniform phases psi (rad) of the current state.
    """
    total = np.zeros_like(z)
    for offset in (1, -1):  # previous and next leg on the ring
        theta_j = np.roll(theta, offset, axis=1)
        k_j = np.roll(batch.k, offset, axis=1)
        target = point_at_uniform_phase(theta_j + batch.k - k_j, batch.a, batch.b, batch.d)
        total += target - z
    return config.legacy_coupling * total


def _coupling(z: np.ndarray, batch: OscillatorBatch, formulation: str, config: CPGConfig):
    """Speed factor (N, 6) and additive velocity (N, 6, 2) held over one step."""
    theta = batch.phases(z)
    if formulation == "proposed":
        factor = coupling_factor(batch.k + theta[:, :1] - theta, config.coupling_gain)
        return factor, None
    return np.ones_like(theta), legacy_penalty(z, theta, batch, config)


def step(
    z: np.ndarray, batch: OscillatorBatch, formulation: str, config: CPGConfig, dt: float
) -> np.ndarray:
    """One midpoint (RK2) step of length dt (s) from z (N, 6, 2); returns the new state."""
    factor, extra = _coupling(z, batch, formulation, config)
    k1 = limit_cycle_velocity(z, batch, factor, config)
    if extra is not None:
        k1 = k1 + extra
    z_mid = z + 0.5 * dt * k1
    k2 = limit_cycle_velocity(z_mid, batch, factor, config)
    if extra is not None:
        k2 = k2 + extra
    return z + dt * k2


def diverged_rows(z: np.ndarray, batch: OscillatorBatch) -> np.ndarray:
    """(N,) bool: rows of z (N, 6, 2) that are non-finite or beyond DIVERGENCE_LIMIT."""
    u = np.abs(z[..., 0] / batch.a)
    v = np.abs(z[..., 1] / batch.b)
    with np.errstate(invalid="ignore"):
        bad = ~(u + v <= DIVERGENCE_LIMIT)  # NaN compares False
    return bad.any(axis=1)


def broadcast_state(state: np.ndarray, n: int) -> np.ndarray:
    """(N, 6, 2) float64 copy of a (6, 2) or (N, 6, 2) oscillator state (m)."""
    z = np.asarray(state, dtype=np.float64)
    if z.shape == (6, 2):
        z = np.broadcast_to(z, (n, 6, 2))
    if z.shape != (n, 6, 2):
        raise ValueError(f"state must have shape (6, 2) or ({n}, 6, 2), got shape {z.shape}")
    return np.array(z)


def integrate(
    state: np.ndarray,
    candidates,
    duration_s: float,
    formulation: str = "proposed",
    config: CPGConfig = CPGConfig(),  # noqa: B008 - frozen dataclass, immutable default
    *,
    record: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Integrate the oscillators of N candidates for ``duration_s`` seconds.

    ``state`` (6, 2) or (N, 6, 2) m; ``candidates`` (N, 10) in PARAM_NAMES order or a
    sequence of GaitParams. Steps of equal length <= ``config.dt_s``. Returns the final
    state (N, 6, 2) (NaN rows for diverged candidates) and, with ``record``, the states
    at every step (steps + 1, N, 6, 2), else None.
    """
    check_formulation(formulation)
    duration_s = float(duration_s)
    if not math.isfinite(duration_s) or duration_s < 0.0:
        raise ValueError(f"duration_s must be a finite number >= 0 s, got {duration_s!r}")
    batch = (
        candidates
        if isinstance(candidates, OscillatorBatch)
        else OscillatorBatch.from_params(candidates, config)
    )
    z = broadcast_state(state, len(batch))
    steps = math.ceil(duration_s / config.dt_s - 1e-9)
    dt = duration_s / steps if steps else 0.0
    history = [z.copy()] if record else None
    with np.errstate(all="ignore"):
        dead = diverged_rows(z, batch)
        z[dead] = np.nan
        for _ in range(steps):
            z = step(z, batch, formulation, config, dt)
            dead |= diverged_rows(z, batch)
            z[dead] = np.nan
            if record:
                history.append(z.copy())
    return z, (np.stack(history) if record else None)
