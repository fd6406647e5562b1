from __future__ import annotations

import subprocess
import sys

import pytest

#: A hang guard, not the budget: SPEC §9's "SIGINT to exit <= 5 s" is measured by
#: benchmarks/interrupt_resume.py; on a loaded 2-core CI machine ray's shutdown alone
#: has taken 5-7 s, so a timed bound here would fail for the load, not for a hang.
EXIT_GUARD_S = 30.0


def test_plot_field_writes_png(tmp_path, cli_main):
    out = tmp_path / "f.png"
    code, _, err = cli_main("plot", "field", "--curvature", "0.4", "--out", str(out))
    assert code == 0, err
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_field_rejects_negative_curvature_in_one_line(tmp_path, cli_main):
    code, _, err = cli_main("plot", "field", "--curvature", "-1", "--out", str(tmp_path / "f.png"))
    assert code == 2
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert "--curvature" in err


# --- train ga / train fit from the command line (issue 10 §1, §3) ---------------------

_GA_TINY = ("train", "ga", "--cpg", "proposed", "--population", "4", "--generations", "2",
            "--environments", "0,0.05", "--behaviours", "0.4", "--rollout-s", "3",
            "--executor", "serial", "--no-progress")  # fmt: skip


@pytest.fixture(scope="module")
def ga_reference(tmp_path_factory, cli_main):
    """The mapping of an uninterrupted tiny GA (2 combinations x 4 x 2 generations)."""
    reference = tmp_path_factory.mktemp("ga") / "mapping.csv"
    code, _, err = cli_main(*_GA_TINY, "--out", str(reference))
    assert code == 0, err
    return reference


