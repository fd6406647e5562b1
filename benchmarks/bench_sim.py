"""Simulator speed on one core (SPEC §9, issue 11 §3), side by side in one run:

(a) physics alone: every physics step of a walking episode replayed into the same world
    with no control: the placed robot's 0.25 s settle (which (b) pays at its first
    decision), then the joint commands recorded step by step, each sent with the loop's
    own motor call (one motor command + one physics step per step); (a') the walking
    steps alone, without the settle (the figure before 2026-12-16, printed beside);
(b) the full loop: the same episode through ``PathFollowingEnv`` (CPG, IK, motors,
    contacts, energy, pure pursuit, perception, the baseline controller, replanning,
    the 0.25 s settling at the first decision), after ``env.reset`` (the set-up, which a
    reused env pays once per episode without reconnecting, is reported apart);

(b)/(a) by wall clock and by this process's CPU time (the machine may be shared: CPU time
is the steadier figure), ``env.step`` decisions per second and episodes per second, the
CPU cost of each piece and PyBullet call of a step in isolation, and a worker's peak
memory. (a) and (b) are measured interleaved, best of ``REPEATS`` by CPU time.
Goals: (b) >= 40x real time and >= 85 % of (a); <= 400 MB per worker.
Run: .venv/bin/python benchmarks/bench_sim.py
"""

from __future__ import annotations

import math
import os
import resource
import time
import timeit

import numpy as np
from goal_report import record_goal

from sim.control.controllers import make_controller
from sim.episodes.env import PathFollowingEnv
from sim.episodes.scene import World

REPEATS = 5
_CONFIG = {"path": 1, "terrain": "nonflat", "time_limit_s": 60.0}


def _clocks() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def full_loop(controller_name: str = "baseline", options=None, seed: int = 0, **config):
    """One episode: (loop wall s, loop CPU s, sim s, decisions, set-up wall s, commands,
    start, perception wall s). The loop is every ``env.step`` and ``controller.act`` after
    ``env.reset``; the set-up (env construction, controller, reset) is timed apart.
    ``config``: env fields that replace the benchmark's (e.g. ``perception``)."""
    wall0 = time.perf_counter()
    env = PathFollowingEnv(**{**_CONFIG, **config})
    controller = make_controller(controller_name, options or {})
    controller.reset(seed)
    env.reset(seed=seed)
    env.world.command_log = log = []  # every control step from the first decision on
    wall1, cpu1 = _clocks()
    decisions = 0
    while True:
        _, _, terminated, truncated, _ = env.step(controller.act(env.controller_observation()))
        decisions += 1
        if terminated or truncated:
            break
    wall2, cpu2 = _clocks()
    ep = env.episode
    start = (env.world.terrain, ep.records[0]["params"], ep.xy0, ep.yaw0, ep.rows[-1])
    sim_s, perception_s = ep.rows[-1][0], ep.timing["perception_s"]
    env.close()
    return wall2 - wall1, cpu2 - cpu1, sim_s, decisions, wall1 - wall0, log, start, perception_s


def camera_share() -> None:
    """The same episode with the depth camera (the paper protocol's perception): its speed
    and the camera's share (frames + elevation map + E, wall clock) of the loop."""
    wall, cpu, sim_s, decisions, _, _, _, perception_s = min(
        (full_loop(perception="depth_camera") for _ in range(3)), key=lambda r: r[1]
    )
    print(
        f"(b) with the depth camera: {sim_s / cpu:.1f}x real time by CPU, {sim_s / wall:.1f}x "
        f"wall, {decisions / wall:.1f} decisions/s; perception {1e3 * perception_s:.0f} ms "
        f"= {100 * perception_s / wall:.0f} % of the loop's wall time"
    )


def physics_alone(commands: list, start) -> tuple[float, float, float, float, float]:
    """(wall s, CPU s, final-pose distance to the episode's m, wall s and CPU s of the
    walking steps alone) of the episode's physics replayed: the same placed robot, its
    0.25 s settle (which (b) pays at its first decision) and ``commands`` (the walking
    steps), each sent with the driver's own motor call, no control."""
    from cpg import GaitParams

    terrain, params, xy0, yaw0, last_row = start
    world = World()
    world.rebuild(terrain)
    world.start(GaitParams.from_assignment(params), "proposed", xy0, yaw0, settle=False)
    driver, client = world.driver, world.client
    import pybullet

    # the loop's own call: the same positional arguments (GaitDriver.run)
    body, joints, mode, _, zeros, forces, kp, kd, cid = driver.motor_arguments([])
    rows = [c.tolist() for c in commands]
    set_motors, step = pybullet.setJointMotorControlArray, pybullet.stepSimulation
    wall0, cpu0 = _clocks()
    world.settle()
    wall1, cpu1 = _clocks()
    for targets in rows:
        set_motors(body, joints, mode, targets, zeros, forces, kp, kd, cid)
        step(cid)
    wall2, cpu2 = _clocks()
    position, _ = client.getBasePositionAndOrientation(body)
    world.close()
    gap = float(np.hypot(position[0] - last_row[1], position[1] - last_row[2]))
    return wall2 - wall0, cpu2 - cpu0, gap, wall2 - wall1, cpu2 - cpu1


