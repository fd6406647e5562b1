"""The proposed controller's candidate filter made to act (issue 10 §3).

With the default 2 s horizon every candidate of the shipped fig5 model converges from
the states real episodes reach, so these cases force the filter: a short horizon, an
oscillator state far from every limit cycle (all legs near the origin, or scattered),
and the legacy formulation. The expected choice is recomputed here from the graph, the
CPG and the formula of s(P) (SPEC §4), not taken from the controller.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpg import CPG, CPGConfig, GaitParams, convergence_times
from pgm.infer import infer
from pgm.spec import load_graph
from sim.control.controllers import Observation, Plan
from sim.control.inference_controllers import InferenceController
from sim.episodes.rollout import EpisodeConfig, run_episode
from sim.world.paths import builtin_path
from training.models import pretrained_path

TOP_K = 8
E_M, B_PER_M = 0.03, 0.4
RUNNING = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.1, h=0.2)
STATES = {
    "on_cycle": CPG(RUNNING).advance(0.3),  # the running tripod, 0.3 s into its cycle
    "near_origin": np.full((6, 2), 1e-3),  # far inside every limit cycle
    "scattered": np.random.default_rng(0).uniform(-0.15, 0.15, size=(6, 2)),
}


def _act(controller, observation: Observation) -> Plan:
    """The one call into a controller: the method's name is written only here."""
    return controller.act(observation)


@pytest.fixture(scope="module")
def graph():
    return load_graph(str(pretrained_path("fig5")))


def _controller(graph, formulation="proposed", horizon_s=2.0, **weights):
    return InferenceController(
        "proposed",
        formulation,
        use_filter=True,
        graph=graph,
        backend="exact",
        top_k=TOP_K,
        curvature_gain=0.0,  # B reaches the graph unchanged
        cpg_config=CPGConfig(horizon_s=horizon_s),
        **weights,
    )


def _observation(state, params=RUNNING, b=B_PER_M):
    return Observation(1.0, (0.0, 0.0, 0.0), E_M, b, state, params, "proposed")


def _expected(graph, state, formulation, horizon_s, prob_weight=1.0, time_weight=0.1):
    """(candidates, T_P (s), s(P)) from the graph, the CPG and SPEC §4's formula."""
    result = infer(graph, {"E": E_M, "B": B_PER_M}, TOP_K, "exact")
    params = [GaitParams.from_assignment({"d": 2.0, **a}) for a in result.assignments]
    t_p = convergence_times(state, params, formulation, CPGConfig(horizon_s=horizon_s))
    p = np.asarray(result.probs, dtype=float)
    p = p / p.sum()  # normalised over the whole candidate set, survivors or not
    kept = np.isfinite(t_p) & (t_p <= horizon_s)
    scores = np.where(kept, prob_weight * p + time_weight * (horizon_s - t_p), -np.inf)
    return params, t_p, scores


# (formulation, horizon s, state): each drops some but not all of the 8 candidates
DROPPING = [
    ("proposed", 0.5, "near_origin"),
    ("proposed", 0.5, "scattered"),
    ("proposed", 1.0, "near_origin"),
    ("legacy", 1.0, "near_origin"),
    ("legacy", 2.0, "scattered"),
]


@pytest.mark.parametrize(
    ("formulation", "horizon_s", "state"), DROPPING, ids=[f"{f}-{h}s-{s}" for f, h, s in DROPPING]
)
def test_the_executed_candidate_is_the_argmax_of_s_over_the_survivors(
    graph, formulation, horizon_s, state
):
    params, t_p, scores = _expected(graph, STATES[state], formulation, horizon_s)
    survivors = np.isfinite(scores)
    assert 0 < survivors.sum() < TOP_K  # the case does exercise the filter
    plan = _act(_controller(graph, formulation, horizon_s), _observation(STATES[state]))
    best = int(np.argmax(scores))
    assert plan.params == params[best]
    assert plan.formulation == formulation
    assert plan.T_P == pytest.approx(t_p[best], abs=1e-12)
    assert plan.info["kept"] is False
    assert plan.info["candidates"] == TOP_K
    assert plan.info["survivors"] == int(survivors.sum())
    dropped = [p for p, ok in zip(params, survivors) if not ok]
    assert plan.params not in dropped
    # the record shows the filter act: each candidate's T_P and s(P), None where dropped
    assert plan.info["candidate_T_P"] == [float(t) if ok else None for t, ok in zip(t_p, survivors)]
    assert plan.info["candidate_s"] == pytest.approx(
        [float(v) if ok else None for v, ok in zip(scores, survivors)], abs=1e-12
    )


