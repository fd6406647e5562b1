"""Analytic leg kinematics of the hexapod (all six legs at once).

Foot positions are the **sole** of the foot (the lowest point of the foot sphere when
the chassis is level), in the body frame (m; x forward, y left, z up; origin at the
chassis centre, which is the mount plane). Angles are (6, 3) arrays, rad, columns
base yaw, shoulder, elbow, in the conventions of :mod:`sim.world.robot`. The elbow is
solved knee-up (elbow angle in [0, pi]), the solution a hexapod stands with.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sim.world.robot import RobotGeometry

__all__ = [
    "LegKinematics",
    "joint_limits",
    "oscillators_to_joints",
]


@numba.njit(cache=True, nogil=True)
def _oscillators_to_joints(
    state, nominal, height, mount, cos_yaw, sin_yaw, coxa, l1, l2, foot_r, out
):  # pragma: no cover - compiled
    # per leg: foot = (nominal_x + x, nominal_y, -h + max(y, 0)) (cpg.foot_targets), then IK
    for i in range(6):
        px = nominal[i, 0] + state[i, 0]
        py = nominal[i, 1]
        lift = state[i, 1]
        if lift < 0.0:
            lift = 0.0
        z = -height + lift + foot_r
        dx = px - mount[i, 0]
        dy = py - mount[i, 1]
        u = cos_yaw[i] * dx + sin_yaw[i] * dy
        v = -sin_yaw[i] * dx + cos_yaw[i] * dy
        rho = math.sqrt(u * u + v * v) - coxa
        c3 = (rho * rho + z * z - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if c3 > 1.0:
            c3 = 1.0
        elif c3 < -1.0:
            c3 = -1.0
        q3 = math.acos(c3)
        out[3 * i] = math.atan2(v, u)
        out[3 * i + 1] = math.atan2(z, rho) + math.atan2(l2 * math.sin(q3), l1 + l2 * math.cos(q3))
        out[3 * i + 2] = q3
    return out


def joint_limits(geometry: RobotGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) each (6, 3) rad."""
    lo = np.array(
        [geometry.base_limits_rad[0], geometry.shoulder_limits_rad[0], geometry.elbow_limits_rad[0]]
    )
    hi = np.array(
        [geometry.base_limits_rad[1], geometry.shoulder_limits_rad[1], geometry.elbow_limits_rad[1]]
    )
    return np.tile(lo, (6, 1)), np.tile(hi, (6, 1))


class LegKinematics:
    """IK/FK for the six legs of one :class:`RobotGeometry` (precomputed constants)."""

    def __init__(self, geometry: RobotGeometry = RobotGeometry()) -> None:  # noqa: B008 - frozen
        self.geometry = geometry
        self._mount = geometry.mount_xy
        yaw = geometry.mount_yaw_rad
        self._cos = np.cos(yaw)
        self._sin = np.sin(yaw)
        self._yaw = yaw
        self._l1 = geometry.upper_m
        self._l2 = geometry.lower_m
        self._coxa = geometry.coxa_m
        self._r = geometry.foot_radius_m
        self._nominal = np.ascontiguousarray(geometry.nominal_feet_xy)
        self.lower, self.upper = joint_limits(geometry)

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Joint angles (6, 3) rad -> foot soles (6, 3) m in the body frame."""
        q = np.asarray(angles, dtype=float)
        q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2]
        rho = self._l1 * np.cos(q2) + self._l2 * np.cos(q2 - q3)
        z = self._l1 * np.sin(q2) + self._l2 * np.sin(q2 - q3)
        radial = self._coxa + rho
        heading = self._yaw + q1
        out = np.empty((6, 3))
        out[:, 0] = self._mount[:, 0] + radial * np.cos(heading)
        out[:, 1] = self._mount[:, 1] + radial * np.sin(heading)
        out[:, 2] = z - self._r
        return out

    def inverse(self, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Foot soles (6, 3) m in the body frame -> (angles (6, 3) rad, reachable (6,) bool).

        An unreachable target (too far or too close for the two links) is replaced by
        the nearest point on the reachable sphere shell along the same direction; the
        returned angles are always finite.
        """
        p = np.asarray(feet, dtype=float)
        dx = p[:, 0] - self._mount[:, 0]
        dy = p[:, 1] - self._mount[:, 1]
        u = self._cos * dx + self._sin * dy
        v = -self._sin * dx + self._cos * dy
        q1 = np.arctan2(v, u)
        rho = np.hypot(u, v) - self._coxa
        z = p[:, 2] + self._r
        l1, l2 = self._l1, self._l2
        d2 = rho * rho + z * z
        c3 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        reachable = (c3 <= 1.0) & (c3 >= -1.0)
        c3 = np.clip(c3, -1.0, 1.0)
        q3 = np.arccos(c3)
        q2 = np.arctan2(z, rho) + np.arctan2(l2 * np.sin(q3), l1 + l2 * np.cos(q3))
        angles = np.stack([q1, q2, q3], axis=1)
        within = np.all((angles >= self.lower - 1e-9) & (angles <= self.upper + 1e-9), axis=1)
        return angles, reachable & within

    def oscillators_to_joints(
        self, state: np.ndarray, height_m: float, out: np.ndarray | None = None
    ) -> np.ndarray:
        """CPG state (6, 2) -> joint targets (18,) rad, leg-major (the simulator's hot path).

        Fuses ``cpg.foot_targets(state, nominal_feet_xy, height_m)`` with :meth:`inverse`
        (compiled; same results, see tests/sim/world/test_kinematics.py).
        """
        if out is None:
            out = np.empty(18)
        return oscillators_to_joints(self, state, height_m, out)

    def standing_feet(self, height_m: float) -> np.ndarray:
        """(6, 3) soles at the nominal foot points, ``height_m`` below the chassis centre."""
        feet = np.empty((6, 3))
        feet[:, :2] = self.geometry.nominal_feet_xy
        feet[:, 2] = -float(height_m)
        return feet

    def standing_pose(self, height_m: float) -> np.ndarray:
        """(6, 3) joint angles of the standing robot at body height ``height_m``.

        Raises ValueError when the pose is outside the legs' reach or joint limits.
        """
        angles, ok = self.inverse(self.standing_feet(height_m))
        if not np.all(ok):
            raise ValueError(
                f"standing pose: height_m={height_m} is out of reach for legs "
                f"{[i + 1 for i in np.flatnonzero(~ok)]}"
            )
        return angles


def oscillators_to_joints(
    kinematics: LegKinematics, state: np.ndarray, height_m: float, out: np.ndarray
) -> np.ndarray:
    """Module-level form of :meth:`LegKinematics.oscillators_to_joints`."""
    k = kinematics
    if not (
        isinstance(state, np.ndarray) and state.dtype == np.float64 and state.flags.c_contiguous
    ):
        state = np.ascontiguousarray(state, dtype=np.float64)
    if state.shape != (6, 2) or out.shape != (18,):
        raise ValueError(f"state must be (6, 2) and out (18,), got {state.shape}, {out.shape}")
    return _oscillators_to_joints(
        state,
        k._nominal,
        float(height_m),
        k._mount,
        k._cos,
        k._sin,
        k._coxa,
        k._l1,
        k._l2,
        k._r,
        out,
    )
