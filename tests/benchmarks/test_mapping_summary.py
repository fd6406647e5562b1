"""benchmarks/mapping_summary.py: a mapping's choices per E and its GA plateau, by hand."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEADER = "formulation,E,B,d,k2,k3,k4,k5,k6,a1,a2,b,h,fitness,seed\n"


def _row(e: float, b_step: float, h: float, fitness: float) -> str:
    return f"proposed,{e},0.4,2,0,0,0,0,0,0.1,0.1,{b_step},{h},{fitness},1\n"


def test_the_summary_counts_choices_and_stalled_combinations(tmp_path):
    mapping = tmp_path / "m.csv"
    mapping.write_text(
        HEADER + _row(0.1, 0.2, 0.24, 2.0) + _row(0.1, 0.05, 0.2, 1.0) + _row(0.2, 0.2, 0.24, 0.5)
    )
    curves = {
        "E=0.1,B=0.4": [1.0] * 6 + [2.0],  # rose in the last five generations
        "E=0.2,B=0.4": [0.5] * 7,  # stalled
    }
    provenance = {"best_per_generation": curves, "config": {"domains": {"b": [0.05, 0.2]}}}
    mapping.with_suffix(".provenance.json").write_text(json.dumps(provenance))
    out = subprocess.run(
        [sys.executable, "benchmarks/mapping_summary.py", str(mapping), "--markdown"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    rows = {line.split(" | ")[0]: line for line in out.splitlines() if line.startswith("| 0.")}
    assert rows["| 0.1"].split(" | ")[1:6] == ["2", "1.500", "2.000", "0.05:1 0.2:1", "50%"]
    assert "1 of 1 (largest gain 1.000)" in rows["| 0.1"]
    assert rows["| 0.2"].split(" | ")[4:6] == ["0.2:1", "100%"]
    assert "0 of 1 (largest gain 0.000)" in rows["| 0.2"]


def test_a_missing_mapping_is_named():
    r = subprocess.run(
        [sys.executable, "benchmarks/mapping_summary.py", "no_such.csv"],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 2 and "mapping: no such file: no_such.csv" in r.stderr