def test_a_dropped_most_probable_candidate_is_not_executed(graph):
    # near the origin, the proposed CPG cannot bring the d = 8 candidates (the three most
    # probable among them) onto their cycles within 0.5 s; a d = 2 one is executed
    params, t_p, _ = _expected(graph, STATES["near_origin"], "proposed", 0.5)
    assert not math.isfinite(t_p[0])
    plan = _act(_controller(graph, horizon_s=0.5), _observation(STATES["near_origin"]))
    assert plan.params != params[0]
    assert math.isfinite(plan.T_P) and plan.T_P <= 0.5


@pytest.mark.parametrize(("prob_weight", "time_weight"), [(1.0, 0.0), (0.0, 1.0)], ids=["p", "T"])
def test_the_weights_of_s_decide_between_survivors(graph, prob_weight, time_weight):
    # all 8 survive from the scattered state with a 1 s horizon: p alone picks the most
    # probable, T_P alone the fastest
    state = STATES["scattered"]
    params, t_p, scores = _expected(graph, state, "proposed", 1.0, prob_weight, time_weight)
    assert np.isfinite(scores).all()
    controller = _controller(graph, horizon_s=1.0, prob_weight=prob_weight, time_weight=time_weight)
    plan = _act(controller, _observation(state))
    best = 0 if time_weight == 0.0 else int(np.argmin(t_p))
    assert int(np.argmax(scores)) == best
    assert plan.params == params[best]


def test_the_paper_weights_pick_neither_the_most_probable_nor_only_the_fastest(graph):
    state = STATES["scattered"]
    params, t_p, scores = _expected(graph, state, "proposed", 1.0)
    by_p, by_time = 0, int(np.argmin(t_p))
    best = int(np.argmax(scores))
    assert best != by_p  # the time term changed the choice
    plan = _act(_controller(graph, horizon_s=1.0), _observation(state))
    assert plan.params == params[best] and plan.params != params[by_p]
    assert by_time == best or t_p[best] > t_p[by_time]


@pytest.mark.parametrize(
    ("formulation", "horizon_s", "state"),
    [("proposed", 0.5, "on_cycle"), ("proposed", 0.3, "near_origin"), ("legacy", 0.5, "scattered")],
    ids=["proposed-on-cycle", "proposed-near-origin", "legacy-scattered"],
)
def test_nothing_converges_keeps_the_running_gait(graph, formulation, horizon_s, state):
    _, _, scores = _expected(graph, STATES[state], formulation, horizon_s)
    assert not np.isfinite(scores).any()
    plan = _act(_controller(graph, formulation, horizon_s), _observation(STATES[state]))
    assert plan.params == RUNNING
    assert plan.formulation == formulation
    assert plan.T_P is None
    summary = {k: plan.info[k] for k in ("kept", "candidates", "survivors", "B_query")}
    assert summary == {"kept": True, "candidates": TOP_K, "survivors": 0, "B_query": B_PER_M}
    assert plan.info["candidate_T_P"] == plan.info["candidate_s"] == [None] * TOP_K


def test_at_the_start_every_candidate_is_on_its_cycle_and_the_most_probable_runs(graph):
    params, _, _ = _expected(graph, STATES["on_cycle"], "proposed", 0.3)
    plan = _act(_controller(graph, horizon_s=0.3), _observation(None, params=None))
    assert plan.params == params[0]
    assert plan.T_P == 0.0
    assert plan.info["survivors"] == TOP_K


