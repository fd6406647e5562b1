"""benchmarks/make_videos.py on a tiny fresh evaluation: the fixed choice, the re-run
reproducing its record, and the size limit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

TINY = """
[evaluate]
controllers = ["baseline"]
paths = [1]
terrains = ["nonflat"]
repeats = 2
seed = 0
executor = "serial"
time_limit_s = 5.0
perception = "ground_truth"
"""


def test_a_failure_is_chosen_by_seed_rerun_and_reproduced(tmp_path, cli_main):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY)
    results = tmp_path / "res"
    code, _, err = cli_main("evaluate", "--config", str(config), "--out", str(results))
    assert code == 0, err
    records = [json.loads(line) for line in (results / "episodes.jsonl").read_text().splitlines()]
    assert not any(r["success"] for r in records)  # 5 s is too short for path 1
    out = tmp_path / "videos"
    r = subprocess.run(
        [sys.executable, "benchmarks/make_videos.py", str(results), "--out", str(out),
         "--cells", "nonflat", "--max-bytes", "60000"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert "reproduced" in r.stdout and "NOT" not in r.stdout
    (gif,) = out.glob("*.gif")
    assert gif.name == "nonflat_baseline_failure.gif"
    assert gif.stat().st_size <= 60_000  # thinned until it fits
    index = (out / "index.md").read_text()
    first = min(records, key=lambda r: r["seed"])
    assert f"| {first['seed']} | failed: time_limit |" in index
