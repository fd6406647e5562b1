"""One decision period of :class:`sim.episodes.env.PathFollowingEnv`: record, act, run, reward.

Kept apart from the env class so each piece stays short; nothing here is public API
beyond what ``PathFollowingEnv.step`` returns.

The decision record (``info`` of a step, one ``replans`` row of ``episodes.jsonl``):

======================  =============================================================
key                     meaning
======================  =============================================================
t                       time of the observation the decision used, s
E, E_true               perceived E (faults applied) and ground-truth E, same region, m
B                       pure-pursuit curvature, 1/m
params                  the ten executed parameters (rad, m)
T_P                     convergence time of the executed parameters from the running
                        state, s (the controller's, else simulated; null = never)
candidates, survivors   candidates the controller scored / that passed its filter
                        (0 / 0 for controllers that score none)
...                     every key of the plan's ``info`` (e.g. B_query, kept,
                        candidate_T_P, candidate_s), JSON-converted
energy_J                the motors' mechanical work during the period, J
chassis_contact_frac..  fraction of the period's physics steps with chassis contact
distance_m              base distance walked in the period (20 Hz samples), m
======================  =============================================================
"""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["jsonable", "run_decision"]


def jsonable(value):
    """Plain JSON types (non-finite floats -> None, arrays -> lists)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if hasattr(value, "as_assignment"):
        return value.as_assignment()
    return value if value is None or isinstance(value, str) else repr(value)


def _decision_record(env, plan, formulation: str) -> dict:
    import cpg

    ep, world, ctx = env._ep, env.world, env._ep.context
    t_p = plan.T_P
    if t_p is None:
        if not ep.started:
            t_p = 0.0  # a CPG started on its own limit cycle is stable at once
        else:
            t0 = time.perf_counter()
            state = world.driver.cpg.state
            t_p = float(
                cpg.convergence_times(state, [plan.params], formulation, world.cpg_config)[0]
            )
            ep.timing["convergence_s"] += time.perf_counter() - t0
    record = {
        "t": round(ctx["t"], 6),
        "E": ctx["E"],
        "E_true": ctx["E_true"],
        "B": ctx["B"],
        "params": plan.params.as_assignment(),
        "T_P": float(t_p) if math.isfinite(t_p) else None,
        "candidates": 0,
        "survivors": 0,
    }
    record.update(jsonable(dict(plan.info)))
    return record


def _apply(env, plan, formulation: str) -> None:
    """Start the gait (first decision) or switch to it, now or after the faults' latency."""
    ep, world = env._ep, env.world
    if not ep.started:
        world.start(plan.params, formulation, ep.xy0, ep.yaw0)
        ep.started = True
        return
    latency_steps = int(round(sum(f.latency_s for f in env.faults) / world.dt))
    if latency_steps:
        ep.switches.append((world.steps + latency_steps, plan.params, formulation))
    else:
        world.switch(plan.params, formulation)


def _run_period(env) -> str | None:
    import cpg

    ep, world = env._ep, env.world
    try:
        if not ep.rows:
            reason = env.tick(0)  # the start: first trajectory row (and frame)
            if reason is not None:
                return reason
        left = env._total - world.steps
        n = min(env._replan_every - world.steps % env._replan_every, left)
        return world.run(n, env._record_every, env.tick, ep.switches, final_tick=n == left)
    except cpg.CPGDivergenceError:
        return "cpg_diverged"
    except Exception as exc:  # noqa: BLE001 - PyBullet raises plain errors
        return f"pybullet_error: {type(exc).__name__}: {exc}"


def _reward(env, progress_m: float, period_s: float, energy_j: float, reason) -> float:
    w = env.config.reward
    crosstrack, _ = env._path_errors(env._ep.context["pose"])
    reward = progress_m - w.crosstrack * abs(crosstrack) * period_s
    reward -= w.energy * energy_j / env._mass_g
    if reason == "success":
        reward += w.success_bonus
    elif reason == "tipped_over":
        reward -= w.fall_penalty
    return float(reward) if math.isfinite(reward) else -w.fall_penalty


def run_decision(env, plan):
    """``env.step`` for a validated Plan: (observation, reward, terminated, truncated, info)."""
    ep, world = env._ep, env.world
    formulation = plan.formulation or world.driver.cpg.formulation
    record = _decision_record(env, plan, formulation)
    _apply(env, plan, formulation)
    stats = world.driver.contacts
    before = (stats.steps, stats.chassis_contact_steps, stats.energy_J, ep.distance_m)
    progress0, steps0 = ep.progress_m, world.steps
    reason = _run_period(env)
    ep.decisions += 1
    truncated = reason is None and world.steps >= env._total
    terminated = reason is not None
    if reason == "success":
        ep.success = True
    elif reason is not None:
        ep.failure = reason
    elif truncated:
        ep.failure = "time_limit"
    if ep.rows and reason != "nan_state":
        _, x, y, yaw = ep.rows[-1]
        pose = (float(x), float(y), float(yaw))
        if terminated or truncated:  # the final observation: no perception call
            env.pursuit.curvature(pose)
            ep.progress_m = float(env.pursuit.progress_m)
            ep.context = {**ep.context, "t": world.steps * world.dt, "pose": pose}
        else:
            position, rpy = world.pose()
            env._observe(
                (float(position[0]), float(position[1]), float(rpy[2])), world.steps * world.dt
            )
    steps = stats.steps - before[0]
    energy = stats.energy_J - before[2]
    record["energy_J"] = float(energy)
    record["chassis_contact_fraction"] = (
        (stats.chassis_contact_steps - before[1]) / steps if steps else 0.0
    )
    record["distance_m"] = float(ep.distance_m - before[3])
    ep.records.append(dict(record))
    if terminated or truncated:
        record["failure_reason"] = ep.failure
    reward = _reward(
        env, ep.progress_m - progress0, (world.steps - steps0) * world.dt, energy, reason
    )
    return env._observation(), reward, terminated, truncated, record