def test_negative_curvature_filters_the_mirrored_candidates(graph):
    state = STATES["near_origin"]
    params, _, scores = _expected(graph, state, "proposed", 0.5)
    mirrored = [p.mirrored() for p in params]
    t_p = convergence_times(state, mirrored, "proposed", CPGConfig(horizon_s=0.5))
    plan = _act(_controller(graph, horizon_s=0.5), _observation(state, b=-B_PER_M))
    assert math.isfinite(t_p[mirrored.index(plan.params)])
    assert plan.params in mirrored and plan.params not in params
    assert mirrored[int(np.argmax(scores))] == plan.params  # mirroring keeps T_P and p


def test_no_episode_executes_a_candidate_that_fails_the_filter():
    # a real episode whose controller filters with a 0.7 s horizon: every replan either
    # executes a candidate whose T_P is within it or keeps the running parameters
    horizon_s = 0.7
    config = EpisodeConfig(
        path=builtin_path(1),
        controller="proposed",
        controller_options={
            "graph_file": str(pretrained_path("fig5")),
            "cpg_config": CPGConfig(horizon_s=horizon_s),
        },
        time_limit_s=6.0,
        replan_period_s=0.5,
        seed=0,
    )
    replans = run_episode(config).replans
    assert len(replans) >= 8
    kept = 0
    for previous, replan in zip(replans, replans[1:]):
        if replan["params"] == previous["params"]:
            kept += 1
            continue
        assert replan["T_P"] is not None and replan["T_P"] <= horizon_s + 1e-9
    assert kept < len(replans) - 1  # some replans did switch gait


def test_the_probability_weight_is_applied(graph):
    # legacy, 2 s, scattered: the paper's weights pick the fastest survivor, a heavy
    # probability weight the most probable one
    state = STATES["scattered"]
    _, _, paper = _expected(graph, state, "legacy", 2.0)
    params, _, heavy = _expected(graph, state, "legacy", 2.0, prob_weight=5.0)
    assert int(np.argmax(heavy)) != int(np.argmax(paper))
    controller = _controller(graph, "legacy", 2.0, prob_weight=5.0)
    assert _act(controller, _observation(state)).params == params[int(np.argmax(heavy))]


def test_nothing_converges_and_nothing_runs_yet_gives_the_most_probable(graph):
    # a state but no running parameters (a caller's first plan from a given state):
    # there is no gait to keep, so the most probable candidate runs, with no T_P
    params, _, scores = _expected(graph, STATES["on_cycle"], "proposed", 0.5)
    assert not np.isfinite(scores).any()
    plan = _act(_controller(graph, horizon_s=0.5), _observation(STATES["on_cycle"], params=None))
    assert plan.params == params[0]
    assert plan.T_P is None and plan.info["kept"] is False and plan.info["survivors"] == 0


def test_without_its_own_cpg_config_the_filter_uses_the_envs(graph):
    # the same case as test_the_executed_candidate... with the 0.5 s horizon given by the
    # observation (the env's CPGConfig) instead of the controller's option
    state = STATES["near_origin"]
    params, _, scores = _expected(graph, state, "proposed", 0.5)
    controller = _controller(graph, horizon_s=0.5)
    controller.cpg_config = None  # as built without the option
    observation = Observation(
        1.0, (0.0, 0.0, 0.0), E_M, B_PER_M, state, RUNNING, "proposed", CPGConfig(horizon_s=0.5)
    )
    plan = _act(controller, observation)
    assert plan.info["survivors"] == int(np.isfinite(scores).sum()) < TOP_K
    assert plan.params == params[int(np.argmax(scores))]


def test_an_episodes_cpg_config_reaches_the_controllers_filter():
    # EpisodeConfig.cpg_config (the env's CPG) sets the horizon the filter drops against
    horizon_s = 0.7
    config = EpisodeConfig(
        path=builtin_path(1),
        controller="proposed",
        controller_options={"graph_file": str(pretrained_path("fig5"))},
        cpg_config=CPGConfig(horizon_s=horizon_s),
        time_limit_s=4.0,
        replan_period_s=0.5,
        seed=0,
    )
    replans = run_episode(config).replans
    scored = [t for r in replans[1:] for t in r["candidate_T_P"] if t is not None]
    assert scored and max(scored) <= horizon_s + 1e-9
