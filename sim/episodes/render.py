"""Render an episode to GIF (or MP4 where imageio-ffmpeg is installed), headless.

Frames come from PyBullet's TinyRenderer (``ER_TINY_RENDERER``, works in DIRECT mode)
through a chase camera: it looks at the robot's base from ``distance_m`` behind and
above, along the robot's heading smoothed over the frames (so the picture does not swing
with every step). The episode is run by :func:`sim.episodes.rollout.run_episode` with a frame
callback, so the rendered walk is the same run as an un-rendered one with the same config.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

__all__ = ["RenderSettings", "mp4_available", "render_episode"]


@dataclass(frozen=True)
class RenderSettings:
    """================  =====================================  =========
    field             meaning                                default
    ================  =====================================  =========
    width_px          frame width                            320
    height_px         frame height                           240
    fps               frames per second of sim time          10
    distance_m        camera distance from the base          2.2
    pitch_deg         camera elevation (negative = above)    -35
    fov_deg           vertical field of view                 60
    ================  =====================================  =========
    """

    width_px: int = 320
    height_px: int = 240
    fps: float = 10.0
    distance_m: float = 2.2
    pitch_deg: float = -35.0
    fov_deg: float = 60.0

    def __post_init__(self) -> None:
        if not (16 <= int(self.width_px) <= 1920 and 16 <= int(self.height_px) <= 1080):
            raise ValueError("RenderSettings: width_px/height_px must be in [16, 1920]x[16, 1080]")
        if not 0 < self.fps <= 60:
            raise ValueError("RenderSettings.fps must be in (0, 60]")


def mp4_available() -> bool:
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True


class _ChaseCamera:
    def __init__(self, settings: RenderSettings) -> None:
        self.settings = settings
        self.frames: list[np.ndarray] = []
        self._yaw: float | None = None

    def __call__(self, client, robot_id: int, t: float) -> None:
        s = self.settings
        position, orientation = client.getBasePositionAndOrientation(robot_id)
        yaw = client.getEulerFromQuaternion(orientation)[2]
        if self._yaw is None:
            self._yaw = yaw
        else:  # low-pass the heading on the circle
            delta = math.atan2(math.sin(yaw - self._yaw), math.cos(yaw - self._yaw))
            self._yaw += 0.2 * delta
        view = client.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[position[0], position[1], 0.1],
            distance=s.distance_m,
            yaw=math.degrees(self._yaw) - 90.0,
            pitch=s.pitch_deg,
            roll=0.0,
            upAxisIndex=2,
        )
        projection = client.computeProjectionMatrixFOV(
            s.fov_deg, s.width_px / s.height_px, 0.05, 30.0
        )
        _, _, rgba, _, _ = client.getCameraImage(
            int(s.width_px),
            int(s.height_px),
            viewMatrix=view,
            projectionMatrix=projection,
            renderer=client.ER_TINY_RENDERER,
            shadow=1,
            lightDirection=[0.4, -0.3, 1.0],
        )
        image = np.asarray(rgba, dtype=np.uint8).reshape(int(s.height_px), int(s.width_px), 4)
        self.frames.append(image[:, :, :3].copy())


def render_episode(
    config, out_file: str | os.PathLike, settings: RenderSettings = RenderSettings()
):
    """Run ``config`` (an EpisodeConfig), write its frames to ``out_file`` (.gif or .mp4)
    and return the :class:`sim.episodes.rollout.EpisodeResult`."""
    import imageio.v2 as imageio

    from sim.episodes.rollout import run_episode

    out = os.fspath(out_file)
    suffix = os.path.splitext(out)[1].lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"out_file: expected a .gif or .mp4 name, got {out!r}")
    if suffix == ".mp4" and not mp4_available():
        raise ValueError("out_file: MP4 needs the imageio-ffmpeg package; write a .gif instead")
    camera = _ChaseCamera(settings)
    result = run_episode(config, on_frame=camera, frame_rate_hz=settings.fps)
    if not camera.frames:
        raise ValueError("render: the episode produced no frames")
    if suffix == ".gif":
        imageio.mimsave(out, camera.frames, duration=1.0 / settings.fps, loop=0)
    else:
        imageio.mimsave(out, camera.frames, fps=settings.fps)
    return result
