from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.world.paths import (
    BUILTIN_PATHS,
    Path,
    PathFileError,
    build_builtin_path,
    builtin_path,
    crosstrack_samples,
    load_path_csv,
    reached_end,
    write_path_csv,
)

NUMBERS = pytest.mark.parametrize("number", BUILTIN_PATHS, ids=[f"path{n}" for n in BUILTIN_PATHS])


@NUMBERS
def test_shipped_csv_is_the_builders_output(number):
    shipped = builtin_path(number)
    built = build_builtin_path(number)
    assert shipped.xy.shape == built.xy.shape
    np.testing.assert_allclose(shipped.xy, built.xy, atol=1e-6, rtol=0)


@NUMBERS
def test_builtin_path_starts_at_origin_heading_x_with_dense_waypoints(number):
    path = builtin_path(number)
    np.testing.assert_allclose(path.xy[0], [0.0, 0.0], atol=1e-12)
    assert abs(path.start_heading()) < 0.02
    assert 6.0 <= path.length_m <= 8.0
    spacing = np.linalg.norm(np.diff(path.xy, axis=0), axis=1)
    assert spacing.max() <= 0.1 + 1e-9
    assert path.name == str(number)


def test_path1_is_a_gentle_s_curve():
    path = builtin_path(1)
    x, y = path.xy.T
    np.testing.assert_allclose(y, 0.75 * (1 - np.cos(np.pi * x / 6.0)), atol=1e-5)
    heading = np.unwrap(np.arctan2(np.diff(y), np.diff(x)))
    turn = np.diff(heading) / spacing_of(path)[1:]
    assert np.abs(turn).max() < 0.25  # gentle: radius > 4 m everywhere
    assert (
        turn[: len(turn) // 3].min() > 0 and turn[-len(turn) // 3 :].max() < 0
    )  # left, then right


def spacing_of(path: Path) -> np.ndarray:
    return np.linalg.norm(np.diff(path.xy, axis=0), axis=1)


def test_path2_is_an_arc_of_radius_2_5_then_a_straight():
    path = builtin_path(2)
    on_arc = path.xy[path.xy[:, 1] <= 2.5 + 1e-9]
    np.testing.assert_allclose(np.linalg.norm(on_arc - [0.0, 2.5], axis=1), 2.5, atol=1e-5)
    straight = path.xy[path.xy[:, 1] >= 2.5]
    np.testing.assert_allclose(straight[:, 0], 2.5, atol=1e-5)
    np.testing.assert_allclose(path.end, [2.5, 5.5], atol=1e-6)


def test_path3_has_abrupt_corners():
    path = builtin_path(3)
    for corner in ([2.5, 0.0], [2.5, 2.0]):
        assert np.min(np.linalg.norm(path.xy - corner, axis=1)) < 1e-9
    heading = np.arctan2(*np.diff(path.xy, axis=0).T[::-1])
    turns = np.abs(np.diff(heading))
    assert np.sum(turns > 1.5) == 2  # two ~90 deg turns at single waypoints


BAD_FILES = {
    "bad-header": ("a,b\n0,0\n1,0\n", "line 1", "header"),
    "one-point": ("x,y\n0,0\n", "at least 2 points", None),
    "empty": ("", "empty", None),
    "three-columns": ("x,y\n0,0\n1,0,3\n", "line 3", "two numbers"),
    "not-a-number": ("x,y\n0,0\n1,abc\n", "line 3", "two numbers"),
    "nan": ("x,y\n0,0\nnan,1\n", "line 3", "finite"),
    "inf": ("x,y\n0,0\n1,0\n2,inf\n", "line 4", "finite"),
    "repeat": ("x,y\n0,0\n1,0\n1,0\n2,0\n", "line 4", "repeats"),
}


@pytest.mark.parametrize("content, where, what", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_bad_csv_is_a_value_error_naming_file_and_line(tmp_path, content, where, what):
    file = tmp_path / "mine.csv"
    file.write_text(content)
    with pytest.raises(PathFileError) as info:
        load_path_csv(file)
    assert isinstance(info.value, ValueError)
    message = str(info.value)
    assert "mine.csv" in message and where in message
    if what:
        assert what in message


def test_missing_csv_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_path_csv(tmp_path / "absent.csv")


def test_csv_round_trip_with_blank_lines_and_spaces(tmp_path):
    file = tmp_path / "route.csv"
    file.write_text("x, y\n\n0, 0\n 1.5,0.25\n\n3,1\n")
    path = load_path_csv(file)
    assert path.name == "route"
    np.testing.assert_allclose(path.xy, [[0, 0], [1.5, 0.25], [3, 1]])
    out = tmp_path / "out.csv"
    write_path_csv(path, out)
    np.testing.assert_allclose(load_path_csv(out).xy, path.xy)


@pytest.mark.parametrize(
    "xy",
    [np.zeros((1, 2)), np.array([[0, 0], [0, 0]]), np.array([[0, 0], [np.nan, 1]]), np.zeros((3,))],
    ids=["one-point", "repeat", "nan", "wrong-shape"],
)
def test_path_rejects_bad_waypoints(xy):
    with pytest.raises(ValueError, match="path 'p'"):
        Path("p", xy)


def test_project_point_at_and_length_on_an_l_shape():
    path = Path("L", np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]))
    assert path.length_m == pytest.approx(3.0)
    assert path.project([1.0, 0.3]) == pytest.approx((0.3, 1.0))
    assert path.project([2.5, 0.5]) == pytest.approx((0.5, 2.5))
    assert path.project([-1.0, 0.0]) == pytest.approx((1.0, 0.0))
    np.testing.assert_allclose(path.point_at(2.5), [2.0, 0.5])
    np.testing.assert_allclose(path.point_at(-1.0), [0.0, 0.0])
    np.testing.assert_allclose(path.point_at(9.0), [2.0, 1.0])
    np.testing.assert_allclose(path.distances([[1.0, -0.2], [3.0, 1.0]]), [0.2, 1.0])


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-2.0, 8.0, allow_nan=False),
    st.floats(-2.0, 7.0, allow_nan=False),
    st.sampled_from(BUILTIN_PATHS),
)
def test_projection_is_the_closest_point(x, y, number):
    path = builtin_path(number)
    distance, s = path.project([x, y])
    assert np.linalg.norm(path.point_at(s) - [x, y]) == pytest.approx(distance, abs=1e-9)
    # No waypoint is closer than the projection.
    assert np.min(np.linalg.norm(path.xy - [x, y], axis=1)) >= distance - 1e-9


