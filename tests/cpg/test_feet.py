from __future__ import annotations

import numpy as np
import pytest

from cpg import CPG, GaitParams, foot_targets

NOMINAL = np.array([[0.3, 0.3], [0.0, 0.4], [-0.3, 0.3], [-0.3, -0.3], [0.0, -0.4], [0.3, -0.3]])


def test_foot_targets_follow_the_oscillators():
    state = np.array([[0.1, 0.05], [-0.1, -0.05], [0.0, 0.0], [0.05, 0.2], [0.0, -0.2], [0.1, 0.0]])
    t = foot_targets(state, NOMINAL, 0.2)
    np.testing.assert_allclose(t[:, 0], NOMINAL[:, 0] + state[:, 0])
    np.testing.assert_allclose(t[:, 1], NOMINAL[:, 1])
    np.testing.assert_allclose(t[:, 2], [-0.15, -0.2, -0.2, 0.0, -0.2, -0.2])


def test_feet_stay_on_the_ground_in_stance_over_a_cycle():
    cpg = CPG(GaitParams.for_gait("tripod", b=0.1, h=0.2))
    lifted = np.zeros(6)
    for _ in range(240):
        z = cpg.advance(1.0 / 240.0)
        t = foot_targets(z, NOMINAL, cpg.params.h)
        assert np.all(t[:, 2] >= -0.2 - 1e-12) and np.all(t[:, 2] <= -0.1 + 1e-3)
        lifted += t[:, 2] > -0.2
        on_ground = z[:, 1] <= 0
        assert np.all(t[on_ground, 2] == -0.2)
    assert np.all((lifted > 100) & (lifted < 140))  # half of the period in swing


@pytest.mark.parametrize(
    "state,nominal,h,match",
    [
        (np.zeros((5, 2)), NOMINAL, 0.2, "state"),
        (np.zeros((6, 2)), NOMINAL[:, :1], 0.2, "nominal_feet_xy"),
        (np.zeros((6, 2)), NOMINAL, 0.0, "body_height"),
        (np.full((6, 2), np.nan), NOMINAL, 0.2, "state"),
    ],
    ids=["state-shape", "nominal-shape", "height", "nan-state"],
)
def test_bad_input_is_named(state, nominal, h, match):
    with pytest.raises(ValueError, match=match):
        foot_targets(state, nominal, h)
