"""One simulated world (client, terrain, robot, CPG driver) and the tick loop every run uses.

:class:`World` owns a PyBullet DIRECT client for its lifetime. :meth:`World.rebuild`
empties it (``resetSimulation``) and builds a terrain and the robot again, so an env's
``reset`` reuses the client instead of connecting anew; a rebuilt world behaves exactly
as a freshly connected one (tested in tests/sim/episodes/test_env.py).

:meth:`World.run` is *the* loop: it advances the physics to the next event (a record tick
at ``trajectory_rate_hz``, a scheduled parameter switch, the end of the chunk) and calls
``on_tick(step)`` at each record tick; ``on_tick`` returns a reason to stop (a string) or
None. The path-following env (:mod:`sim.episodes.env`) and the GA's fixed-parameter rollouts
(:mod:`sim.episodes.rollout`) both run through it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sim.control.gait import GaitDriver, MotorSettings
from sim.world.client import SimSettings, make_client
from sim.world.kinematics import LegKinematics
from sim.world.robot import RobotGeometry, load_robot

__all__ = ["SETTLE_S", "TIP_LIMIT_RAD", "World", "derived_seed", "tipped"]

TIP_LIMIT_RAD = math.radians(60.0)
SETTLE_S = 0.25  # the robot is placed and held still this long before t = 0


def derived_seed(seed: int, stream: int) -> int:
    """An independent 32-bit seed for one random stream of a run (SeedSequence)."""
    return int(np.random.SeedSequence([int(seed), stream]).generate_state(1)[0])


def tipped(rpy) -> bool:
    """Roll or pitch beyond 60 degrees."""
    return abs(rpy[0]) > TIP_LIMIT_RAD or abs(rpy[1]) > TIP_LIMIT_RAD


class World:
    """Client + terrain + robot + driver, rebuilt per episode, the client kept.

    ``control_period_steps``: physics steps per CPG/IK update (1 = every step).
    """

    def __init__(
        self,
        sim: SimSettings = SimSettings(),
        motor: MotorSettings = MotorSettings(),
        geometry: RobotGeometry = RobotGeometry(),
        cpg_config=None,
        control_period_steps: int = 1,
    ) -> None:
        import cpg

        self.cpg_module = cpg
        self.cpg_config = cpg_config if cpg_config is not None else cpg.CPGConfig()
        self.sim, self.motor, self.geometry = sim, motor, geometry
        self.dt = sim.time_step_s
        self.kinematics = LegKinematics(geometry)
        self.control_period_steps = int(control_period_steps)
        self.client = make_client(sim)
        self._fresh = True
        self.terrain = None
        self.bodies: list[int] = []
        self.robot = None
        self.driver: GaitDriver | None = None
        self.torque_scale = 1.0  # weak-actuator faults multiply the motors' limits by this
        self.steps = 0  # physics steps since start()
        self.command_log: list | None = None  # handed to every driver (benchmarks/bench_sim.py)

    def rebuild(self, terrain) -> None:
        """Empty the client and build ``terrain`` (a :class:`sim.world.terrain.Terrain`) and the
        robot."""
        c = self.client
        if not self._fresh:
            c.resetSimulation()
            c.setGravity(0.0, 0.0, -self.sim.gravity_m_s2)
            c.setTimeStep(self.sim.time_step_s)
            c.setPhysicsEngineParameter(
                numSolverIterations=int(self.sim.solver_iterations),
                deterministicOverlappingPairs=1,
            )
        self._fresh = False
        self.terrain = terrain
        self.bodies = list(terrain.build(c))
        self.robot = load_robot(c, self.geometry)
        self.driver = None

    def start(self, params, formulation: str, xy, yaw: float, settle: bool = True) -> None:
        """A new CPG on its limit cycle, the robot placed at ``xy``/``yaw`` and settled
        (``settle=False``: not yet; :meth:`settle` then does it)."""
        cpg = self.cpg_module.CPG(params, formulation, self.cpg_config)
        motor = self.motor
        if self.torque_scale != 1.0:
            from dataclasses import replace

            motor = replace(motor, torque_scale=motor.torque_scale * self.torque_scale)
        self.driver = GaitDriver(
            self.client, self.robot, self.kinematics, cpg,
            self.dt * self.control_period_steps, motor, terrain_bodies=tuple(self.bodies),
        )  # fmt: skip
        self.driver.command_log = self.command_log
        self.driver.place(xy, yaw)
        if settle:
            self.settle()
        self.steps = 0

    def settle(self) -> None:
        """Hold the placed robot still for :data:`SETTLE_S` (physics steps, not counted)."""
        self.driver.hold(int(round(SETTLE_S / self.dt)))

    def switch(self, params, formulation: str) -> None:
        """New parameters, keeping the oscillator state (a new formulation: a new CPG)."""
        driver = self.driver
        if formulation != driver.cpg.formulation:
            driver.cpg = self.cpg_module.CPG(
                params, formulation, self.cpg_config, state=driver.cpg.state
            )
        elif params != driver.cpg.params:
            driver.cpg.set_params(params)

    def pose(self) -> tuple[np.ndarray, tuple[float, float, float]]:
        """(base position (3,) m, (roll, pitch, yaw) rad)."""
        c = self.client
        position, orientation = c.getBasePositionAndOrientation(self.robot.body_id)
        return np.asarray(position), c.getEulerFromQuaternion(orientation)

    def advance(self, steps: int) -> None:
        """``steps`` physics steps; the CPG/IK is updated every control_period_steps."""
        driver, k = self.driver, self.control_period_steps
        if k == 1:
            driver.run(steps)
            self.steps += steps
            return
        for _ in range(steps):
            if self.steps % k == 0:
                driver.step()
            else:
                driver.physics_step()
            self.steps += 1

    def run(
        self,
        steps: int,
        record_every: int,
        on_tick: Callable[[int], str | None],
        switches: list | None = None,
        final_tick: bool = False,
    ) -> str | None:
        """Advance ``steps`` physics steps (the one loop; see the module doc).

        ``switches``: a list of (step, params, formulation), sorted by step, applied (and
        removed) when ``self.steps`` reaches them. ``final_tick``: also tick at the last
        step when it is not a record step (the end of an episode). Returns the first
        reason ``on_tick`` gave, or None when the steps ran out.
        """
        end = self.steps + int(steps)
        pending = switches if switches is not None else []
        while self.steps < end:
            next_tick = (self.steps // record_every + 1) * record_every
            target = min(next_tick, end, *(p[0] for p in pending[:1]))
            if target > self.steps:
                self.advance(target - self.steps)
            while pending and pending[0][0] <= self.steps:
                _, params, formulation = pending.pop(0)
                self.switch(params, formulation)
            if self.steps % record_every == 0 or (final_tick and self.steps == end):
                reason = on_tick(self.steps)
                if reason is not None:
                    return reason
        return None

    def close(self) -> None:
        try:
            self.client.disconnect()
        except Exception:  # noqa: BLE001 - a dead client is already closed
            pass
