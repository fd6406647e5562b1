"""Named controller variants ([evaluate.variants.NAME], gaitgraph.protocol): a variant
runs its base controller with its own options, graph and perception, on the same seeds
and terrains as every other controller (the ablation's paired design), and its records
and settings carry its name."""

from __future__ import annotations

import pytest

from gaitgraph.errors import UserError
from gaitgraph.evaluation import run_evaluation
from gaitgraph.protocol import EvaluationSettings, plan_episodes, read_config, result_settings


def _settings(**variants) -> EvaluationSettings:
    return EvaluationSettings(
        controllers=("proposed", *variants),
        paths=("1",),
        terrains=("nonflat",),
        repeats=2,
        perception="depth_camera",
        variants=variants,
    )


def test_a_variant_runs_its_base_controller_on_the_same_episodes():
    settings = _settings(
        proposed_no_sp={"controller": "proposed", "options": {"filter": False}},
        proposed_truth={"controller": "proposed", "perception": "ground_truth"},
    )
    planned = plan_episodes(settings)
    by_name = {}
    for ep in planned:
        by_name.setdefault(ep.key[0], []).append(ep)
    assert set(by_name) == {"proposed", "proposed_no_sp", "proposed_truth"}
    for episodes in by_name.values():
        assert all(ep.config.controller == "proposed" for ep in episodes)
        # paired: the same seeds and terrains as the reference
        ref = by_name["proposed"]
        assert [ep.config.seed for ep in episodes] == [ep.config.seed for ep in ref]
        assert [ep.config.terrain for ep in episodes] == [ep.config.terrain for ep in ref]
    no_sp = dict(by_name["proposed_no_sp"][0].config.controller_options)
    assert no_sp["filter"] is False and "graph_file" in no_sp
    assert by_name["proposed_truth"][0].config.perception == "ground_truth"
    assert by_name["proposed"][0].config.perception == settings.perception
    names = result_settings(planned)
    assert names["controller.proposed_no_sp.variant_of"] == "proposed"
    assert names["controller.proposed_no_sp.filter"] is False
    assert names["controller.proposed_truth.perception"] == "ground_truth"


def test_a_variant_uses_its_own_graph_file(tmp_path):
    from cpg import DEFAULT_DOMAINS
    from pgm.presets import fig5_graph
    from pgm.spec import save_graph

    spec = tmp_path / "other.json"
    save_graph(fig5_graph({k: list(v) for k, v in DEFAULT_DOMAINS.items()}, seed=3), spec)
    settings = _settings(other={"controller": "proposed", "graph": str(spec)})
    planned = plan_episodes(settings)
    files = {ep.key[0]: dict(ep.config.controller_options)["graph_file"] for ep in planned}
    assert files["other"] == str(spec) and files["proposed"] != str(spec)


@pytest.mark.parametrize(
    "variant, word",
    [
        ({"controller": "nobody"}, "controller"),
        ({"controller": "proposed", "option": {}}, "option"),
        ({"controller": "proposed", "perception": "lidar"}, "perception"),
        ({"controller": "proposed", "options": {"horizon_s": -1.0}}, "horizon_s"),
        ({"controller": "proposed", "options": {"no_such": 1}}, "no_such"),
    ],
    ids=["base", "key", "perception", "option-value", "option-name"],
)
def test_a_bad_variant_is_refused_naming_what_is_wrong(variant, word):
    with pytest.raises(UserError, match=word):
        plan_episodes(_settings(v=variant))


def test_a_variant_may_not_take_a_registered_controllers_name():
    with pytest.raises(UserError, match="registered"):
        EvaluationSettings(
            controllers=("baseline",), variants={"kent2021": {"controller": "proposed"}}
        )


def test_a_variant_in_a_config_file_is_checked_when_read(tmp_path):
    file = tmp_path / "v.toml"
    file.write_text('[evaluate.variants.x]\ncontroller = "proposed"\nperceptoin = "ground_truth"\n')
    with pytest.raises(UserError, match="perceptoin"):
        read_config(file)


def test_records_of_a_variant_carry_its_name(tmp_path):
    settings = EvaluationSettings(
        controllers=("baseline", "baseline_feedback"),
        paths=("1",),
        terrains=("flat",),
        repeats=1,
        executor="serial",
        time_limit_s=4.0,
        variants={"baseline_feedback": {"controller": "baseline",
                                        "options": {"curvature_gain": 0.5}}},
    )  # fmt: skip
    result = run_evaluation(settings, tmp_path / "out")
    assert [c["controller"] for c in result.cells] == ["baseline", "baseline_feedback"]
    from gaitgraph.episode_store import read_records

    records = read_records(tmp_path / "out")
    feedback = [r for r in records if r["controller"] == "baseline_feedback"][0]
    assert all("B_query" in r for r in feedback["replans"])  # the variant's option ran
    plain = [r for r in records if r["controller"] == "baseline"][0]
    assert all("B_query" not in r for r in plain["replans"])


ABLATION_CONFIG = """
[evaluate]
controllers = ["baseline", "baseline_feedback"]
paths = [1]
terrains = ["flat"]
repeats = 2
executor = "serial"
time_limit_s = 3.0

[evaluate.variants.baseline_feedback]
controller = "baseline"
options = { curvature_gain = 0.5 }

[[ablation.comparisons]]
effect = "curvature feedback on"
family = "ours"
reference = "baseline"
variant = "baseline_feedback"
"""


def test_an_ablation_config_writes_its_paired_report_and_report_rebuilds_it(tmp_path):
    from gaitgraph.cli import main as cli_main

    config = tmp_path / "ablation.toml"
    config.write_text(ABLATION_CONFIG)
    settings = EvaluationSettings.from_table(read_config(config))
    assert [c.variant for c in settings.ablation] == ["baseline_feedback"]
    out = tmp_path / "out"
    run_evaluation(settings, out)
    text = (out / "ablation.md").read_text()
    assert "baseline_feedback − baseline" in text and "| flat | 2 |" in text
    assert (out / "forest.png").stat().st_size > 0
    (out / "ablation.md").unlink()
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["report", str(out)])
    assert exit_info.value.code in (0, None)
    assert (out / "ablation.md").read_text() == text  # from the folder alone


def test_an_ablation_comparing_a_variant_the_run_lacks_is_refused_before_it_runs(tmp_path):
    config = tmp_path / "ablation.toml"
    config.write_text(ABLATION_CONFIG.replace('variant = "baseline_feedback"', 'variant = "x"'))
    settings = EvaluationSettings.from_table(read_config(config))
    with pytest.raises(UserError, match="'x' is compared"):
        run_evaluation(settings, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_malformed_ablation_table_is_refused_naming_it(tmp_path):
    config = tmp_path / "ablation.toml"
    config.write_text(ABLATION_CONFIG.replace('family = "ours"', 'familly = "ours"'))
    with pytest.raises(UserError, match="familly"):
        read_config(config)
