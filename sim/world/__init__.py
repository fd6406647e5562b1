"""The parts of the simulated world and how they are sensed (no controller, no loop).

:mod:`~sim.world.robot` (the hexapod as URDF from one geometry table),
:mod:`~sim.world.kinematics` (leg IK/FK), :mod:`~sim.world.terrain` (flat, boxes, the
benchmark families), :mod:`~sim.world.client` (physics settings, the DIRECT client),
:mod:`~sim.world.paths` (paths to follow), :mod:`~sim.world.perception` (E from the depth
camera) and its :mod:`~sim.world.elevation_map`. Nothing here imports another group of
:mod:`sim`. Every public name of these modules is re-exported here (docs/sim.md).
"""

from sim.world.client import (
    SimSettings,
    make_client,
)
from sim.world.elevation_map import (
    ElevationMap,
    ElevationMapConfig,
)
from sim.world.kinematics import (
    LegKinematics,
    joint_limits,
    oscillators_to_joints,
)
from sim.world.paths import (
    BUILTIN_PATHS,
    Path,
    PathFileError,
    build_builtin_path,
    builtin_path,
    crosstrack_samples,
    load_path_csv,
    reached_end,
    write_path_csv,
)
from sim.world.perception import (
    CameraConfig,
    DepthCameraPerception,
    GroundTruthPerception,
    HeightMap,
    Perception,
    RegionConfig,
    e_from_heights,
    region_cells,
)
from sim.world.robot import (
    HEBI_LEG_OF,
    LEG_NAMES,
    RobotGeometry,
    RobotModel,
    load_robot,
    urdf_text,
)
from sim.world.terrain import (
    TERRAIN_KINDS,
    Terrain,
    TerrainConfig,
    inside_boxes,
    make_terrain,
)

__all__ = [
    "BUILTIN_PATHS",
    "CameraConfig",
    "DepthCameraPerception",
    "ElevationMap",
    "ElevationMapConfig",
    "GroundTruthPerception",
    "HEBI_LEG_OF",
    "HeightMap",
    "LEG_NAMES",
    "LegKinematics",
    "Path",
    "PathFileError",
    "Perception",
    "RegionConfig",
    "RobotGeometry",
    "RobotModel",
    "SimSettings",
    "TERRAIN_KINDS",
    "Terrain",
    "TerrainConfig",
    "build_builtin_path",
    "builtin_path",
    "crosstrack_samples",
    "e_from_heights",
    "inside_boxes",
    "joint_limits",
    "load_path_csv",
    "load_robot",
    "make_client",
    "make_terrain",
    "oscillators_to_joints",
    "reached_end",
    "region_cells",
    "urdf_text",
    "write_path_csv",
]
