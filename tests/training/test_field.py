from __future__ import annotations

import numpy as np
import pytest

from training.field import field, line_integral, phi, robot_to_field, unit_field
from training.fitness import FitnessWeights, penalised_fitness, rollout_fitness


def _eq7_direct(x, y, c):
    """Eq. 7 exactly as printed (c > 0 only)."""
    p = c * c * x * x + (c * y - 1.0) ** 2
    dpx, dpy = 2 * c * c * x, 2 * c * (c * y - 1.0)
    wx, wy = (1 - p) * dpx, (1 - p) * dpy
    return np.stack([dpy + wx / (2 * c), -dpx + wy / (2 * c)], axis=-1)


@pytest.mark.parametrize("c", [0.2, 0.286, 0.4, 1.0])
def test_field_has_the_direction_of_eq7(c):
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-4, 4, size=(2, 200))
    f = field(x, y, c)
    direct = _eq7_direct(x, y, c)
    np.testing.assert_allclose(f * 2 * c, direct, rtol=1e-9, atol=1e-9)


def test_c_zero_limit_is_minus_one_minus_y():
    x, y = np.meshgrid(np.linspace(-3, 3, 7), np.linspace(-2, 2, 5))
    f = field(x, y, 0.0)
    np.testing.assert_allclose(f[..., 0], -1.0)
    np.testing.assert_allclose(f[..., 1], -y)
    # and it is the limit of the c > 0 field
    np.testing.assert_allclose(field(x, y, 1e-7), f, atol=1e-5)


def test_circle_is_phi_one_and_field_is_tangent_there():
    c = 0.4
    t = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    x, y = np.cos(t) / c, 1 / c + np.sin(t) / c
    np.testing.assert_allclose(phi(x, y, c), 1.0, atol=1e-12)
    f = unit_field(x, y, c)
    radial = np.stack([x, y - 1 / c], axis=-1) * c
    np.testing.assert_allclose(np.sum(f * radial, axis=-1), 0.0, atol=1e-12)


def _left_arc(curvature, length, n=400):
    s = np.linspace(0.0, length, n)
    if curvature == 0:
        return np.stack([s, np.zeros_like(s)], axis=-1)
    r = 1.0 / curvature
    return np.stack([r * np.sin(s / r), r * (1 - np.cos(s / r))], axis=-1)


@pytest.mark.parametrize("c", [0.0, 0.2, 0.4, 1.0])
def test_ideal_path_scores_highest_among_perturbed_paths(c):
    length = 3.0
    ideal = rollout_fitness(_left_arc(c, length), c, False, 0.0)
    assert ideal == pytest.approx(length, rel=1e-3)
    # Perturbations of equal arc length (the same gait speed over the same time): other
    # curvatures, a start heading off by a few degrees, and the turn the wrong way.
    others = [_left_arc(c + dc, length) for dc in (-0.15, 0.1, 0.3) if c + dc >= 0]
    for yaw in (-0.2, 0.2):
        rot = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
        others.append(_left_arc(c, length) @ rot)
    others.append(_left_arc(c, length)[:, ::-1] * [1, -1])  # heading 90° to the right
    for path in others:
        assert rollout_fitness(path, c, False, 0.0) < ideal


def test_right_turn_scores_below_left_turn_for_positive_curvature():
    c = 0.4
    left = _left_arc(c, 3.0)
    right = left * [1, -1]
    assert rollout_fitness(left, c, False, 0.0) > rollout_fitness(right, c, False, 0.0)


def test_going_backwards_scores_negative():
    back = _left_arc(0.0, 2.0) * [-1, 1]
    assert rollout_fitness(back, 0.0, False, 0.0) == pytest.approx(-2.0)


def test_penalties_apply_exactly_as_stated():
    base = 2.0
    assert penalised_fitness(base, False, 0.0) == base
    assert penalised_fitness(base, True, 0.0) == pytest.approx(0.75 * base)
    assert penalised_fitness(base, False, 0.5) == pytest.approx(0.5 * base)
    assert penalised_fitness(base, True, 0.25) == pytest.approx(0.75 * 0.75 * base)
    assert penalised_fitness(base, False, 1.0) == 0.0
    no_chassis = FitnessWeights(chassis_contact_penalised=False)
    assert penalised_fitness(base, False, 0.5, no_chassis) == base


@pytest.mark.parametrize("frac", [-0.1, 1.5, float("nan")])
def test_bad_contact_fraction_is_rejected(frac):
    with pytest.raises(ValueError, match="chassis_contact_fraction"):
        penalised_fitness(1.0, False, frac)


@pytest.mark.parametrize("c", [-0.1, float("inf"), float("nan")])
def test_bad_curvature_is_rejected(c):
    with pytest.raises(ValueError, match="curvature"):
        field(0.0, 0.0, c)


def test_bad_path_is_rejected():
    with pytest.raises(ValueError, match="path_xy"):
        line_integral(np.zeros((3, 3)), 0.4)
    with pytest.raises(ValueError, match="path_xy"):
        line_integral(np.array([[0, 0], [np.nan, 1]]), 0.4)


def test_robot_to_field_maps_heading_to_field_at_origin():
    heading = robot_to_field(np.array([[1.0, 0.0]]))[0]
    np.testing.assert_allclose(heading, unit_field(0.0, 0.0, 0.4))
