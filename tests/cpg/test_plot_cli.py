from __future__ import annotations

import json

import pytest

from cpg.plot import cpg_figure_data
from gaitgraph.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


def test_plot_cpg_writes_a_png_and_shows_the_legacy_defect(tmp_path, capsys):
    out = tmp_path / "cpg.png"
    with pytest.raises(SystemExit) as exc:
        main(["plot", "cpg", "--formulation", "legacy", "--out", str(out), "--json"])
    assert exc.value.code == 0
    assert out.read_bytes()[:8] == PNG
    summary = json.loads(capsys.readouterr().out)
    assert summary["formulation"] == "legacy" and summary["gait"] == "tripod"
    assert summary["runs_off_curve"] >= 1  # some of the 40 runs end off the curve (Fig. 3a)
    proposed = cpg_figure_data("proposed", "tripod", seed=0)
    assert proposed["runs_off_curve"] == 0
    ratio = summary["max_deviation_after_transient"] / proposed["max_deviation_after_transient"]
    assert ratio >= 10.0


def test_bad_gait_exits_2_with_one_line(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plot", "cpg", "--gait", "gallop", "--out", "x.png"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert "--gait" in err


def test_bad_output_folder_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plot", "cpg", "--out", str(tmp_path / "missing" / "f.png")])
    assert exc.value.code == 2
    assert "does not exist" in capsys.readouterr().err
