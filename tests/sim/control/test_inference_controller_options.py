"""The inference controllers' options and context handling, on the shipped models:
clipping of E and |B| to the trained range, non-finite inputs, option validation, and
what each factory builds (SPEC §6.7)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cpg import GaitParams
from pgm import FactorGraph, SpecError, TabularFactor, Variable
from pgm.infer import infer
from pgm.spec import load_graph
from sim.control.controllers import Observation, Plan, make_controller
from sim.control.inference_controllers import InferenceController, trained_context_range
from training.models import models_dir, pretrained_path

FAR_STATE = np.full((6, 2), 1e-3)
RUNNING = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.1, h=0.2)


def _act(controller, observation: Observation) -> Plan:
    """The one call into a controller: the method's name is written only here."""
    return controller.act(observation)


@pytest.fixture(scope="module")
def kent():
    return load_graph(str(pretrained_path("kent2021")))


def _map(graph, e, b):
    """The graph's MAP at (E, B), as the kent2021 controller executes it (d = 2)."""
    return GaitParams.from_assignment({"d": 2.0, **infer(graph, {"E": e, "B": b}, 1).best})


def _kent(graph, **options):
    return InferenceController(
        "kent2021", "legacy", False, graph=graph, backend="exact", top_k=1,
        curvature_gain=0.0, **options,
    )  # fmt: skip


def _obs(e, b, state=None, params=None):
    return Observation(1.0, (0.0, 0.0, 0.0), e, b, state, params, "legacy")


@pytest.mark.parametrize(
    ("e", "b", "clipped_e", "clipped_b"),
    [(0.5, 0.3, 0.1, 0.3), (-0.2, 0.3, 0.0, 0.3), (0.05, 3.0, 0.05, 1.0)],
    ids=["E-above", "E-below", "B-above"],
)
def test_contexts_are_clipped_to_the_trained_range(kent, e, b, clipped_e, clipped_b):
    assert _map(kent, e, b) != _map(kent, clipped_e, clipped_b)  # clipping matters here
    plan = _act(_kent(kent), _obs(e, b))
    assert plan.params == _map(kent, clipped_e, clipped_b)


def test_a_custom_context_range_replaces_the_default_for_its_variable(kent):
    controller = _kent(kent, context_range={"E": (0.0, 0.05)})
    assert _map(kent, 0.1, 0.3) != _map(kent, 0.05, 0.3)
    assert _act(controller, _obs(0.1, 0.3)).params == _map(kent, 0.05, 0.3)
    # B keeps the default range
    assert _act(controller, _obs(0.02, 3.0)).params == _map(kent, 0.02, 1.0)


def _copy_model(tmp_path, name: str, context_range=None):
    """The shipped model copied under tmp_path; its fit report replaced by one that
    records ``context_range`` (None: no report at all)."""
    import shutil

    spec = pretrained_path(name)
    for sibling in spec.parent.glob(spec.stem + ".*"):
        if not sibling.name.endswith(".fit.json"):
            shutil.copy(sibling, tmp_path / sibling.name)
    if context_range is not None:
        (tmp_path / f"{name}.fit.json").write_text(json.dumps({"context_range": context_range}))
    return tmp_path / spec.name


def test_the_range_recorded_by_the_fit_report_is_the_default_clipping(kent, tmp_path):
    spec = _copy_model(tmp_path, "kent2021", {"E": [0.0, 0.25], "B": [0.0, 1.0]})
    assert trained_context_range(spec) == {"E": (0.0, 0.25), "B": (0.0, 1.0)}
    controller = InferenceController(
        "kent2021", "legacy", False, graph_file=str(spec), backend="exact", top_k=1
    )
    assert _map(kent, 0.2, 0.3) != _map(kent, 0.1, 0.3)  # the wider range matters here
    assert _act(controller, _obs(0.2, 0.3)).params == _map(kent, 0.2, 0.3)
    assert _act(controller, _obs(0.4, 0.3)).params == _map(kent, 0.25, 0.3)


