from __future__ import annotations

import numpy as np
import pytest

from cpg import GaitParams
from sim.episodes.rollout import RolloutConfig, run_rollout


def _tripod(**kw) -> GaitParams:
    return GaitParams.for_gait("tripod", **kw)


def test_tripod_walks_1_5_m_in_10_s_on_flat_ground():
    result = run_rollout(RolloutConfig(params=_tripod(a1=0.1, a2=0.1), duration_s=10.0))
    assert result.failure_reason is None
    start, end = result.trajectory[0], result.trajectory[-1]
    assert end[0] == pytest.approx(10.0)
    assert np.hypot(end[1] - start[1], end[2] - start[2]) >= 1.5
    assert end[1] > start[1] + 1.5  # forward is +x


@pytest.mark.parametrize(
    "a1, a2, sign", [(0.05, 0.15, 1.0), (0.15, 0.05, -1.0)], ids=["a1<a2-left", "a1>a2-right"]
)
def test_step_length_difference_turns(a1, a2, sign):
    result = run_rollout(RolloutConfig(params=_tripod(a1=a1, a2=a2), duration_s=5.0))
    assert result.failure_reason is None
    yaw = np.unwrap(result.trajectory[:, 3])
    assert sign * (yaw[-1] - yaw[0]) > 0.5


def test_chassis_contact_is_detected_when_the_body_is_too_low_for_the_obstacles():
    low = _tripod(a1=0.1, a2=0.1, b=0.05, h=0.12)  # chassis bottom at 0.08 m
    flat = run_rollout(RolloutConfig(params=low, duration_s=6.0))
    rough = run_rollout(RolloutConfig(params=low, obstacle_height_m=0.1, duration_s=6.0, seed=3))
    assert flat.chassis_contact_fraction == 0.0
    assert rough.chassis_contact_fraction > 0.0
    high = _tripod(a1=0.1, a2=0.1, b=0.2, h=0.24)
    clear = run_rollout(RolloutConfig(params=high, obstacle_height_m=0.1, duration_s=6.0, seed=3))
    assert clear.chassis_contact_fraction < rough.chassis_contact_fraction


def test_leg_leg_self_contact_is_detected():
    # left steps far longer than the legs' spacing: front and middle left legs collide
    crossing = run_rollout(RolloutConfig(params=_tripod(a1=0.4, a2=0.1), duration_s=3.0))
    normal = run_rollout(RolloutConfig(params=_tripod(a1=0.1, a2=0.1), duration_s=3.0))
    assert crossing.self_contact
    assert not normal.self_contact
    assert normal.contacts["steps"] == 3 * 240


def test_same_seed_same_rollout():
    config = RolloutConfig(params=_tripod(), obstacle_height_m=0.05, duration_s=2.0, seed=7)
    a, b = run_rollout(config), run_rollout(config)
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    assert a.contacts == b.contacts


@pytest.mark.parametrize("k", [3, 5], ids=["every-3", "every-5"])
def test_coarser_control_keeps_cpg_time_in_step_with_physics(k):
    # 20 Hz recording = chunks of 12 steps, not a multiple of 5: the CPG must not run ahead
    fine = run_rollout(RolloutConfig(params=_tripod(), duration_s=4.0))
    coarse = run_rollout(RolloutConfig(params=_tripod(), duration_s=4.0, control_period_steps=k))
    assert coarse.contacts["steps"] == fine.contacts["steps"]
    # holding targets between updates costs a little stride; a CPG running 25 % ahead
    # (ceil(12 / 5) * 5 = 15 CPG steps per 12 physics steps) would walk much further
    assert coarse.trajectory[-1, 1] == pytest.approx(fine.trajectory[-1, 1], rel=0.1)


@pytest.mark.parametrize("formulation", ["proposed", "legacy"])
def test_compiled_control_step_equals_cpg_advance_then_ik(formulation):
    from cpg import CPG, GaitParams
    from sim.control.control_step import ControlKernel
    from sim.world.kinematics import LegKinematics

    params = GaitParams.for_gait("ripple", d=8.0, a1=0.1, a2=0.15, b=0.1, h=0.16)
    start = np.random.default_rng(0).uniform(-0.1, 0.1, (6, 2))
    reference = CPG(params, formulation, state=start)
    fused = CPG(params, formulation, state=start)
    kinematics = LegKinematics()
    kernel = ControlKernel(kinematics, 1.0 / 240.0)
    offsets = np.linspace(-0.01, 0.01, 18)
    out = np.empty(18)
    for _ in range(50):
        reference.advance(1.0 / 240.0)
        assert kernel.step(fused, offsets, out)
        expected = kinematics.oscillators_to_joints(reference.state, params.h) + offsets
        np.testing.assert_array_equal(fused.state, reference.state)
        np.testing.assert_array_equal(out, expected)
    assert fused.time_s == pytest.approx(reference.time_s)


def _keyword_call_steps(driver, steps: int) -> tuple[int, int, float]:
    """The loop as it was written before its PyBullet calls went positional: keywords,
    no target velocities (PyBullet's default 0). (self steps, chassis steps, energy J)."""
    import pybullet

    self_steps = chassis_steps = 0
    work = 0.0
    for _ in range(steps):
        assert driver._kernel.step(driver.cpg, driver._joint_offsets, driver._targets)
        pybullet.setJointMotorControlArray(
            driver._body, driver._joints, driver._position_control,
            targetPositions=driver._targets.tolist(), forces=driver._forces,
            positionGains=driver._kp, velocityGains=driver._kd, physicsClientId=driver._cid,
        )  # fmt: skip
        pybullet.stepSimulation(physicsClientId=driver._cid)
        states = pybullet.getJointStates(driver._body, driver._joints, physicsClientId=driver._cid)
        for _, velocity, _, torque in states:
            work += abs(velocity * torque)
        body, cid = driver._body, driver._cid
        self_steps += bool(pybullet.getContactPoints(bodyA=body, bodyB=body, physicsClientId=cid))
        chassis = pybullet.getContactPoints(bodyA=body, linkIndexA=-1, physicsClientId=cid)
        chassis_steps += bool(chassis)
    return self_steps, chassis_steps, work * driver._physics_dt


@pytest.mark.parametrize(
    "params", [_tripod(a1=0.4, a2=0.1), _tripod(a1=0.1, a2=0.1, b=0.05, h=0.12)],
    ids=["legs-cross", "chassis-low"],
)  # fmt: skip
def test_positional_pybullet_calls_of_the_loop_equal_the_keyword_calls(params):
    from sim.episodes.scene import World
    from sim.world.terrain import make_terrain

    terrain = make_terrain(RolloutConfig(params=params, obstacle_height_m=0.1).terrain_config())
    outcomes = []
    for positional in (True, False):
        world = World()
        world.rebuild(terrain)
        world.start(params, "proposed", (0.0, 0.0), 0.0)
        driver = world.driver
        if positional:
            driver.run(480)
            stats = driver.contacts
            counts = (stats.self_contact_steps, stats.chassis_contact_steps, stats.energy_J)
        else:
            counts = _keyword_call_steps(driver, 480)
        pose = world.client.getBasePositionAndOrientation(world.robot.body_id)
        outcomes.append((counts, pose, driver.cpg.time_s, driver.cpg.state.tolist()))
        world.close()
    assert outcomes[0] == outcomes[1]
    assert outcomes[0][0][0] + outcomes[0][0][1] > 0  # contacts happened: the counts are tested
