"""A Daisy-like hexapod, generated as URDF from one geometry table (SPEC §6.1).

Frames (SPEC §3): the body frame sits at the chassis centre, x forward, y left, z up.
Legs are numbered 1..6 counter-clockwise seen from above, starting at left-front:
1 LF, 2 LM, 3 LR, 4 RR, 5 RM, 6 RF (index 0..5 in arrays). Every leg has three
revolute joints: base yaw (about the mount's z), shoulder pitch and elbow pitch.

HEBI's Daisy kit numbers its legs left/right alternating from the front
(``makeDaisyKinematics.m``: mount angles [30 -30 90 -90 150 -150] deg), so

=========  ======  ======  ======  ======  ======  ======
ours       1 LF    2 LM    3 LR    4 RR    5 RM    6 RF
HEBI       1       3       5       6       4       2
=========  ======  ======  ======  ======  ======  ======

(:data:`HEBI_LEG_OF` maps ours to HEBI's.) Joint angle conventions, per leg in its
mount frame (x radial outward, z up):

==========  =========================================================  ===========
joint       meaning                                                    torque N·m
==========  =========================================================  ===========
base yaw    rotation of the leg about the mount's z, 0 = radial        20 (X8-9)
shoulder    elevation of the upper link above horizontal, + = up       38 (X8-16)
elbow       bend of the lower link below the upper link, + = knee up   20 (X8-9)
==========  =========================================================  ===========
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "HEBI_LEG_OF",
    "LEG_NAMES",
    "RobotGeometry",
    "RobotModel",
    "load_robot",
    "urdf_text",
]

LEG_NAMES: tuple[str, ...] = ("LF", "LM", "LR", "RR", "RM", "RF")
HEBI_LEG_OF: tuple[int, ...] = (1, 3, 5, 6, 4, 2)  # HEBI leg number of our legs 1..6


@dataclass(frozen=True)
class RobotGeometry:
    """The one geometry table the URDF, the kinematics and the docs are built from.

    ===================  ==========================================  =====
    field                meaning                                     unit
    ===================  ==========================================  =====
    mount_yaw_deg        mount direction of legs 1..6                deg
    mount_radius_m       distance chassis centre -> base-yaw axis    m
    coxa_m               base-yaw axis -> shoulder axis (radial)     m
    upper_m, lower_m     shoulder->elbow, elbow->foot centre         m
    foot_radius_m        foot sphere radius                          m
    chassis_size_m       chassis box (x, y, z)                       m
    *_mass_kg            link masses                                 kg
    torque_nm            base yaw, shoulder, elbow torque limits     N·m
    *_limits_rad         joint ranges (HEBI's Daisy limits)          rad
    stance_reach_m       nominal horizontal foot distance from the   m
                         base-yaw axis, along the mount direction
    ===================  ==========================================  =====
    """

    mount_yaw_deg: tuple[float, ...] = (30.0, 90.0, 150.0, -150.0, -90.0, -30.0)
    mount_radius_m: tuple[float, ...] = (0.2375, 0.1875, 0.2375, 0.2375, 0.1875, 0.2375)
    coxa_m: float = 0.07
    upper_m: float = 0.325
    lower_m: float = 0.325
    foot_radius_m: float = 0.025
    chassis_size_m: tuple[float, float, float] = (0.50, 0.38, 0.08)
    chassis_mass_kg: float = 5.0
    coxa_mass_kg: float = 1.0
    upper_mass_kg: float = 0.9
    lower_mass_kg: float = 0.6
    torque_nm: tuple[float, float, float] = (20.0, 38.0, 20.0)
    base_limits_rad: tuple[float, float] = (-math.pi / 3, math.pi / 3)
    shoulder_limits_rad: tuple[float, float] = (-math.pi / 2, math.pi / 3)
    elbow_limits_rad: tuple[float, float] = (-math.pi / 4, math.pi)
    stance_reach_m: float = 0.38
    foot_friction: float = 1.0

    def __post_init__(self) -> None:
        if len(self.mount_yaw_deg) != 6 or len(self.mount_radius_m) != 6:
            raise ValueError("RobotGeometry: mount_yaw_deg and mount_radius_m need 6 entries")
        for name in ("coxa_m", "upper_m", "lower_m", "foot_radius_m", "stance_reach_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RobotGeometry.{name} must be > 0")

    @property
    def total_mass_kg(self) -> float:
        return self.chassis_mass_kg + 6 * (
            self.coxa_mass_kg + self.upper_mass_kg + self.lower_mass_kg
        )

    @property
    def mount_yaw_rad(self) -> np.ndarray:
        """(6,) mount yaw of legs 1..6, rad."""
        return np.radians(np.asarray(self.mount_yaw_deg, dtype=float))

    @property
    def mount_xy(self) -> np.ndarray:
        """(6, 2) base-yaw axis positions in the body frame, m."""
        yaw = self.mount_yaw_rad
        r = np.asarray(self.mount_radius_m, dtype=float)
        return np.stack([r * np.cos(yaw), r * np.sin(yaw)], axis=1)

    @property
    def nominal_feet_xy(self) -> np.ndarray:
        """(6, 2) nominal foot points (stance centre) in the body frame, m."""
        yaw = self.mount_yaw_rad
        reach = self.stance_reach_m
        return self.mount_xy + reach * np.stack([np.cos(yaw), np.sin(yaw)], axis=1)

    @property
    def torque_limits(self) -> np.ndarray:
        """(18,) torque limit per joint in joint order (leg-major: yaw, shoulder, elbow)."""
        return np.tile(np.asarray(self.torque_nm, dtype=float), 6)


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return (
        m * (sy * sy + sz * sz) / 12.0,
        m * (sx * sx + sz * sz) / 12.0,
        m * (sx * sx + sy * sy) / 12.0,
    )


def _rod_inertia(m: float, length: float, radius: float) -> tuple[float, float, float]:
    """Rod along x."""
    axial = 0.5 * m * radius * radius
    transverse = m * (3 * radius * radius + length * length) / 12.0
    return (axial, transverse, transverse)


def _inertial(m: float, xyz: tuple[float, float, float], inertia) -> str:
    ixx, iyy, izz = inertia
    return (
        f'<inertial><origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}"/>'
        f'<mass value="{m:.6f}"/>'
        f'<inertia ixx="{ixx:.8f}" iyy="{iyy:.8f}" izz="{izz:.8f}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial>"
    )


def _rod_shape(length: float, radius: float, start: float, color: str) -> str:
    # cylinder axis is z in URDF; pitch +90 deg turns it onto the link's x axis
    origin = f'<origin xyz="{start + length / 2:.6f} 0 0" rpy="0 1.5707963267948966 0"/>'
    geom = (
        f'<geometry><capsule length="{length - 2 * radius:.6f}" radius="{radius:.6f}"/></geometry>'
    )
    return (
        f'<visual>{origin}{geom}<material name="{color}"/></visual>'
        f"<collision>{origin}{geom}</collision>"
    )


def _leg_links(g: RobotGeometry, leg: str) -> list[str]:
    coxa_r = 0.035
    return [
        f'<link name="{leg}_coxa">',
        _inertial(
            g.coxa_mass_kg, (g.coxa_m / 2, 0, 0), _rod_inertia(g.coxa_mass_kg, g.coxa_m, 0.05)
        ),
        f'<visual><origin xyz="{g.coxa_m / 2:.6f} 0 0"/>'
        f'<geometry><box size="{g.coxa_m:.6f} {2 * coxa_r} {2 * coxa_r}"/></geometry>'
        '<material name="leg"/></visual>',
        "</link>",
        f'<link name="{leg}_upper">',
        _inertial(
            g.upper_mass_kg, (0.6 * g.upper_m, 0, 0), _rod_inertia(g.upper_mass_kg, g.upper_m, 0.03)
        ),
        _rod_shape(g.upper_m, 0.03, 0.0, "leg"),
        "</link>",
        f'<link name="{leg}_lower">',
        _inertial(
            g.lower_mass_kg, (0.5 * g.lower_m, 0, 0), _rod_inertia(g.lower_mass_kg, g.lower_m, 0.02)
        ),
        # the rod stops short of the foot so that only the sphere touches the ground
        _rod_shape(g.lower_m - 2 * g.foot_radius_m, 0.02, 0.0, "leg"),
        f'<visual><origin xyz="{g.lower_m:.6f} 0 0"/>'
        f'<geometry><sphere radius="{g.foot_radius_m}"/></geometry>'
        '<material name="foot"/></visual>',
        f'<collision><origin xyz="{g.lower_m:.6f} 0 0"/>'
        f'<geometry><sphere radius="{g.foot_radius_m}"/></geometry></collision>',
        f'<contact><lateral_friction value="{g.foot_friction}"/></contact>',
        "</link>",
    ]


def _leg_joints(g: RobotGeometry, i: int, leg: str) -> list[str]:
    yaw = float(g.mount_yaw_rad[i])
    mx, my = g.mount_xy[i]
    lims = (g.base_limits_rad, g.shoulder_limits_rad, g.elbow_limits_rad)
    joints = (
        ("base", "chassis", f"{leg}_coxa", f"{mx:.6f} {my:.6f} 0", f"0 0 {yaw:.12f}", "0 0 1"),
        ("shoulder", f"{leg}_coxa", f"{leg}_upper", f"{g.coxa_m:.6f} 0 0", "0 0 0", "0 -1 0"),
        ("elbow", f"{leg}_upper", f"{leg}_lower", f"{g.upper_m:.6f} 0 0", "0 0 0", "0 1 0"),
    )
    out = []
    for j, (kind, parent, child, xyz, rpy, axis) in enumerate(joints):
        lo, hi = lims[j]
        out.append(
            f'<joint name="{leg}_{kind}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
            f'<limit lower="{lo:.6f}" upper="{hi:.6f}" effort="{g.torque_nm[j]}"'
            ' velocity="10"/>'
            '<dynamics damping="0.0" friction="0.0"/></joint>'
        )
    return out


def urdf_text(geometry: RobotGeometry = RobotGeometry()) -> str:
    """The robot's URDF as a string, generated from ``geometry``."""
    g = geometry
    sx, sy, sz = g.chassis_size_m
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="gaitgraph_hexapod">',
        '<material name="chassis"><color rgba="0.25 0.3 0.35 1"/></material>',
        '<material name="leg"><color rgba="0.85 0.2 0.15 1"/></material>',
        '<material name="foot"><color rgba="0.1 0.1 0.1 1"/></material>',
        '<link name="chassis">',
        _inertial(g.chassis_mass_kg, (0, 0, 0), _box_inertia(g.chassis_mass_kg, sx, sy, sz)),
        f'<visual><geometry><box size="{sx} {sy} {sz}"/></geometry>'
        '<material name="chassis"/></visual>',
        f'<collision><geometry><box size="{sx} {sy} {sz}"/></geometry></collision>',
        "</link>",
    ]
    for i in range(6):
        leg = f"leg{i + 1}"
        parts += _leg_links(g, leg) + _leg_joints(g, i, leg)
    parts.append("</robot>")
    return "\n".join(parts)


