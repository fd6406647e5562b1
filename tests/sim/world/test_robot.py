from __future__ import annotations

import math

import numpy as np
import pytest

from sim.world.client import SimSettings, make_client
from sim.world.kinematics import LegKinematics
from sim.world.robot import HEBI_LEG_OF, LEG_NAMES, RobotGeometry, load_robot, urdf_text


@pytest.fixture()
def client():
    c = make_client(SimSettings())
    yield c
    c.disconnect()


def test_urdf_has_18_revolute_joints_with_hebi_torque_limits(client):
    robot = load_robot(client)
    infos = [client.getJointInfo(robot.body_id, j) for j in robot.joint_indices]
    assert len(infos) == 18
    assert all(info[2] == client.JOINT_REVOLUTE for info in infos)
    efforts = np.array([info[10] for info in infos])
    np.testing.assert_allclose(efforts, np.tile([20.0, 38.0, 20.0], 6))


def test_masses_match_the_geometry_table(client):
    g = RobotGeometry()
    robot = load_robot(client, g)
    n = client.getNumJoints(robot.body_id)
    masses = [client.getDynamicsInfo(robot.body_id, link)[0] for link in range(-1, n)]
    assert masses[0] == pytest.approx(5.0)
    assert sum(masses) == pytest.approx(g.total_mass_kg)
    assert 18.0 <= g.total_mass_kg <= 22.0


@pytest.mark.parametrize("leg", range(6), ids=LEG_NAMES)
def test_legs_are_numbered_counter_clockwise_from_left_front(leg):
    g = RobotGeometry()
    mount = g.mount_xy[leg]
    expected_yaw = (30, 90, 150, -150, -90, -30)[leg]
    assert math.degrees(math.atan2(mount[1], mount[0])) == pytest.approx(expected_yaw)
    assert np.linalg.norm(mount) == pytest.approx(
        (0.2375, 0.1875, 0.2375)[leg % 3 if leg < 3 else 5 - leg]
    )
    side = LEG_NAMES[leg][0]
    assert (mount[1] > 0) == (side == "L")


def test_hebi_mapping_is_a_permutation_that_pairs_mount_angles():
    assert sorted(HEBI_LEG_OF) == [1, 2, 3, 4, 5, 6]
    hebi_angles = (30, -30, 90, -90, 150, -150)  # HEBI's Daisy kit, legs 1..6
    ours = RobotGeometry().mount_yaw_deg
    for our_leg, hebi_leg in enumerate(HEBI_LEG_OF):
        assert ours[our_leg] == hebi_angles[hebi_leg - 1]


def test_standing_footprint_is_about_1_1_m():
    feet = RobotGeometry().nominal_feet_xy
    extent = feet.max(axis=0) - feet.min(axis=0)
    assert np.all(np.abs(extent - 1.1) < 0.1), extent


def test_forward_kinematics_matches_pybullet_links(client):
    g = RobotGeometry()
    kin = LegKinematics(g)
    robot = load_robot(client, g, base_position=(0.0, 0.0, 1.0))
    rng = np.random.default_rng(3)
    q = rng.uniform(kin.lower * 0.8, kin.upper * 0.8)
    for j, angle in zip(robot.joint_indices, q.ravel(), strict=True):
        client.resetJointState(robot.body_id, j, float(angle))
    for leg, state in enumerate(client.getLinkStates(robot.body_id, list(robot.lower_links))):
        rot = np.asarray(client.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        foot_centre = np.asarray(state[4]) + rot @ np.array([g.lower_m, 0.0, 0.0])
        sole = kin.forward(q)[leg] + np.array([0.0, 0.0, 1.0 + g.foot_radius_m])
        np.testing.assert_allclose(foot_centre, sole, atol=1e-6)


def test_urdf_is_generated_from_the_table():
    text = urdf_text(RobotGeometry(upper_m=0.3))
    assert 'xyz="0.300000 0 0"' in text  # the elbow joint sits at the end of the upper link
    assert "mesh" not in text
