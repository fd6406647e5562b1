"""The options the ablations run (configs/ablation.toml, issue 19): each takes one of the
paper's mechanisms out of the proposed controller, or adds one to Kent et al., and
records what the filter and s(P) did to the choice."""

from __future__ import annotations

import numpy as np
import pytest

from cpg import CPG, CPGConfig, GaitParams, candidate_scores, convergence_times
from pgm.infer import infer
from pgm.spec import load_graph
from sim.control.controllers import Observation, make_controller
from training.models import pretrained_path

RUNNING = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.1, h=0.2)


@pytest.fixture(scope="module")
def fig5_file():
    return str(pretrained_path("fig5"))


@pytest.fixture(scope="module")
def fig5(fig5_file):
    return load_graph(fig5_file)


def _running_state() -> np.ndarray:
    """The oscillator state of RUNNING 0.4 s into its cycle (a real, mid-gait state)."""
    return CPG(RUNNING).advance(0.4)


def _obs(e: float, b: float, state=None, params=None, formulation="proposed") -> Observation:
    return Observation(1.0, (0.0, 0.0, 0.0), e, b, state, params, formulation)


def test_without_the_filter_the_proposed_controller_executes_the_most_probable(fig5_file, fig5):
    plain = make_controller("proposed", {"graph_file": fig5_file, "filter": False})
    plan = plain.act(_obs(0.05, 0.3, _running_state(), RUNNING))
    best = infer(fig5, {"E": 0.05, "B": 0.3}, 4, "beam").best
    assert plan.params == GaitParams.from_assignment({k: float(v) for k, v in best.items()})
    assert "survivors" not in plan.info  # nothing was simulated


def test_fixing_d_by_evidence_only_returns_ellipses(fig5_file):
    fixed = make_controller("proposed", {"graph_file": fig5_file, "evidence": {"d": 2.0}})
    free = make_controller("proposed", {"graph_file": fig5_file})
    # at E = 0.1 the free graph's best candidates include rectangles (d = 8)
    free_ds = {p.d for p in free._candidates(_obs(0.1, 0.0))[0]}
    assert 8.0 in free_ds
    params, probs = fixed._candidates(_obs(0.1, 0.0))
    assert {p.d for p in params} == {2.0}
    assert probs.sum() == pytest.approx(1.0)


def test_an_unknown_evidence_value_is_refused_when_the_controller_is_made(fig5_file):
    with pytest.raises(Exception, match="d"):
        make_controller("proposed", {"graph_file": fig5_file, "evidence": {"d": 3.0}})


def test_the_horizon_option_replaces_the_filters_horizon(fig5_file):
    state = _running_state()
    short = make_controller("proposed", {"graph_file": fig5_file, "horizon_s": 0.05})
    plan = short.act(_obs(0.05, 0.3, state, RUNNING))
    t_p = [v for v in plan.info["candidate_T_P"] if v is not None]
    assert all(v <= 0.05 for v in t_p)  # none converges later than the horizon
    params, _ = short._candidates(_obs(0.05, 0.3))
    full = convergence_times(state, params, "proposed", CPGConfig(horizon_s=2.0))
    assert np.sum(np.isfinite(full)) > len(t_p)  # the 2 s horizon keeps more


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), "2"])
def test_a_bad_horizon_is_refused_naming_it(fig5_file, bad):
    with pytest.raises(ValueError, match="horizon_s"):
        make_controller("proposed", {"graph_file": fig5_file, "horizon_s": bad})


def test_each_decision_records_what_the_filter_and_s_p_changed(fig5_file):
    controller = make_controller("proposed", {"graph_file": fig5_file, "top_k": 8})
    state = _running_state()
    seen_changes = 0
    for b in (0.0, 0.2, 0.4, 0.7, 1.0):
        obs = _obs(0.05, b, state, RUNNING)
        info = controller.act(obs).info
        params, probs = controller._candidates(obs)
        t_p = convergence_times(state, params, "proposed", CPGConfig())
        scores = candidate_scores(probs, t_p, horizon_s=2.0)
        alive = np.flatnonzero(np.isfinite(scores))
        first = int(alive[0])
        chosen = int(np.argmax(scores))
        assert probs[first] == probs[alive].max()  # the first survivor is the most probable
        assert info["most_probable_survivor"] == first
        assert info["chosen"] == chosen
        assert info["filter_changed"] == (first != 0)
        assert info["sp_changed"] == (chosen != first)
        seen_changes += info["sp_changed"]
    assert seen_changes >= 1  # the T_P term does change a choice among these


def test_the_no_time_term_variant_executes_the_most_probable_survivor(fig5_file):
    controller = make_controller("proposed", {"graph_file": fig5_file, "time_weight": 0.0})
    info = controller.act(_obs(0.05, 0.4, _running_state(), RUNNING)).info
    assert info["chosen"] == info["most_probable_survivor"]
    assert info["sp_changed"] is False


def test_kent_with_the_filter_scores_candidates_on_the_legacy_cpg():
    kent_file = str(pretrained_path("kent2021"))
    controller = make_controller("kent2021", {"graph_file": kent_file, "filter": True})
    assert controller.formulation == "legacy" and controller.top_k == 4
    plan = controller.act(_obs(0.05, 0.4, _running_state(), RUNNING, "legacy"))
    assert plan.info["candidates"] == 4 and "sp_changed" in plan.info
    on_new = make_controller("kent2021", {"graph_file": kent_file, "formulation": "proposed"})
    assert on_new.formulation == "proposed" and on_new.top_k == 1 and not on_new.use_filter


def test_an_unknown_formulation_is_refused_naming_it(fig5_file):
    with pytest.raises(ValueError, match="formulation"):
        make_controller("proposed", {"graph_file": fig5_file, "formulation": "newest"})


def test_the_baseline_takes_the_curvature_feedback_and_is_off_by_default():
    on = make_controller("baseline", {"curvature_gain": 0.5})
    off = make_controller("baseline")
    first = Observation(0.0, (0.0, 0.0, 0.0), 0.0, 0.3, None, None, "proposed")
    second = Observation(1.0, (0.5, 0.0, 0.0), 0.0, 0.3, None, None, "proposed")
    for c in (on, off):
        c.act(first)
    # the robot walked 0.5 m straight when asked for 0.3 1/m: on asks for 0.3 + 0.5 * 0.3
    assert on.act(second).info["B_query"] == pytest.approx(0.45)
    assert on.act(second).params.a1 < off.act(second).params.a1  # a tighter left turn
    assert off.act(second).info == {}
    on.reset(1)
    assert on.act(first).info["B_query"] == pytest.approx(0.3)
