"""The curvature feedback of the inference controllers (sim.control.curvature_feedback)."""

from __future__ import annotations

import math

import pytest

from sim.control.curvature_feedback import CurvatureFeedback, CurvatureFeedbackConfig


def _arc_pose(curvature: float, distance: float) -> tuple[float, float, float]:
    """Pose after walking ``distance`` m from the origin (facing +x) at ``curvature``."""
    if abs(curvature) < 1e-12:
        return (distance, 0.0, 0.0)
    heading = curvature * distance
    return (math.sin(heading) / curvature, (1 - math.cos(heading)) / curvature, heading)


def test_a_robot_that_walks_what_it_is_asked_keeps_a_zero_bias():
    fb = CurvatureFeedback()
    assert fb.query((0.0, 0.0, 0.0), 0.4) == pytest.approx(0.4)
    # The distance is the chord between the two poses: 0.2 % short of the 0.5 m arc here.
    assert fb.query(_arc_pose(0.4, 0.5), 0.4) == pytest.approx(0.4, abs=1e-3)
    assert fb.bias_per_m == pytest.approx(0.0, abs=1e-3)


def test_a_gait_that_under_turns_is_asked_for_more_until_the_clip():
    fb = CurvatureFeedback(CurvatureFeedbackConfig(gain=0.5, max_bias_per_m=0.6))
    pose = (0.0, 0.0, 0.0)
    fb.query(pose, 0.3)
    queries = []
    for step in range(1, 6):
        # The robot walks straight whatever it is asked: 0.3 1/m short every time.
        queries.append(fb.query((0.5 * step, 0.0, 0.0), 0.3))
    assert queries[0] == pytest.approx(0.3 + 0.15)
    assert queries[1] == pytest.approx(0.3 + 0.30)
    assert queries[-1] == pytest.approx(0.3 + 0.6)  # anti-windup
    assert all(b >= a for a, b in zip(queries, queries[1:]))


def test_an_over_turning_gait_is_asked_for_less_and_the_sign_may_flip():
    fb = CurvatureFeedback()
    fb.query((0.0, 0.0, 0.0), 0.1)
    q = fb.query(_arc_pose(0.5, 0.5), 0.1)  # walked 0.5 for 0.1 asked
    assert q == pytest.approx(0.1 - 0.5 * 0.4, abs=5e-3)
    assert q < 0


def test_standing_still_or_zero_gain_leaves_the_bias_alone():
    fb = CurvatureFeedback()
    fb.query((1.0, 1.0, 0.3), 0.5)
    assert fb.query((1.0, 1.01, 0.9), 0.5) == pytest.approx(0.5)  # moved < 5 cm
    off = CurvatureFeedback(CurvatureFeedbackConfig(gain=0.0))
    off.query((0.0, 0.0, 0.0), 0.5)
    assert off.query((1.0, 0.0, 0.0), 0.5) == 0.5


def test_the_yaw_change_is_wrapped():
    fb = CurvatureFeedback()
    fb.query((0.0, 0.0, math.pi - 0.05), 0.0)
    fb.query((0.0, 0.5, -math.pi + 0.05), 0.0)  # turned +0.1 rad across the +-pi seam
    assert fb.bias_per_m == pytest.approx(0.5 * (0.0 - 0.1 / 0.5))


@pytest.mark.parametrize("field", ["gain", "max_bias_per_m", "min_distance_m"])
def test_bad_settings_name_the_field(field):
    with pytest.raises(ValueError, match=field):
        CurvatureFeedbackConfig(**{field: -1.0})
