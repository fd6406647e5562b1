from __future__ import annotations

import numpy as np
import pytest

from cpg import GaitParams
from sim.control.controllers import (
    BaselineController,
    FixedController,
    Observation,
    baseline_steering,
    controller_names,
    make_controller,
)


def _obs(curvature: float) -> Observation:
    return Observation(0.0, (0.0, 0.0, 0.0), 0.0, curvature, None, None, "proposed")


@pytest.mark.parametrize(
    "curvature, a1, a2",
    [(0.0, 0.125, 0.125), (0.53, 0.05, 0.15), (5.0, 0.05, 0.15), (-0.53, 0.15, 0.05)],
    ids=["straight", "full-left", "beyond-left", "full-right"],
)
def test_baseline_step_lengths(curvature, a1, a2):
    params = BaselineController().act(_obs(curvature)).params
    assert (params.a1, params.a2) == pytest.approx((a1, a2))
    assert (params.d, params.b, params.h) == (2.0, 0.2, 0.2)
    tripod = GaitParams.for_gait("tripod")
    np.testing.assert_allclose(params.offsets, tripod.offsets)


def test_baseline_steering_is_monotone_and_clamped():
    kappas = np.linspace(-2.0, 2.0, 81)
    betas = np.array([baseline_steering(k, 0.53) for k in kappas])
    assert np.all(np.diff(betas) <= 0)
    assert betas.min() == 0.0 and betas.max() == 1.0
    assert baseline_steering(0.0, 0.53) == 0.5
    lengths = np.array([BaselineController().step_lengths(k) for k in kappas])
    assert lengths.min() >= 0.05 and lengths.max() <= 0.15
    assert np.all(np.diff(lengths[:, 1] - lengths[:, 0]) >= -1e-12)  # more left -> a2 - a1 grows


def test_fixed_controller_executes_its_parameters():
    params = GaitParams.for_gait("wave", a1=0.075, a2=0.1)
    controller = make_controller(
        "fixed", {"params": params.as_assignment(), "formulation": "legacy"}
    )
    assert isinstance(controller, FixedController)
    assert controller.act(_obs(0.3)).params == params
    assert controller.formulation == "legacy"


def test_registry_rejects_unknown_names_listing_the_known_ones():
    assert {"baseline", "fixed"} <= set(controller_names())
    with pytest.raises(ValueError, match="baseline"):
        make_controller("pid")


def test_fixed_controller_needs_params():
    with pytest.raises(ValueError, match="params"):
        make_controller("fixed")


def test_every_registered_controller_resolves_to_a_factory():
    # a typo in a registry entry raises instead of dropping the controller from the list
    from sim.control.controllers import CONTROLLERS, _resolve

    assert (
        set(controller_names()) == set(CONTROLLERS) == {"baseline", "fixed", "kent2021", "proposed"}
    )
    assert all(callable(_resolve(name)) for name in CONTROLLERS)
