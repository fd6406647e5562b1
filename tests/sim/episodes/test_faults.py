"""Faults do what their names say, with their magnitudes (issue 10 §3, issue 11 §1)."""

from __future__ import annotations

import numpy as np
import pytest

from cpg import GaitParams
from sim.episodes.env import PathFollowingEnv
from sim.episodes.faults import (
    ControlLatencyWrapper,
    EncoderDriftWrapper,
    FaultConfig,
    PerceptionNoise,
    PerceptionNoiseWrapper,
    WeakActuatorsWrapper,
)
from sim.episodes.scene import derived_seed
from sim.world.paths import Path

_LINE = Path("line", np.array([[0.0, 0.0], [6.0, 0.0]]))
_SLOW = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.2, h=0.2)
_FAST = GaitParams.for_gait("tripod", a1=0.15, a2=0.05, b=0.15, h=0.2)


def _env(**kw) -> PathFollowingEnv:
    return PathFollowingEnv(**{"path": _LINE, "time_limit_s": 4.0, **kw})


def test_latency_switches_the_cpg_exactly_after_the_latency():
    env = ControlLatencyWrapper(_env(), 0.3)
    base = env.unwrapped
    seen: list[tuple[float, GaitParams]] = []
    base.tick_hooks.append(lambda c, r, t: seen.append((round(t, 6), base.world.driver.cpg.params)))
    try:
        env.reset(seed=0)
        env.step(_SLOW)  # the first decision starts the gait at once (nothing runs yet)
        observed_at = base.episode.context["t"]
        env.step(_FAST)
        first_fast = min(t for t, p in seen if p == _FAST)
        assert first_fast == pytest.approx(observed_at + 0.3, abs=1e-9)
        assert all(p == _SLOW for t, p in seen if observed_at <= t < first_fast)
    finally:
        env.close()


def test_encoder_drift_offsets_each_joint_by_rate_times_t_with_its_seeded_sign():
    rate = 0.01
    env = EncoderDriftWrapper(_env(), rate)
    base = env.unwrapped
    try:
        env.reset(seed=5)
        env.step(_SLOW)
        env.step(_SLOW)
        t = base.episode.rows[-1][0]
        offsets = base.world.driver.joint_offsets
        signs = np.random.default_rng(derived_seed(5, 4)).choice([-1.0, 1.0], size=18)
        np.testing.assert_allclose(offsets, signs * rate * t, rtol=1e-12)
        assert t == pytest.approx(2.0)
        driver = base.world.driver
        ik = driver.kinematics.oscillators_to_joints(driver.cpg.state, driver.cpg.params.h)
        np.testing.assert_allclose(driver.joint_targets() - ik.ravel(), offsets, atol=1e-12)
        env.reset(seed=6)
        assert not np.array_equal(env.fault.signs, signs)  # another episode, other signs
    finally:
        env.close()


def _joint_torques(env) -> np.ndarray:
    world = env.unwrapped.world
    states = world.client.getJointStates(world.robot.body_id, list(world.robot.joint_indices))
    return np.array([abs(s[3]) for s in states])


@pytest.mark.parametrize("scale", [1.0, 0.3])
def test_torque_scale_reaches_the_motors_force_limits(scale):
    env = WeakActuatorsWrapper(_env(), scale) if scale != 1.0 else _env()
    base = env.unwrapped
    try:
        env.reset(seed=0)
        limits = base.world.kinematics.geometry.torque_limits * scale
        np.testing.assert_allclose(base.world.driver._forces, limits)
        peak = np.zeros(18)
        base.tick_hooks.append(lambda c, r, t: np.maximum(peak, _joint_torques(env), out=peak))
        env.step(_FAST)
        assert np.all(peak <= limits + 1e-6)  # the motors never exceed their limits
        if scale != 1.0:
            assert np.any(peak >= limits - 1e-6)  # and the weakened limit binds
    finally:
        env.close()


def test_perception_noise_has_the_stated_std():
    noise = PerceptionNoise(0.02)
    noise.reset(3)
    samples = np.array([noise.perceive(0.08) for _ in range(4000)])
    assert abs(samples.mean() - 0.08) < 0.002
    assert abs(samples.std() - 0.02) < 0.001
    again = PerceptionNoise(0.02)
    again.reset(3)
    assert again.perceive(0.08) == samples[0]  # seeded by the episode


def test_perception_noise_changes_e_not_e_true():
    env = PerceptionNoiseWrapper(PathFollowingEnv(path=1, terrain="nonflat", time_limit_s=3), 0.02)
    clean = PathFollowingEnv(path=1, terrain="nonflat", time_limit_s=3)
    try:
        _, noisy = env.reset(seed=2)
        _, truth = clean.reset(seed=2)
        assert noisy["E_true"] == truth["E_true"] == truth["E"]
        assert noisy["E"] != truth["E"]
    finally:
        env.close()
        clean.close()


def test_fault_config_maps_the_faults_toml_keys_to_hooks():
    hooks = FaultConfig(
        perception_noise_m=0.02, encoder_drift_rad_s=0.0087, torque_scale=0.6,
        control_latency_s=0.3,
    ).faults()  # fmt: skip
    names = sorted(type(h).__name__ for h in hooks)
    assert names == ["ControlLatency", "EncoderDrift", "PerceptionNoise", "WeakActuators"]
    assert FaultConfig().faults() == []
    with pytest.raises(ValueError, match="torque_scale"):
        FaultConfig(torque_scale=0.0)
    with pytest.raises(ValueError, match="control_latency_s"):
        FaultConfig(control_latency_s=-1.0)
