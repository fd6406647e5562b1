from __future__ import annotations

import math

import numpy as np
import pytest

from cpg import CPG, CPGConfig, CPGDivergenceError, GaitParams, integrate


def test_default_state_is_on_the_cycles_at_the_gait_phases():
    p = GaitParams.for_gait("wave", a1=0.05, a2=0.15, b=0.2)
    cpg = CPG(p)
    np.testing.assert_allclose(np.exp(1j * cpg.phases()), np.exp(1j * p.offsets), atol=1e-12)
    assert cpg.is_stable()
    assert cpg.state.shape == (6, 2)


def test_default_d8_state_is_at_the_gait_uniform_phases_and_stable():
    p = GaitParams.for_gait("ripple", d=8.0, a1=0.05, a2=0.15, b=0.2)
    cpg = CPG(p)
    np.testing.assert_allclose(np.exp(1j * cpg.uniform_phases()), np.exp(1j * p.offsets), atol=1e-6)
    assert cpg.is_stable()
    # Eq. 2's theta of the same state is not at the offsets (rectangle: theta != psi)
    assert np.abs(np.angle(np.exp(1j * (cpg.phases() - p.offsets)))).max() > 0.3
    for _ in range(240):
        cpg.advance(1.0 / 240.0)
        assert cpg.is_stable()


def test_advance_sub_steps_like_integrate_and_keeps_time():
    p = GaitParams.for_gait("ripple")
    z0 = np.random.default_rng(5).uniform(-0.1, 0.1, (6, 2))
    cpg = CPG(p, state=z0)
    for _ in range(24):
        cpg.advance(1.0 / 240.0)
    expected, _ = integrate(z0, [p], 0.1)
    np.testing.assert_allclose(cpg.state, expected[0], atol=1e-9)
    assert math.isclose(cpg.time_s, 0.1)
    coarse = CPG(p, state=z0)
    coarse.advance(0.1)  # one call, 24 sub-steps of 1/240 s
    np.testing.assert_allclose(coarse.state, expected[0], atol=1e-12)


@pytest.mark.parametrize("formulation", ["proposed", "legacy"])
@pytest.mark.parametrize("d", [2.0, 8.0, 3.5])
def test_compiled_stepper_matches_the_numpy_reference(formulation, d):
    p = GaitParams.for_gait("wave", d=d, a1=0.05, a2=0.15, b=0.2)
    z0 = np.random.default_rng(int(d * 10)).uniform(-0.2, 0.2, (6, 2))
    cpg = CPG(p, formulation=formulation, state=z0)
    for _ in range(120):
        cpg.advance(1.0 / 240.0)
    expected, _ = integrate(z0, [p], 0.5, formulation)
    np.testing.assert_allclose(cpg.state, expected[0], rtol=1e-9, atol=1e-10)


def test_set_params_keeps_the_state_and_converges_to_the_new_gait():
    cpg = CPG(GaitParams.for_gait("tripod"))
    before = cpg.state
    wave = GaitParams.for_gait("wave", a1=0.15, a2=0.15, b=0.05)
    cpg.set_params(wave)
    np.testing.assert_array_equal(cpg.state, before)
    assert cpg.params == wave and not cpg.is_stable()
    for _ in range(480):
        cpg.advance(1.0 / 240.0)
    assert cpg.is_stable()


def test_state_returned_is_a_copy():
    cpg = CPG(GaitParams.for_gait())
    s = cpg.state
    s[:] = 99.0
    assert np.all(np.abs(cpg.state) <= 0.1 + 1e-12)


@pytest.mark.parametrize("formulation", ["proposed", "legacy"])
def test_both_formulations_run_in_the_loop(formulation):
    cpg = CPG(GaitParams.for_gait("tripod"), formulation=formulation)
    for _ in range(10):
        z = cpg.advance(1.0 / 240.0)
    assert np.all(np.isfinite(z))


def test_bad_arguments_are_value_errors():
    p = GaitParams.for_gait()
    with pytest.raises(ValueError, match="formulation"):
        CPG(p, formulation="hopf")
    with pytest.raises(ValueError, match="state"):
        CPG(p, state=np.zeros((6, 3)))
    with pytest.raises(ValueError, match="state"):
        CPG(p, state=np.full((6, 2), np.nan))
    with pytest.raises(ValueError, match="params"):
        CPG({"d": 2.0})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="config"):
        CPG(p, config={"dt_s": 0.01})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="duration_s"):
        CPG(p).advance(-0.1)


def test_divergence_raises_and_leaves_the_state_as_it_was():
    tiny = GaitParams.for_gait("tripod", d=8.0, a1=1e-30, a2=1e-30, b=1e-30)
    cpg = CPG(tiny, state=np.full((6, 2), 0.1), config=CPGConfig())
    with pytest.raises(CPGDivergenceError):
        cpg.advance(0.01)
    assert np.all(cpg.state == 0.1)