def test_ga_interrupted_by_sigint_resumes_to_the_uninterrupted_mapping(
    cli_main, ga_reference, tmp_path
):
    import json
    import os
    import shlex
    import signal
    import time

    reference = ga_reference
    out = tmp_path / "run" / "mapping.csv"
    checkpoint = out.with_name("mapping.checkpoint.json")
    process = subprocess.Popen(
        [sys.executable, "-m", "gaitgraph.cli", *_GA_TINY, "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert process.poll() is None, "the GA ended before it could be interrupted"
    sent = time.monotonic()
    os.killpg(process.pid, signal.SIGINT)  # generation 1 is in flight
    _, stderr = process.communicate(timeout=60)
    exit_s = time.monotonic() - sent
    assert process.returncode == 130, stderr
    assert exit_s < EXIT_GUARD_S
    assert not out.exists()  # no mapping from a half-run GA
    assert json.loads(checkpoint.read_text())["generation"] == 0  # intact, generation 0
    (line,) = [x for x in stderr.splitlines() if x.startswith("gaitgraph:")]
    assert "generations 0..0 done" in line
    args = shlex.split(line.split("resume with: ", 1)[1])
    code, _, err = cli_main(*args[1:])
    assert code == 0, err
    assert out.read_text() == reference.read_text()
    saved = json.loads(checkpoint.read_text())
    assert (
        saved["archive"] == json.loads(reference.with_name(checkpoint.name).read_text())["archive"]
    )


def test_ga_refuses_to_overwrite_a_checkpoint_or_resume_with_other_settings(cli_main, tmp_path):
    import json

    from cpg import DEFAULT_DOMAINS
    from training.ga import GAConfig

    out = tmp_path / "mapping.csv"
    checkpoint = tmp_path / "mapping.checkpoint.json"
    made_with = GAConfig(
        formulation="proposed", domains={k: tuple(v) for k, v in DEFAULT_DOMAINS.items()},
        population=6, generations=2, environments=(0.0, 0.05), behaviours=(0.4,),
    )  # fmt: skip
    checkpoint.write_text(
        json.dumps({"version": 1, "config": made_with.to_json(), "generation": 0, "archive": {}})
    )
    code, _, err = cli_main(*_GA_TINY, "--out", str(out))
    assert code == 2 and "--resume" in err and "Traceback" not in err
    code, _, err = cli_main(*_GA_TINY, "--out", str(out), "--resume")
    assert code == 2 and "population" in err
    assert len(err.strip().splitlines()) == 1


def test_train_fit_from_the_command_line_writes_a_loadable_model(cli_main, ga_reference, tmp_path):
    import json

    from pgm.spec import load_graph

    mapping = ga_reference
    code, stdout, err = cli_main(
        "train", "fit", "--graph", "fig5", "--mapping", str(mapping), "--out-dir",
        str(tmp_path / "models"), "--epochs", "3", "--weight-decay", "0.01", "--json",
    )  # fmt: skip
    assert code == 0, err
    (fit,) = json.loads(stdout)["fits"]
    assert fit["rows"] == 14  # 2 combinations x 7 rows
    graph = load_graph(fit["spec"])
    assert {"d", "k2", "a1", "b", "h"} <= {v.name for v in graph.variables}


def test_train_fit_name_writes_beside_the_preset_and_records_the_context_range(
    cli_main, ga_reference, tmp_path
):
    import csv
    import json

    from sim.control.inference_controllers import trained_context_range

    out = tmp_path / "models"
    code, stdout, err = cli_main(
        "train", "fit", "--graph", "fig5", "--mapping", str(ga_reference), "--out-dir",
        str(out), "--epochs", "3", "--weight-decay", "0.01", "--name", "fig5_range", "--json",
    )  # fmt: skip
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == [
        "fig5_range.fit.json", "fig5_range.json", "fig5_range.safetensors"
    ]  # fmt: skip
    (fit,) = json.loads(stdout)["fits"]
    with ga_reference.open() as f:
        rows = list(csv.DictReader(f))
    e = sorted(float(r["E"]) for r in rows)
    b = sorted(float(r["B"]) for r in rows)
    assert fit["context_range"] == {"E": [e[0], e[-1]], "B": [b[0], b[-1]]}
    assert trained_context_range(out / "fig5_range.json") == {
        "E": (e[0], e[-1]), "B": (b[0], b[-1])
    }  # fmt: skip
    code, _, err = cli_main("train", "fit", "--graph", "fig5", "--mapping", str(ga_reference),
                            "--out-dir", str(out), "--epochs", "1", "--weight-decay", "0.01",
                            "--name", "a/b")  # fmt: skip
    assert code == 2 and "name" in err and "Traceback" not in err
    code, _, err = cli_main("train", "fit", "--name", "x")
    assert code == 2 and "--name: give one per --graph (2), got 1" in err


def test_train_fit_cross_validates_batched_by_default_and_sequentially_on_request(
    cli_main, ga_reference, tmp_path
):
    import json

    fits = {}
    for flag in ((), ("--sequential-cv",)):
        out = tmp_path / ("seq" if flag else "batched")
        code, stdout, err = cli_main(
            "train", "fit", "--graph", "fig5", "--mapping", str(ga_reference), "--out-dir",
            str(out), "--epochs", "5", *flag, "--json",
        )  # fmt: skip
        assert code == 0, err
        (fit,) = json.loads(stdout)["fits"]
        fits[fit["cross_validation"]] = json.loads((out / "fig5.fit.json").read_text())
    batched, seq = fits["batched"], fits["sequential"]
    assert batched["weight_decay_selection"]["chosen"] == seq["weight_decay_selection"]["chosen"]
    for f, table in seq["weight_decay_selection"]["cv_loglik"].items():
        for w, value in table.items():
            got = batched["weight_decay_selection"]["cv_loglik"][f][w]
            assert abs(got - value) <= 1e-5, (f, w)


def test_an_interrupt_before_the_first_checkpoint_says_to_run_again(tmp_path):
    from gaitgraph.commands.training_commands import ga_interrupted_message

    argv = ["train", "ga", "--cpg", "proposed", "--out", str(tmp_path / "m.csv")]
    checkpoint = tmp_path / "m.checkpoint.json"
    message = ga_interrupted_message([], checkpoint, argv)
    assert "nothing saved; run again with: gaitgraph train ga" in message
    assert "--resume" not in message  # it would be refused: no checkpoint to resume
    assert "\n" not in message
    checkpoint.write_text("{}")
    message = ga_interrupted_message([3, 4], checkpoint, argv)
    assert f"generations 0..4 done, checkpoint {checkpoint}; resume with:" in message
    assert message.endswith("--resume")
    assert "no new generation done" in ga_interrupted_message([], checkpoint, [*argv, "--resume"])


def test_train_ga_reads_a_config_and_refuses_a_bad_key(cli_main, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[ga]\npopulations = 3\n")
    code, _, err = cli_main("train", "ga", "--cpg", "proposed", "--config", str(bad))
    assert code == 2 and "populations" in err and len(err.strip().splitlines()) == 1
    bad.write_text('[ga.terrains.boards]\nkind = "boards"\nobstacle_height_m = 0.1\n')
    code, _, err = cli_main("train", "ga", "--cpg", "proposed", "--config", str(bad),
                            "--out", str(tmp_path / "m.csv"))  # fmt: skip
    assert code == 2 and "terrains.boards" in err and not (tmp_path / "m.csv").exists()
