from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from sim.episodes.render import RenderSettings, mp4_available, render_episode
from sim.episodes.rollout import EpisodeConfig, run_episode
from sim.world.paths import builtin_path

_CONFIG = EpisodeConfig(path=builtin_path(1), time_limit_s=1.0, seed=2)


def test_gif_has_one_frame_per_tenth_of_a_second_and_the_same_run(tmp_path):
    out = tmp_path / "walk.gif"
    result = render_episode(_CONFIG, out, RenderSettings(width_px=64, height_px=48, fps=10))
    frames = imageio.mimread(out)
    assert len(frames) == 11  # t = 0, 0.1, ..., 1.0 s
    assert frames[0].shape[:2] == (48, 64)
    assert np.ptp(np.asarray(frames[-1], dtype=float)) > 0  # not a blank picture
    plain = run_episode(_CONFIG)
    np.testing.assert_array_equal(result.trajectory, plain.trajectory)


def test_mp4_needs_imageio_ffmpeg(tmp_path):
    out = tmp_path / "walk.mp4"
    if mp4_available():
        render_episode(_CONFIG, out, RenderSettings(width_px=64, height_px=48))
        assert out.stat().st_size > 0
    else:
        with pytest.raises(ValueError, match="imageio-ffmpeg"):
            render_episode(_CONFIG, out)


def test_unknown_suffix_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="gif"):
        render_episode(_CONFIG, tmp_path / "walk.avi")