def piece_costs(commands: list, start) -> dict[str, float]:
    """CPU microseconds per walking step of the loop's per-step pieces added one by one to
    the replay of (a) (in place: the physics between them, as in the loop), best of 3."""
    import pybullet

    from cpg import GaitParams

    terrain, params, xy0, yaw0, _ = start
    cp, states = pybullet.getContactPoints, pybullet.getJointStates
    set_motors, step = pybullet.setJointMotorControlArray, pybullet.stepSimulation
    levels = ("tolist + motor command + physics step", "+ compiled control step",
              "+ getJointStates + energy sum", "+ two getContactPoints")  # fmt: skip
    best = dict.fromkeys(levels, math.inf)
    for _ in range(3):
        for level, name in enumerate(levels):
            world = World()
            world.rebuild(terrain)
            world.start(GaitParams.from_assignment(params), "proposed", xy0, yaw0)
            driver = world.driver
            body, joints, mode, _, zeros, forces, kp, kd, cid = driver.motor_arguments([])
            control, packed = driver._kernel.bound(driver.cpg)
            z, offsets, out = driver.cpg._state.copy(), driver._joint_offsets, np.empty(18)
            work = 0.0
            cpu0 = time.process_time()
            for targets in commands:
                if level >= 1:
                    control(z, packed, offsets, out)
                set_motors(body, joints, mode, targets.tolist(), zeros, forces, kp, kd, cid)
                step(cid)
                if level >= 2:
                    for _, velocity, _, torque in states(body, joints, cid):
                        work += abs(velocity * torque)
                if level >= 3:
                    cp(body, body, -2, -2, cid)
                    cp(body, -1, -1, -2, cid)
            best[name] = min(best[name], time.process_time() - cpu0)
            world.close()
    return {name: 1e6 * cpu / len(commands) for name, cpu in best.items()}


def _per_call_us(fn, n: int = 3000) -> float:
    """CPU microseconds per call of ``fn``, best of 3 runs of ``n`` calls."""
    return 1e6 * min(timeit.Timer(fn, timer=time.process_time).repeat(3, n)) / n


def control_costs() -> dict[str, float]:
    """CPU microseconds per call of each per-step piece and of each PyBullet call of the
    loop in isolation (the walking robot on the evaluation terrain, DIRECT mode)."""
    import pybullet

    from cpg import GaitParams

    env = PathFollowingEnv(**_CONFIG)
    env.reset(seed=0)
    env.step(GaitParams.for_gait("tripod", a1=0.125, a2=0.125, b=0.2, h=0.2))
    driver = env.world.driver
    body, joints, mode, _, zeros, forces, kp, kd, cid = driver.motor_arguments([])
    targets, offsets, out = driver.joint_targets().tolist(), driver._joint_offsets, np.empty(18)
    control, packed = driver._kernel.bound(driver.cpg)
    z, cp, states = driver.cpg._state.copy(), pybullet.getContactPoints, pybullet.getJointStates
    set_motors = pybullet.setJointMotorControlArray
    calls = {
        "compiled control step": lambda: control(z, packed, offsets, out),
        "targets.tolist()": out.tolist,
        "setJointMotorControlArray, keywords": lambda: set_motors(
            body, joints, mode, targetPositions=targets, forces=forces, positionGains=kp,
            velocityGains=kd, physicsClientId=cid),
        "setJointMotorControlArray, positional": lambda: set_motors(
            body, joints, mode, targets, zeros, forces, kp, kd, cid),
        "getJointStates (18 joints)": lambda: states(body, joints, cid),
        "energy sum over 18 joints": lambda: _work(states(body, joints, cid)),
        "getContactPoints self, keywords": lambda: cp(bodyA=body, bodyB=body, physicsClientId=cid),
        "getContactPoints self, positional": lambda: cp(body, body, -2, -2, cid),
        "getContactPoints chassis, positional": lambda: cp(body, -1, -1, -2, cid),
        "getContactPoints all of the robot (merged)": lambda: cp(body, -1, -2, -2, cid),
        "getBasePositionAndOrientation": lambda: pybullet.getBasePositionAndOrientation(body, cid),
        "accounting (count_contacts)": driver.count_contacts,
        "physics step + accounting": driver.physics_step,
        "whole control + physics step": driver.step,
    }  # fmt: skip
    costs = {name: _per_call_us(fn) for name, fn in calls.items()}
    costs["energy sum over 18 joints"] -= costs["getJointStates (18 joints)"]
    env.close()
    return costs


