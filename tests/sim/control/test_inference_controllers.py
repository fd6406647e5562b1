"""The inference controllers in real episodes (graphs with seeded, untrained networks
here; the trained shipped models are exercised by the evaluation tests)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpg import DEFAULT_DOMAINS, CPGConfig, GaitParams, convergence_times
from pgm.presets import fig5_graph, kent2021_graph
from pgm.spec import save_graph
from sim.control.controllers import Observation, make_controller
from sim.episodes.rollout import EpisodeConfig, run_episode
from sim.world.paths import builtin_path

DOMAINS = {k: list(v) for k, v in DEFAULT_DOMAINS.items()}


@pytest.fixture(scope="module")
def graph_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("graphs")
    save_graph(fig5_graph(DOMAINS, seed=3), d / "fig5.json")
    save_graph(kent2021_graph(DOMAINS, seed=3), d / "kent2021.json")
    return {"proposed": str(d / "fig5.json"), "kent2021": str(d / "kent2021.json")}


def _obs(state=None, params=None, b=0.3, e=0.02):
    return Observation(1.0, (0.0, 0.0, 0.0), e, b, state, params, "proposed")


def test_missing_graph_file_is_a_clear_error():
    with pytest.raises(ValueError, match="graph_file"):
        make_controller("proposed", {})


def test_proposed_only_executes_candidates_that_converge(graph_files):
    ctrl = make_controller("proposed", {"graph_file": graph_files["proposed"], "top_k": 32})
    rng = np.random.default_rng(0)
    running = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.1, h=0.2)
    for _ in range(5):
        state = rng.uniform(-0.15, 0.15, size=(6, 2))
        plan = ctrl.act(_obs(state, running))
        if plan.info["kept"]:
            assert plan.params == running
            continue
        config = CPGConfig()  # neither the controller nor the observation names one
        t_p = convergence_times(state, [plan.params], "proposed", config)[0]
        assert math.isfinite(t_p) and t_p <= config.horizon_s
        assert plan.T_P == pytest.approx(t_p)


def test_negative_curvature_gives_the_mirrored_answer(graph_files):
    ctrl = make_controller("kent2021", {"graph_file": graph_files["kent2021"]})
    left = ctrl.act(_obs(b=0.3)).params
    right = ctrl.act(_obs(b=-0.3)).params
    assert right == left.mirrored()


def test_kent2021_executes_the_map_on_the_legacy_cpg(graph_files):
    from pgm.infer import infer
    from pgm.spec import load_graph

    ctrl = make_controller("kent2021", {"graph_file": graph_files["kent2021"]})
    plan = ctrl.act(_obs(b=0.2, e=0.05))
    assert plan.formulation == "legacy"
    best = infer(load_graph(graph_files["kent2021"]), {"E": 0.05, "B": 0.2}, 1, "exact").best
    assert plan.params == GaitParams.from_assignment({"d": 2.0, **best})


@pytest.mark.parametrize("name", ["proposed", "kent2021"])
def test_controller_replans_at_the_configured_rate(graph_files, name):
    cfg = EpisodeConfig(
        path=builtin_path(1),
        controller=name,
        controller_options={"graph_file": graph_files[name]},
        time_limit_s=4.0,
        replan_period_s=0.5,
    )
    result = run_episode(cfg)
    assert result.failure_reason in (None, "time_limit"), result.failure_reason
    times = [r["t"] for r in result.replans]
    assert times == pytest.approx([0.5 * i for i in range(len(times))])
    assert len(times) == 8


@pytest.mark.parametrize("name", ["proposed", "kent2021"])
def test_curvature_feedback_corrects_the_b_the_graph_is_asked(graph_files, name):
    ctrl = make_controller(name, {"graph_file": graph_files[name], "curvature_gain": 0.5})
    first = ctrl.act(Observation(0.0, (0.0, 0.0, 0.0), 0.02, 0.4, None, None, "proposed"))
    assert first.info["B_query"] == pytest.approx(0.4)
    # One second later the robot has walked 0.5 m straight: 0.4 1/m short.
    second = ctrl.act(Observation(1.0, (0.5, 0.0, 0.0), 0.02, 0.4, None, None, "proposed"))
    assert second.info["B_query"] == pytest.approx(0.4 + 0.5 * 0.4)
    off = make_controller(name, {"graph_file": graph_files[name]})  # the default: the paper's loop
    off.act(Observation(0.0, (0.0, 0.0, 0.0), 0.02, 0.4, None, None, "proposed"))
    plan = off.act(Observation(1.0, (0.5, 0.0, 0.0), 0.02, 0.4, None, None, "proposed"))
    assert plan.info["B_query"] == pytest.approx(0.4)


def test_episodes_record_the_corrected_b(graph_files):
    path = builtin_path(2)
    result = run_episode(
        EpisodeConfig(
            path=path,
            controller="proposed",
            controller_options={"graph_file": graph_files["proposed"]},
            time_limit_s=4.0,
        )
    )
    assert result.failure_reason in (None, "time_limit")
    assert all("B_query" in r for r in result.replans)
    assert result.replans[0]["B_query"] == pytest.approx(result.replans[0]["B"])


def test_a_graph_file_is_loaded_once_per_process_and_again_when_it_changes(tmp_path):
    file = tmp_path / "fig5.json"
    save_graph(fig5_graph(DOMAINS, seed=11), file)
    first = make_controller("proposed", {"graph_file": str(file)})
    second = make_controller("proposed", {"graph_file": str(file)})
    assert first.graph is second.graph  # one load, shared by every episode of the worker
    save_graph(fig5_graph(DOMAINS, seed=12), file)  # other weights beside the same spec
    third = make_controller("proposed", {"graph_file": str(file)})
    assert third.graph is not first.graph
    assert first.act(_obs()).params != third.act(_obs()).params or not np.array_equal(
        first._candidates(_obs())[1], third._candidates(_obs())[1]
    )
