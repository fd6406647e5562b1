"""`gaitgraph demo` as the README runs it: the main job, end to end (about 15 s).

The command's ``main`` runs in the test process (``cli_main``): the same code as the
console script without the seconds of a fresh interpreter importing torch; the installed
script itself is run by ``test_console_script_end_to_end``."""

from __future__ import annotations

import json
import math

import imageio.v3 as iio
import numpy as np


def test_the_demo_main_job_follows_the_path_and_writes_plot_and_gif(tmp_path, cli_main):
    # no options but the output folder and --json: the defaults are the main job
    code, stdout, stderr = cli_main("demo", "--out-dir", str(tmp_path), "--json")
    assert code == 0, stderr
    summary = json.loads(stdout)
    assert (summary["controller"], summary["path"], summary["terrain"]) == (
        "proposed",
        1,
        "nonflat",
    )
    # the README's claim: the proposed controller reaches the end of path 1
    assert summary["success"] is True and summary["failure_reason"] is None
    assert 0.0 <= summary["crosstrack_mean_m"] < 0.5 and math.isfinite(summary["wall_s"])
    assert summary["sim_s"] > 5.0
    with open(summary["plot"], "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    with open(summary["gif"], "rb") as f:
        assert f.read(6) in (b"GIF87a", b"GIF89a")
    frames = iio.imread(summary["gif"], index=None)
    assert frames.ndim == 4 and frames.shape[0] >= 10 and frames.shape[-1] in (3, 4)
    first, last = frames[0].astype(float), frames[-1].astype(float)
    assert np.abs(first - last).mean() > 1.0  # the robot moved: the picture changed
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"demo_proposed_path1_nonflat.{ext}" for ext in ("gif", "png")]
    )
