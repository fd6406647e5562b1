"""benchmarks/compare_records.py: two results files compared episode by episode."""

from __future__ import annotations

import gzip
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "docs" / "results" / "paper_ground_truth" / "episodes.jsonl.gz"


def _compare(old: Path, new: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "compare_records.py", str(old), str(new)],
        cwd=ROOT / "benchmarks",
        capture_output=True,
        text=True,
    )


def _records(count: int) -> list[dict]:
    lines = gzip.decompress(PAPER.read_bytes()).decode().splitlines()
    return [json.loads(line) for line in lines[:count]]


def _write(path: Path, records: list[dict]) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return path


def test_the_same_records_are_identical_and_a_new_field_is_no_change(tmp_path):
    records = _records(6)
    extended = [{**r, "energy_J": 1.0} for r in records]  # a field OLD did not record
    r = _compare(_write(tmp_path / "old.jsonl", records), _write(tmp_path / "new.jsonl", extended))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "identical records: 6 of 6" in r.stdout


def test_a_moved_result_or_a_missing_episode_fails(tmp_path):
    records = _records(6)
    moved = [dict(r) for r in records]
    moved[2]["crosstrack_mean_m"] += 0.01
    old = _write(tmp_path / "old.jsonl", records)
    r = _compare(old, _write(tmp_path / "moved.jsonl", moved))
    assert r.returncode == 1
    assert "identical records: 5 of 6" in r.stdout
    assert "crosstrack_mean_m" in r.stdout
    r = _compare(old, _write(tmp_path / "fewer.jsonl", records[:5]))
    assert r.returncode == 1
    assert "common 5" in r.stdout
