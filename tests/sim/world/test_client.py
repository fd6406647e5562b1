from __future__ import annotations

import numpy as np
import pytest

from cpg import CPG, GaitParams
from sim.control.gait import GaitDriver
from sim.world.client import SimSettings, make_client
from sim.world.kinematics import LegKinematics
from sim.world.robot import load_robot
from sim.world.terrain import TerrainConfig, make_terrain


def _max_penetration_m(terrain: TerrainConfig, seconds: float) -> tuple[float, float]:
    settings = SimSettings()
    client = make_client(settings)
    bodies = make_terrain(terrain).build(client)
    robot = load_robot(client)
    params = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.2, h=0.2)
    driver = GaitDriver(
        client, robot, LegKinematics(), CPG(params), settings.time_step_s, terrain_bodies=bodies
    )
    driver.place((0.0, 0.0), 0.0)
    driver.hold(60)
    worst = 0.0
    for _ in range(int(seconds / settings.time_step_s)):
        driver.step()
        for contact in client.getContactPoints(bodyA=robot.body_id):
            if contact[2] != robot.body_id:
                worst = max(worst, -contact[8])
    x = client.getBasePositionAndOrientation(robot.body_id)[0][0]
    client.disconnect()
    return worst, x


@pytest.mark.parametrize(
    "terrain",
    [
        TerrainConfig(),
        TerrainConfig(kind="obstacles", obstacle_height_m=0.1, intensity_per_m2=3.0, seed=1),
    ],
    ids=["flat", "obstacles-0.1m"],
)
def test_default_settings_keep_contact_penetration_within_5_mm(terrain):
    worst, x = _max_penetration_m(terrain, seconds=5.0)
    assert worst <= 0.005
    assert x > 1.0  # it walked (over the obstacles) while being measured


def test_make_client_keeps_stdout_clean(capfd):
    client = make_client(SimSettings())
    client.disconnect()
    assert capfd.readouterr().out == ""


@pytest.mark.parametrize(
    "kwargs", [{"time_step_s": 0.0}, {"solver_iterations": 0}], ids=["time-step", "iterations"]
)
def test_bad_settings_are_rejected(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        SimSettings(**kwargs)


def test_settings_reach_the_engine():
    client = make_client(SimSettings(time_step_s=1 / 120, solver_iterations=7))
    params = client.getPhysicsEngineParameters()
    client.disconnect()
    assert params["fixedTimeStep"] == pytest.approx(1 / 120)
    assert params["numSolverIterations"] == 7
    assert np.isclose(params["gravityAccelerationZ"], -9.81)
