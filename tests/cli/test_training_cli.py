from __future__ import annotations

import subprocess
import sys


def _gaitgraph(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gaitgraph.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_plot_field_writes_png(tmp_path):
    out = tmp_path / "f.png"
    r = _gaitgraph("plot", "field", "--curvature", "0.4", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_field_rejects_negative_curvature_in_one_line(tmp_path):
    r = _gaitgraph("plot", "field", "--curvature", "-1", "--out", str(tmp_path / "f.png"))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "--curvature" in r.stderr