def _work(joint_states) -> float:
    work = 0.0
    for _, velocity, _, torque in joint_states:
        work += abs(velocity * torque)
    return work


def worker_memory_mb() -> float:
    """Peak RSS of one ``process`` worker after a non-flat baseline episode (path 1)."""
    from sim.episodes.rollout import EpisodeConfig
    from sim.episodes.runner import run_many

    run_many([EpisodeConfig(path=1, terrain="nonflat", time_limit_s=5.0)], "process", 1)
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024


def _report(loops, replays) -> tuple[float, float, float]:
    best_loop = min(loops, key=lambda r: r[1])
    best_replay = min(replays, key=lambda r: r[1])
    walking = min(replays, key=lambda r: r[4])
    sim_s, decisions, setup_s = best_loop[2], best_loop[3], min(r[4] for r in loops)
    print(f"episode: {sim_s:.2f} s simulated, {decisions} decisions; best of {REPEATS} by CPU")
    print(f"{'':52s} {'wall x real time':>17s} {'CPU x real time':>16s}")
    for name, (wall, cpu) in (
        ("(a) physics alone: settle + walking steps replayed", best_replay[:2]),
        ("(a') physics alone: the walking steps only", walking[3:5]),
        ("(b) full loop, baseline, path 1 ramp", best_loop[:2]),
    ):
        print(f"{name:52s} {sim_s / wall:16.1f}x {sim_s / cpu:15.1f}x")
    wall_ratio, cpu_ratio = best_replay[0] / best_loop[0], best_replay[1] / best_loop[1]
    print(
        f"(b)/(a): wall {wall_ratio:.2f}, CPU {cpu_ratio:.2f}; (b)/(a'): wall "
        f"{walking[3] / best_loop[0]:.2f}, CPU {walking[4] / best_loop[1]:.2f}"
        "   (goals: (b) >= 40x, (b)/(a) >= 0.85)"
    )
    print(f"the replay ends {best_replay[2] * 100:.1f} cm from the episode's final position")
    print(
        f"env.step: {decisions / best_loop[0]:.1f} decisions/s (1 s each, controller included); "
        f"set-up (env + reset) {setup_s:.3f} s; episodes/s with set-up: "
        f"{1.0 / (best_loop[0] + setup_s):.3f}"
    )
    return sim_s / best_loop[1], sim_s / best_replay[1], cpu_ratio


def _report_pieces(pieces: dict[str, float], loop_cpu: float, walking_steps: int) -> None:
    print("CPU us per walking step, the pieces added one by one to the replay:")
    previous = None
    for name, us in pieces.items():
        added = "" if previous is None else f"  (+{us - previous:.1f})"
        print(f"  {name:46s} {us:7.1f}{added}")
        previous = us
    print(
        f"  {'(b): + settle, ticks, decisions, World.run':46s} "
        f"{1e6 * loop_cpu / walking_steps:7.1f}  (+{1e6 * loop_cpu / walking_steps - previous:.1f})"
    )


def main() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    full_loop()  # warm the compiled kernels and caches
    loops, replays = [], []
    for _ in range(REPEATS):
        loop = full_loop()
        loops.append(loop[:5])
        replays.append(physics_alone(loop[5], loop[6]))
    loop_rtf, physics_rtf, cpu_ratio = _report(loops, replays)
    _report_pieces(piece_costs(loop[5], loop[6]), min(r[1] for r in loops), len(loop[5]))
    camera_share()
    print("CPU us per call, in isolation:")
    for name, us in control_costs().items():
        print(f"  {name:46s} {us:7.2f}")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of this process: {peak_mb:.0f} MB")
    worker_mb = worker_memory_mb()
    print(f"peak memory of a process-executor worker: {worker_mb:.0f} MB (goal <= 400 MB)")
    goal = "closed-loop episode, one core"
    # by CPU time (one core's work; the wall clock adds a shared machine's other users)
    best = f"CPU, best of {REPEATS}"
    # the ratio goal is SPEC §9's own: >= 85 % of the same episode's physics alone (a)
    record_goal(
        f"{goal}: real-time factor ({best})",
        loop_rtf,
        "x real time",
        40.0,
        ">=",
        reference=physics_rtf,
        reference_name="(a) physics alone, replayed",
        ratio_limit=0.85,
    )
    record_goal(
        f"{goal}: share of the same episode's physics alone, replayed ({best}, same run)",
        100 * cpu_ratio, "%", 85.0, ">=",
    )  # fmt: skip
    record_goal(f"{goal}: peak RSS of a process worker", worker_mb, "MB", 400.0, "<=")


if __name__ == "__main__":
    main()