@dataclass(frozen=True)
class RobotModel:
    """A loaded robot: its body id and joint indices in one PyBullet client."""

    body_id: int
    joint_indices: tuple[int, ...]  # (18,) leg-major: yaw, shoulder, elbow of legs 1..6
    lower_links: tuple[int, ...]  # (6,) link index of each leg's lower link (carries the foot)
    leg_of_link: tuple[int, ...] = field(repr=False)  # link index -> leg 0..5, -1 for chassis


def load_robot(
    client,
    geometry: RobotGeometry = RobotGeometry(),
    base_position=(0.0, 0.0, 0.5),
    base_yaw: float = 0.0,
    self_collision: bool = True,
) -> RobotModel:
    """Write the URDF to a temporary file, load it into ``client`` and return the model.

    Self-collision is on between links of different legs (a link never collides with its
    ancestors, so the chassis and each leg's own chain are excluded).
    """
    text = urdf_text(geometry)
    fd, path = tempfile.mkstemp(prefix="gaitgraph_hexapod_", suffix=".urdf")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        flags = client.URDF_USE_INERTIA_FROM_FILE
        if self_collision:
            flags |= (
                client.URDF_USE_SELF_COLLISION | client.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
            )
        orientation = client.getQuaternionFromEuler((0.0, 0.0, base_yaw))
        body = client.loadURDF(path, list(base_position), orientation, flags=flags)
    finally:
        os.unlink(path)
    n = client.getNumJoints(body)
    names = {client.getJointInfo(body, j)[1].decode(): j for j in range(n)}
    joints = []
    lower = []
    for i in range(6):
        for kind in ("base", "shoulder", "elbow"):
            joints.append(names[f"leg{i + 1}_{kind}"])
        lower.append(names[f"leg{i + 1}_elbow"])  # a joint's child link has the joint's index
    leg_of_link = tuple(int(client.getJointInfo(body, j)[1].decode()[3]) - 1 for j in range(n))
    return RobotModel(
        body_id=body,
        joint_indices=tuple(joints),
        lower_links=tuple(lower),
        leg_of_link=leg_of_link,
    )
