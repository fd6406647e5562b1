from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cpg.plot import cpg_figure_data
from gaitgraph.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


def test_figure_data_shows_the_legacy_defect_and_not_the_proposed_one():
    proposed = cpg_figure_data("proposed", "tripod", seed=0, runs=40)
    legacy = cpg_figure_data("legacy", "tripod", seed=0, runs=40)
    assert proposed["runs_off_curve"] == 0
    assert legacy["runs_off_curve"] >= 1
    assert legacy["max_deviation_after_transient"] >= 10 * proposed["max_deviation_after_transient"]


def test_plot_cpg_writes_a_png_with_json_summary(tmp_path, capsys):
    out = tmp_path / "cpg.png"
    with pytest.raises(SystemExit) as exc:
        main(
            [
                "plot",
                "cpg",
                "--formulation",
                "legacy",
                "--gait",
                "wave",
                "--out",
                str(out),
                "--json",
            ]
        )
    assert exc.value.code == 0
    assert out.read_bytes()[:8] == PNG
    summary = json.loads(capsys.readouterr().out)
    assert summary["formulation"] == "legacy" and summary["gait"] == "wave"


def test_bad_gait_exits_2_with_one_line():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "gaitgraph.cli",
            "plot",
            "cpg",
            "--gait",
            "gallop",
            "--out",
            "x.png",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "--gait" in r.stderr


def test_bad_output_folder_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plot", "cpg", "--out", str(tmp_path / "missing" / "f.png")])
    assert exc.value.code == 2
    assert "does not exist" in capsys.readouterr().err
