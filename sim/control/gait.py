"""Gait -> joints: CPG state -> six foot targets -> IK -> position control, every physics step.

Every step :meth:`GaitDriver.step` advances the CPG by one physics step, turns the
oscillator state into foot targets in the body frame (``cpg.foot_targets``'s rule:
``(nominal_x + x, nominal_y, -h + max(y, 0))``), solves the leg IK, sends the joint
targets to PyBullet's position motors (torque-limited to the HEBI-like limits of
:class:`sim.world.robot.RobotGeometry`), steps the physics and accounts the contacts:

=========================  ====================================================
counter                    meaning
=========================  ====================================================
``steps``                  physics steps taken
``self_contact_steps``     steps with any contact between links of two legs
``chassis_contact_steps``  steps with any contact between chassis and terrain
``energy_J``               mechanical work of the motors, sum over joints and
                           steps of abs(torque * joint velocity) * dt, J
=========================  ====================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.control.control_step import ControlKernel
from sim.world.kinematics import LegKinematics, oscillators_to_joints
from sim.world.robot import RobotModel

__all__ = ["ContactStats", "GaitDriver", "MotorSettings"]


@dataclass(frozen=True)
class MotorSettings:
    """Joint position control (PyBullet ``POSITION_CONTROL``).

    ================  ===================================================  =======
    field             meaning                                              default
    ================  ===================================================  =======
    position_gain     PyBullet's position gain kp (dimensionless)          0.3
    velocity_gain     PyBullet's velocity gain kd (dimensionless)          1.0
    torque_scale      factor on every torque limit (weakened actuators)    1.0
    ================  ===================================================  =======
    """

    position_gain: float = 0.3
    velocity_gain: float = 1.0
    torque_scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.position_gain > 0 or not self.velocity_gain >= 0:
            raise ValueError("MotorSettings: position_gain must be > 0 and velocity_gain >= 0")
        if not self.torque_scale > 0:
            raise ValueError("MotorSettings.torque_scale must be > 0")


@dataclass
class ContactStats:
    """Per-step contact counters of a run (see the module table)."""

    steps: int = 0
    self_contact_steps: int = 0
    chassis_contact_steps: int = 0
    energy_J: float = 0.0

    @property
    def any_self_contact(self) -> bool:
        return self.self_contact_steps > 0

    @property
    def chassis_contact_fraction(self) -> float:
        return self.chassis_contact_steps / self.steps if self.steps else 0.0

    def as_dict(self) -> dict:
        return {
            "steps": self.steps,
            "self_contact_steps": self.self_contact_steps,
            "chassis_contact_steps": self.chassis_contact_steps,
            "any_self_contact": self.any_self_contact,
            "chassis_contact_fraction": self.chassis_contact_fraction,
            "energy_J": self.energy_J,
        }


class GaitDriver:
    """Drives one robot in one client from a :class:`cpg.CPG` (its state is advanced in
    place by the compiled :class:`sim.control.control_step.ControlKernel`)."""

    def __init__(
        self,
        client,
        robot: RobotModel,
        kinematics: LegKinematics,
        cpg,
        time_step_s: float,  # CPG advance per step() call, s
        motor: MotorSettings = MotorSettings(),
        terrain_bodies: tuple[int, ...] = (),
    ) -> None:
        self.client = client
        self.robot = robot
        self.kinematics = kinematics
        self.cpg = cpg
        self.dt = float(time_step_s)
        self.motor = motor
        self.terrain_bodies = tuple(terrain_bodies)
        self.contacts = ContactStats()
        self._joint_offsets = np.zeros(18)
        self._has_offsets = False
        self._targets = np.empty(18)
        self._body = robot.body_id
        self._joints = list(robot.joint_indices)
        self._forces = (kinematics.geometry.torque_limits * motor.torque_scale).tolist()
        self._kp = [motor.position_gain] * 18
        self._kd = [motor.velocity_gain] * 18
        self._zeros = [0.0] * 18  # target velocities: PyBullet's default, passed positionally
        self._position_control = client.POSITION_CONTROL
        # the module functions with this client's id skip BulletClient's per-call wrapper
        # (a measurable share of a 1/240 s step); it is still this one client
        import pybullet

        self._cid = client._client
        self._set_motors = pybullet.setJointMotorControlArray
        self._contacts = pybullet.getContactPoints
        self._joint_states = pybullet.getJointStates
        self._step_simulation = pybullet.stepSimulation
        self._physics_dt = float(client.getPhysicsEngineParameters()["fixedTimeStep"])
        self._kernel = ControlKernel(kinematics, self.dt)
        self.command_log: list | None = None  # if a list: every step's (18,) targets (benchmarks)

    @property
    def joint_offsets(self) -> np.ndarray:
        """(18,) offsets added to every joint target (encoder drift), rad (a copy)."""
        return self._joint_offsets.copy()

    @joint_offsets.setter
    def joint_offsets(self, value) -> None:
        offsets = np.asarray(value, dtype=float).reshape(18)
        self._joint_offsets = offsets.copy()
        self._has_offsets = bool(np.any(offsets != 0.0))

    def joint_targets(self) -> np.ndarray:
        """(18,) joint targets of the current CPG state, rad (a view, overwritten next step)."""
        cpg = self.cpg
        oscillators_to_joints(self.kinematics, cpg.state, cpg.params.h, self._targets)
        if self._has_offsets:
            self._targets += self._joint_offsets
        return self._targets

    def place(self, position_xy, yaw: float) -> None:
        """Put the robot at rest at ``position_xy`` facing ``yaw``, legs at the CPG's targets,
        soles on z = 0 (on flat ground), joints and base at rest."""
        c = self.client
        q = self.joint_targets()
        for j, angle in zip(self._joints, q, strict=True):
            c.resetJointState(self._body, j, float(angle), 0.0)
        height = float(self.cpg.params.h) + 0.005
        orientation = c.getQuaternionFromEuler((0.0, 0.0, float(yaw)))
        c.resetBasePositionAndOrientation(
            self._body, [float(position_xy[0]), float(position_xy[1]), height], orientation
        )
        c.resetBaseVelocity(self._body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.command()

    def command(self) -> None:
        """Send the current targets to the motors (no physics step, no CPG step)."""
        self._set_motors(*self.motor_arguments(self.joint_targets().tolist()))

    def motor_arguments(self, targets: list) -> tuple:
        """The positional arguments of ``pybullet.setJointMotorControlArray`` that send the
        (18,) ``targets`` (rad) with this driver's torque limits and gains (target velocity
        0, PyBullet's default; benchmarks/bench_sim.py replays commands with these)."""
        return (
            self._body, self._joints, self._position_control, targets, self._zeros,
            self._forces, self._kp, self._kd, self._cid,
        )  # fmt: skip

    def hold(self, steps: int) -> None:
        """Step the physics ``steps`` times holding the current targets (settling); the
        contacts of these steps are not counted."""
        self.command()
        step_simulation, cid = self._step_simulation, self._cid
        for _ in range(int(steps)):
            step_simulation(cid)

    def step(self) -> None:
        """One control + physics step (CPG advance, IK, motors, physics, contact accounting)."""
        self.run(1)

    def run(self, steps: int) -> None:
        """``steps`` control + physics steps: per step one compiled call (CPG advance, foot
        targets, IK, offsets), one motor command, the physics step and the accounting of
        :meth:`count_contacts` (inlined: this loop is the simulator's hot path; PyBullet's
        functions take positional arguments, which they parse faster than keywords)."""
        cpg, offsets, targets, dt = self.cpg, self._joint_offsets, self._targets, self.dt
        control, packed = self._kernel.bound(cpg)
        z, time_s = cpg._state, cpg.time_s  # the state advances in place
        body, joints, mode, cid = self._body, self._joints, self._position_control, self._cid
        zeros, forces, kp, kd, log = self._zeros, self._forces, self._kp, self._kd, self.command_log
        set_motors, step_simulation = self._set_motors, self._step_simulation
        contacts, joint_states = self._contacts, self._joint_states
        work = self_steps = chassis_steps = 0
        n = int(steps)
        try:
            for _ in range(n):
                time_s += dt
                if not control(z, packed, offsets, targets):
                    self._diverged(z)
                set_motors(body, joints, mode, targets.tolist(), zeros, forces, kp, kd, cid)
                step_simulation(cid)
                for _, velocity, _, torque in joint_states(body, joints, cid):
                    work += abs(velocity * torque)
                if contacts(body, body, -2, -2, cid):  # bodyA, bodyB, linkIndexA, linkIndexB
                    self_steps += 1
                if contacts(body, -1, -1, -2, cid):  # the chassis (link -1) with anything
                    chassis_steps += 1
                if log is not None:
                    log.append(targets.copy())
        finally:
            cpg.time_s = time_s
        stats = self.contacts
        stats.steps += n
        stats.self_contact_steps += self_steps
        stats.chassis_contact_steps += chassis_steps
        stats.energy_J += work * self._physics_dt

    def _diverged(self, z: np.ndarray) -> None:
        from cpg import CPGDivergenceError

        z[:] = np.nan
        raise CPGDivergenceError(f"CPG state diverged under {self.cpg.params!r}")

    def physics_step(self) -> None:
        """A physics step holding the last motor targets (control_period_steps > 1)."""
        self._step_simulation(self._cid)
        self.count_contacts()

    def count_contacts(self) -> None:
        """Account the contacts and the motors' work of the physics step just taken."""
        contacts, body, cid = self._contacts, self._body, self._cid
        stats = self.contacts
        stats.steps += 1
        power = 0.0
        for _, velocity, _, torque in self._joint_states(body, self._joints, cid):
            power += abs(velocity * torque)
        stats.energy_J += power * self._physics_dt
        if contacts(body, body, -2, -2, cid):  # bodyA, bodyB, linkIndexA, linkIndexB
            stats.self_contact_steps += 1
        # the chassis never collides with its own legs (they are its descendants), so any
        # contact of link -1 is with the terrain (or another body placed in the world)
        if contacts(body, -1, -1, -2, cid):
            stats.chassis_contact_steps += 1
