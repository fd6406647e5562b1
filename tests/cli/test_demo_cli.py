from __future__ import annotations

import json
import subprocess
import sys


def test_demo_json_reports_the_episode_and_writes_the_plot(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "gaitgraph.cli",
            "demo",
            "--controller",
            "baseline",
            "--no-gif",
            "--out-dir",
            str(tmp_path),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["controller"] == "baseline"
    assert isinstance(summary["success"], bool)
    assert summary["crosstrack_mean_m"] >= 0.0
    with open(summary["plot"], "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
