from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sim.evaluation.plots import PathPanel, plot_path_grid, plot_paths
from sim.world.paths import BUILTIN_PATHS, builtin_path


def offset_trajectory(path, offset_m: float) -> np.ndarray:
    t = np.linspace(0.0, 30.0, len(path.xy))
    return np.column_stack([t, path.xy[:, 0], path.xy[:, 1] + offset_m, np.zeros_like(t)])


def read_png(file) -> np.ndarray:
    from matplotlib.image import imread

    return imread(file)


@pytest.mark.parametrize("suffix", ["png", "svg", "pdf"])
def test_plot_paths_writes_a_figure(tmp_path, suffix):
    path = builtin_path(2)
    out = tmp_path / f"paths.{suffix}"
    plot_paths(path, [offset_trajectory(path, 0.1), offset_trajectory(path, -0.2)], out, "path 2")
    assert out.stat().st_size > 1000
    if suffix == "png":
        image = read_png(out)
        assert image.shape[0] > 300 and image.shape[1] > 300
        # Something coloured (the executed trajectories) besides black, white and grey.
        rgb = image[..., :3]
        assert np.any(rgb.max(axis=-1) - rgb.min(axis=-1) > 0.3)


def test_plot_does_not_import_pyplot_or_switch_backend(tmp_path):
    # In a fresh interpreter: plotting leaves pyplot unimported and the backend unchosen.
    code = (
        "import sys, matplotlib\n"
        "from sim.world.paths import builtin_path\n"
        "from sim.evaluation.plots import plot_paths\n"
        f"plot_paths(builtin_path(1), [], {str(tmp_path / 'x.png')!r})\n"
        "print('matplotlib.pyplot' in sys.modules, matplotlib.rcParams._get_backend_or_none())\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.split() == ["False", "None"]
    assert (tmp_path / "x.png").stat().st_size > 1000


def test_equal_aspect_keeps_shapes(tmp_path):
    # A 2.5 m arc must look round: the axes' data aspect is 1.
    from matplotlib.figure import Figure

    from sim.evaluation.plots import draw_paths

    fig = Figure()
    ax = fig.add_subplot()
    draw_paths(ax, builtin_path(2), [offset_trajectory(builtin_path(2), 0.05)])
    assert ax.get_aspect() == 1.0


def test_grid_of_controllers_by_paths(tmp_path):
    panels = [
        [
            PathPanel(
                builtin_path(n), [offset_trajectory(builtin_path(n), 0.1)], [name], f"path {n}"
            )
            for n in BUILTIN_PATHS
        ]
        for name in ("baseline", "proposed")
    ]
    out = tmp_path / "grid.png"
    plot_path_grid(panels, out, title="flat terrain")
    image = read_png(out)
    assert image.shape[1] > image.shape[0]  # 3 columns wider than 2 rows


@pytest.mark.parametrize(
    "trajectories, labels, match",
    [
        ([np.zeros((5, 5))], None, "trajectories\\[0\\]"),
        ([np.zeros((5, 4))], ["a", "b"], "labels"),
    ],
    ids=["bad-shape", "label-count"],
)
def test_bad_input_is_a_value_error(tmp_path, trajectories, labels, match):
    with pytest.raises(ValueError, match=match):
        plot_paths(builtin_path(1), trajectories, tmp_path / "x.png", labels=labels)


def test_missing_directory_is_reported(tmp_path):
    with pytest.raises(FileNotFoundError, match="out_file"):
        plot_paths(builtin_path(1), [], tmp_path / "absent" / "x.png")


def test_draw_paths_draws_obstacle_footprints_and_marks_a_failure():
    from matplotlib.figure import Figure

    from sim.evaluation.plots import draw_paths

    path = builtin_path(1)
    # one box turned 90 degrees: its footprint is 0.4 m along x, 0.2 m along y
    obstacles = np.array([[2.0, 0.5, 0.2, 0.4, 0.1, np.pi / 2], [3.0, 0.0, 0.2, 0.2, 0.05, 0.0]])
    ax = Figure().add_subplot()
    draw_paths(ax, path, [offset_trajectory(path, 0.1), offset_trajectory(path, 0.3)[:20]],
               obstacles=[obstacles], failed=[False, True])  # fmt: skip
    (boxes,) = ax.collections
    corners = boxes.get_paths()[0].vertices[:4]
    assert np.ptp(corners[:, 0]) == pytest.approx(0.4) and np.ptp(corners[:, 1]) == pytest.approx(
        0.2
    )
    shades = boxes.get_facecolors()[:, 0]
    assert shades[0] < shades[1]  # taller is darker
    styles = [line.get_linestyle() for line in ax.lines]
    crosses = [line for line in ax.lines if line.get_marker() == "x"]
    assert len(crosses) == 1 and "--" in styles
    np.testing.assert_allclose(crosses[0].get_xydata()[0], offset_trajectory(path, 0.3)[19, 1:3])
    with pytest.raises(ValueError, match="failed: expected 2 flags"):
        draw_paths(ax, path, [offset_trajectory(path, 0.1)] * 2, failed=[True])