def test_a_spec_without_a_fit_report_keeps_the_paper_range(kent, tmp_path):
    spec = _copy_model(tmp_path, "kent2021")
    assert trained_context_range(spec) == {"E": (0.0, 0.1), "B": (0.0, 1.0)}
    controller = InferenceController(
        "kent2021", "legacy", False, graph_file=str(spec), backend="exact", top_k=1
    )
    assert _act(controller, _obs(0.2, 0.3)).params == _map(kent, 0.1, 0.3)


@pytest.mark.parametrize(
    "bad", [[0.3, 0.1], [0.0], "0..1", [0.0, math.inf]], ids=["reversed", "one", "text", "inf"]
)
def test_a_bad_recorded_range_names_the_report_and_the_context(tmp_path, bad):
    spec = _copy_model(tmp_path, "kent2021", {"E": bad})
    with pytest.raises(ValueError, match=r"kent2021\.fit\.json: context_range\.E: expected"):
        trained_context_range(spec)


def test_the_shipped_reports_record_no_range_or_the_paper_range():
    # the paper-range models were fitted on E <= 0.1 m: clipping there is unchanged
    for name in ("fig5", "kent2021", "fig5_legacy"):
        assert trained_context_range(models_dir() / f"{name}.json")["E"] == (0.0, 0.1)


def test_non_finite_contexts_fall_to_the_bottom_of_their_range(kent):
    plan = _act(_kent(kent), _obs(math.nan, 0.3))
    assert plan.params == _map(kent, 0.0, 0.3)
    plan = _act(_kent(kent), _obs(0.05, math.nan))
    assert plan.params == _map(kent, 0.05, 0.0)
    assert math.isnan(plan.info["B_query"])


def test_negative_curvature_is_asked_as_its_magnitude_and_mirrored(kent):
    plan = _act(_kent(kent), _obs(0.05, -0.5))
    assert plan.params == _map(kent, 0.05, 0.5).mirrored()
    assert plan.params != _map(kent, 0.05, -0.5)


def test_kent2021_never_filters_even_from_a_state_where_nothing_converges(kent):
    plan = _act(_kent(kent), _obs(0.05, 0.3, FAR_STATE, RUNNING))
    assert plan.params == _map(kent, 0.05, 0.3)
    assert plan.formulation == "legacy" and plan.T_P is None
    assert plan.info == {"B_query": 0.3}


def test_the_factories_build_the_papers_two_controllers():
    kent = make_controller("kent2021", {"graph_file": str(pretrained_path("kent2021"))})
    assert (kent.name, kent.formulation, kent.use_filter, kent.top_k) == (
        "kent2021",
        "legacy",
        False,
        1,
    )
    proposed = make_controller("proposed", {"graph_file": str(pretrained_path("fig5"))})
    assert (proposed.name, proposed.formulation, proposed.use_filter, proposed.top_k) == (
        "proposed",
        "proposed",
        True,
        4,
    )
    assert (proposed.prob_weight, proposed.time_weight) == (1.0, 0.1)
    assert proposed.backend.name == "beam" and proposed.backend.width == 16
    plan = _act(proposed, _obs(0.05, 0.3, FAR_STATE, RUNNING))
    assert plan.info["candidates"] == 4
    wide = make_controller(
        "proposed",
        {"graph_file": str(pretrained_path("fig5")), "backend_options": {"width": 4}},
    )
    assert wide.backend.width == 4


@pytest.mark.parametrize("top_k", [0, -1, 2.5, True, "4"])
def test_top_k_must_be_a_positive_integer(top_k):
    with pytest.raises(
        ValueError, match=r"^proposed controller: top_k must be a positive integer, got .+$"
    ):
        make_controller("proposed", {"graph_file": str(pretrained_path("fig5")), "top_k": top_k})


def test_a_graph_that_needs_other_contexts_is_refused():
    graph = FactorGraph(
        [Variable("a1", [0.1, 0.15])],
        [TabularFactor("t", ["a1"], np.zeros(2))],
        contexts=["E", "slope"],
    )
    with pytest.raises(
        ValueError, match=r"^kent2021 controller: the graph needs unknown contexts \{'slope'\}$"
    ):
        _kent(graph)


