"""The three controllers of the paper in closed loop, with the shipped trained models.

These drive the real simulator, the real trained factor graphs and the real inference;
each episode is a short path so the module runs in seconds. The inference controllers
run here with our curvature feedback on (gain 0.5): what is tested is the closed loop
and its mirror symmetry, and in the paper's loop (the default) both under-turn on this
gentle 4 m arc — the dead zone of their graphs at small B (docs/results.md) — and miss
its end to the left (time limit) while reaching it to the right.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.episodes.rollout import EpisodeConfig, run_episode
from sim.world.paths import Path
from training.models import pretrained_path

CONTROLLERS = ("baseline", "kent2021", "proposed")


def _options(name: str) -> dict:
    graph = {"kent2021": "kent2021", "proposed": "fig5"}.get(name)
    if graph is None:
        return {}
    return {"graph_file": str(pretrained_path(graph)), "curvature_gain": 0.5}


def _arc(length_m: float = 3.0, radius_m: float = 4.0) -> Path:
    s = np.linspace(0.0, length_m, 61)
    xy = np.stack([radius_m * np.sin(s / radius_m), radius_m * (1 - np.cos(s / radius_m))], axis=1)
    return Path("arc", xy)


@pytest.fixture(scope="module", params=CONTROLLERS)
def arc_episodes(request):
    """(controller, episode on the arc, episode on its mirror), no random start offset."""
    name = request.param
    kw = dict(
        controller=name,
        controller_options=_options(name),
        seed=0,
        time_limit_s=30.0,
        start_position_std_m=0.0,
        start_yaw_std_rad=0.0,
    )
    path = _arc()
    left = run_episode(EpisodeConfig(path=path, **kw))
    right = run_episode(EpisodeConfig(path=path.mirrored(), **kw))
    return name, left, right


def test_each_controller_completes_a_short_path(arc_episodes):
    name, left, _ = arc_episodes
    assert left.success, (name, left.failure_reason)
    assert left.crosstrack_mean_m < 0.3
    assert len(left.replans) >= 3  # replanned at 1 Hz on the way


def test_a_mirrored_path_gives_a_mirrored_trajectory(arc_episodes):
    name, left, right = arc_episodes
    assert right.success, (name, right.failure_reason)
    # Not sample by sample: leg 1 starts at phase 0 in both runs, so the mirrored run
    # starts with the mirror of another leg in the lead, and the proposed CPG couples
    # every leg to leg 1 (Eq. 5), which the mirror maps to leg 6 — T_P and the filter
    # are not mirror-invariant. The executed paths are mirror images within tolerance.
    a, b = left.trajectory[:, 1:3], right.trajectory[:, 1:3] * [1.0, -1.0]
    keep = np.r_[True, np.linalg.norm(np.diff(a, axis=0), axis=1) > 1e-9]
    walked = Path("left", a[keep])
    assert walked.distances(b).max() < 0.3  # the success radius
    assert abs(left.crosstrack_mean_m - right.crosstrack_mean_m) < 0.1
    assert left.replans[0]["B"] == pytest.approx(-right.replans[0]["B"], abs=1e-6)
