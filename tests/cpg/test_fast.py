from __future__ import annotations

import numpy as np
import pytest

from cpg import CPG, DEFAULT_DOMAINS, PARAM_NAMES, CPGConfig, GaitParams, convergence_times

CONFIG = CPGConfig()


def _candidates(rng, n):
    return np.array([[rng.choice(DEFAULT_DOMAINS[name]) for name in PARAM_NAMES] for _ in range(n)])


def _states(kind, rng):
    if kind == "gait-state":  # what the controller sees: on the tripod's cycles
        return CPG(GaitParams.for_gait("tripod")).advance(0.3)
    return rng.uniform(-1.5, 1.5, size=(6, 2)) * 0.1  # anywhere


@pytest.mark.parametrize("kind", ["gait-state", "random-state"])
def test_fast_path_agrees_with_the_float64_reference(kind):
    rng = np.random.default_rng(2024)
    cands = _candidates(rng, 150)
    state = _states(kind, rng)
    reference = convergence_times(state, cands, backend="numpy")
    fast = convergence_times(state, cands, backend="numba")
    both = np.isfinite(reference) & np.isfinite(fast)
    # filtered the same way (a float32 T_P may only cross the horizon at its edge)
    assert np.mean(np.isfinite(reference) == np.isfinite(fast)) >= 0.98
    assert both.sum() >= 30
    diff = np.abs(reference[both] - fast[both])
    assert np.mean(diff <= 2 * CONFIG.dt_s + 1e-12) >= 0.97
    assert np.median(diff) <= CONFIG.dt_s + 1e-12


def test_fast_path_handles_other_d_via_the_reference():
    state = CPG(GaitParams.for_gait("tripod")).state
    cands = [GaitParams.for_gait("tripod", d=4.0), GaitParams.for_gait("tripod", d=2.0)]
    fast = convergence_times(state, cands, backend="numba")
    reference = convergence_times(state, cands, backend="numpy")
    np.testing.assert_allclose(fast, reference, atol=2 * CONFIG.dt_s)


def test_fast_path_with_custom_config_follows_it():
    state = CPG(GaitParams.for_gait("tripod")).state
    wave = [GaitParams.for_gait("wave")]
    slow = CPGConfig(coupling_gain=0.5, dwell_s=0.0)
    assert convergence_times(state, wave, config=slow)[0] > convergence_times(state, wave)[0]
    np.testing.assert_allclose(
        convergence_times(state, wave, config=slow, backend="numba"),
        convergence_times(state, wave, config=slow, backend="numpy"),
        atol=2 * CONFIG.dt_s,
    )


@pytest.mark.parametrize("formulation", ["proposed", "legacy"])
def test_compiled_float64_backend_reproduces_the_reference(formulation):
    rng = np.random.default_rng(7)
    cands = _candidates(rng, 60)
    cands[::3, 0] = 3.5  # a d off the grid as well
    state = _states("random-state", rng)
    reference = convergence_times(state, cands, formulation, backend="numpy")
    compiled = convergence_times(state, cands, formulation, backend="numba64")
    assert np.isfinite(reference).sum() >= 10
    # the same float64 arithmetic (bit-identical here; libm may differ elsewhere)
    assert np.mean(np.isfinite(compiled) == np.isfinite(reference)) >= 0.98
    both = np.isfinite(compiled) & np.isfinite(reference)
    assert np.all(np.abs(compiled[both] - reference[both]) <= CONFIG.dt_s + 1e-12)
    assert np.mean(compiled[both] == reference[both]) >= 0.95