def test_a_missing_graph_file_names_the_option():
    with pytest.raises(
        ValueError,
        match=r"^option 'graph_file' is required: the spec file of a trained graph \(e\.g\. "
        r"str\(training\.models\.pretrained_path\('fig5'\)\)\)$",
    ):
        make_controller("kent2021", {"graph_file": None})


def test_zero_curvature_is_not_mirrored(kent):
    straight = _map(kent, 0.05, 0.0)
    assert straight != straight.mirrored()
    assert _act(_kent(kent), _obs(0.05, 0.0)).params == straight


def test_the_backend_option_is_the_search_that_is_run(kent):
    # a width-1 beam is greedy: on this context it misses the MAP that exact finds
    greedy = infer(kent, {"E": 0.05, "B": 0.2}, 1, "beam", width=1).best
    assert greedy != infer(kent, {"E": 0.05, "B": 0.2}, 1, "exact").best
    controller = InferenceController(
        "kent2021", "legacy", False, graph=kent, backend="beam", backend_options={"width": 1},
        top_k=1, curvature_gain=0.0,
    )  # fmt: skip
    assert _act(controller, _obs(0.05, 0.2)).params == GaitParams.from_assignment(
        {"d": 2.0, **greedy}
    )


def test_the_graph_is_asked_for_the_corrected_curvature_and_reset_forgets_it(kent):
    controller = InferenceController(
        "kent2021", "legacy", False, graph=kent, backend="exact", top_k=1, curvature_gain=0.5
    )
    _act(controller, Observation(0.0, (0.0, 0.0, 0.0), 0.05, 0.1, None, None, "legacy"))
    # 1 s later, 0.5 m straight ahead: 0.1 1/m short, so the graph is asked for 0.15
    moved = Observation(1.0, (0.5, 0.0, 0.0), 0.05, 0.1, None, None, "legacy")
    assert _map(kent, 0.05, 0.15) != _map(kent, 0.05, 0.1)
    plan = _act(controller, moved)
    assert plan.info["B_query"] == pytest.approx(0.15)
    assert plan.params == _map(kent, 0.05, 0.15)
    controller.reset(seed=1)  # a new episode: no walked curvature to correct yet
    _act(controller, Observation(0.0, (0.0, 0.0, 0.0), 0.05, 0.1, None, None, "legacy"))
    again = _act(controller, moved)
    assert again.info["B_query"] == pytest.approx(0.15)  # the same correction, not doubled
    controller.reset(seed=2)
    fresh = _act(controller, moved)
    assert fresh.info["B_query"] == pytest.approx(0.1) and fresh.params == _map(kent, 0.05, 0.1)


def test_a_missing_spec_file_gives_the_loaders_error_naming_it(tmp_path):
    missing = tmp_path / "nothing.json"
    with pytest.raises(FileNotFoundError, match=f"spec file not found: {missing}"):
        make_controller("kent2021", {"graph_file": str(missing)})


def test_the_weights_beside_the_spec_are_part_of_its_identity(tmp_path):
    # a graph is loaded once per content: other weights beside the same spec load anew,
    # while an unrelated file, or a folder with the spec's stem, changes nothing
    import shutil

    source = pretrained_path("kent2021")
    for sibling in source.parent.glob(source.stem + ".*"):
        shutil.copy(sibling, tmp_path / sibling.name)
    spec = str(tmp_path / source.name)
    (tmp_path / (source.stem + ".notes")).mkdir()
    first = make_controller("kent2021", {"graph_file": spec})
    (tmp_path / "unrelated.txt").write_text("x")
    assert make_controller("kent2021", {"graph_file": spec}).graph is first.graph
    weights = tmp_path / (source.stem + ".safetensors")
    weights.write_bytes(weights.read_bytes())  # same bytes: same content, same graph
    assert make_controller("kent2021", {"graph_file": spec}).graph is first.graph
    other = pretrained_path("fig5").with_suffix(".safetensors")
    shutil.copy(other, weights)  # other bytes beside the same spec
    with pytest.raises(SpecError, match="tensors for unknown neural factor 'd'"):
        make_controller("kent2021", {"graph_file": spec})
