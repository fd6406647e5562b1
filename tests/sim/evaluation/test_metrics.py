from __future__ import annotations

import math

import numpy as np
import pytest

from sim.evaluation.metrics import (
    GRAVITY_MPS2,
    distance_walked_m,
    episode_metrics,
    mechanical_work_j,
)
from sim.world.robot import RobotGeometry

MASS = RobotGeometry().total_mass_kg


def short_record(success: bool, **extra) -> dict:
    # 0.5 s at 10 Hz: 0.1 m along x, then 0.3 m along y (a 3-4-5 step), then standing
    trajectory = [
        [0.0, 0.0, 0.0, 0.0],
        [0.1, 0.1, 0.0, 0.0],
        [0.2, 0.1, 0.3, 0.0],
        [0.3, 0.1, 0.3, 0.0],
        [0.4, 0.4, 0.7, 0.0],
        [0.5, 0.4, 0.7, 0.0],
    ]
    return {"trajectory": trajectory, "success": success, **extra}


def test_metrics_against_a_hand_computation():
    record = short_record(True, energy_J=12.0, chassis_contact_fraction=0.25)
    m = episode_metrics(record, MASS)
    distance = 0.1 + 0.3 + 0.5  # the last move is (0.3, 0.4)
    assert m.distance_m == pytest.approx(distance)
    assert m.time_to_goal_s == pytest.approx(0.5)
    assert m.mean_speed_mps == pytest.approx(distance / 0.5)
    assert m.cost_of_transport == pytest.approx(12.0 / (MASS * 9.81 * distance))
    assert m.chassis_contact_fraction == 0.25
    assert GRAVITY_MPS2 == 9.81 and MASS == pytest.approx(5.0 + 6 * 2.5)


def test_failed_episode_has_no_time_to_goal_and_unrecorded_values_are_null():
    m = episode_metrics(short_record(False), MASS)
    assert m.time_to_goal_s is None
    assert m.cost_of_transport is None  # no energy recorded
    assert m.chassis_contact_fraction is None
    assert m.mean_speed_mps == pytest.approx(0.9 / 0.5)


def test_cost_of_transport_of_a_robot_that_did_not_move_is_null():
    still = {
        "trajectory": [[0.1 * k, 1.0, 2.0 + 1e-4 * (k % 2), 0.3] for k in range(100)],
        "success": False,
        "energy_J": 40.0,
    }
    m = episode_metrics(still, MASS)
    assert m.distance_m < 0.1
    assert m.cost_of_transport is None  # not a division by (nearly) zero
    one_row = episode_metrics({"trajectory": [[0.0, 0.0, 0.0, 0.0]], "success": False}, MASS)
    assert one_row.distance_m == 0.0 and one_row.mean_speed_mps is None


def test_mechanical_work_is_the_sum_of_absolute_power():
    tau = np.array([[1.0, -2.0], [0.5, 3.0]])
    omega = np.array([[2.0, 1.0], [-4.0, -1.0]])
    # |2| + |-2| + |-2| + |-3| = 9 W summed over steps, times dt
    assert mechanical_work_j(tau, omega, 0.01) == pytest.approx(0.09)
    with pytest.raises(ValueError, match="velocities_rad_s"):
        mechanical_work_j(tau, omega[:1], 0.01)
    with pytest.raises(ValueError, match="dt_s"):
        mechanical_work_j(tau, omega, 0.0)


def test_bad_records_name_the_field():
    with pytest.raises(ValueError, match="trajectory"):
        episode_metrics({"success": True}, MASS)
    with pytest.raises(ValueError, match="mass_kg"):
        episode_metrics(short_record(True), 0.0)
    with pytest.raises(ValueError, match="trajectory"):
        episode_metrics({"trajectory": [[0, math.nan, 0, 0]], "success": True}, MASS)
    assert distance_walked_m(np.zeros((0, 4))) == 0.0