@NUMBERS
def test_mirror_is_an_involution(number):
    path = builtin_path(number)
    mirror = path.mirrored()
    np.testing.assert_allclose(mirror.xy[:, 1], -path.xy[:, 1])
    np.testing.assert_allclose(mirror.mirrored().xy, path.xy)
    assert mirror.start_heading() == pytest.approx(-path.start_heading())


def straight_trajectory(duration_s: float, offset_m: float, rate_hz: float = 10.0) -> np.ndarray:
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    return np.stack([t, 0.2 * t, np.full_like(t, offset_m), np.zeros_like(t)], axis=1)


def test_crosstrack_is_sampled_at_1hz_after_the_start():
    path = Path("line", np.array([[0.0, 0.0], [10.0, 0.0]]))
    samples = crosstrack_samples(path, straight_trajectory(10.5, 0.2))
    assert samples.shape == (10,)
    np.testing.assert_allclose(samples, 0.2)
    assert crosstrack_samples(path, straight_trajectory(10.5, 0.2), rate_hz=2.0).shape == (21,)


def test_crosstrack_interpolates_between_rows():
    path = Path("line", np.array([[0.0, 0.0], [10.0, 0.0]]))
    trajectory = np.array([[0.0, 0.0, 0.0, 0.0], [2.0, 0.4, 0.4, 0.0]])
    np.testing.assert_allclose(crosstrack_samples(path, trajectory), [0.2, 0.4])


def test_crosstrack_of_a_short_trajectory_is_its_last_pose():
    path = Path("line", np.array([[0.0, 0.0], [10.0, 0.0]]))
    np.testing.assert_allclose(crosstrack_samples(path, straight_trajectory(0.5, -0.3)), [0.3])


@pytest.mark.parametrize(
    "trajectory",
    [np.zeros((3, 3)), np.zeros((0, 4)), np.array([[1.0, 0, 0, 0], [0.0, 0, 0, 0]])],
    ids=["three-columns", "empty", "time-backwards"],
)
def test_crosstrack_rejects_bad_trajectories(trajectory):
    with pytest.raises(ValueError, match="trajectory"):
        crosstrack_samples(builtin_path(1), trajectory)


@NUMBERS
def test_reached_end_within_tolerance(number):
    path = builtin_path(number)
    end = path.end
    assert reached_end(path, end + [0.29, 0.0])
    assert not reached_end(path, end + [0.0, 0.31])
    assert reached_end(path, end + [0.0, 0.31], tolerance_m=0.4)
    assert not reached_end(path, path.xy[0])
    assert math.isclose(np.linalg.norm(end - path.xy[-1]), 0.0)
