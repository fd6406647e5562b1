"""configs/quick.toml end to end (issue 6): every controller, both terrains, on a
shortened path given with --path-file (the command's ``main`` in the test process,
``cli_main``). Its episodes run serially in this process (``--executor serial``): the
config's process pool cost two fresh workers, each importing torch, most of the test's
CPU; evaluate through the process pool is tested by test_evaluate_resume.py
(``process-sigint``: its episodes equal the serial run's) and the pool itself by
tests/sim/episodes/test_runner.py (docs/testing.md, third pass)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def test_quick_protocol_writes_table1_plots_and_episodes(tmp_path, cli_main):
    short = tmp_path / "short.csv"
    s = np.linspace(0.0, 2.0, 21)
    rows = ["x,y"] + [f"{x:.6f},{0.1 * x * x:.6f}" for x in s]
    short.write_text("\n".join(rows) + "\n")
    out = tmp_path / "quick"
    code, stdout, stderr = cli_main(
        "evaluate", "--config", str(ROOT / "configs" / "quick.toml"),
        "--path-file", str(short), "--out", str(out), "--executor", "serial", "--json",
    )  # fmt: skip
    assert code == 0, stderr
    cells = json.loads(stdout)["cells"]
    assert {(c["controller"], c["terrain"]) for c in cells} == {
        (c, t) for c in ("baseline", "kent2021", "proposed") for t in ("flat", "nonflat")
    }
    assert all(c["episodes"] == 2 for c in cells)
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 12
    assert all(rec["path"] == "short" for rec in records)
    table = (out / "table1.md").read_text()
    assert "**Flat Terrain**" in table and "**Non-flat Terrain**" in table
    for name in ("Baseline", "Kent et al. [7]", "Proposed"):
        assert name in table
    assert (out / "table1.csv").read_text().count("\n") >= 6
    for png in ("paths_flat.png", "paths_nonflat.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # On a 2 m gentle curve every controller reaches the end in most runs.
    assert sum(rec["success"] for rec in records) >= 9
