"""apf: scenes of obstacles (boxes, cylinders, terrain, meshes), their potential field in CasADi, exact geometry and
the one judge of every path.

>>> from apf import load_scene, Field, SafeZone

The public names are imported from their submodules on first use (PEP 562), so ``import apf`` is cheap:
loading a scene needs neither CasADi nor SciPy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.errors import ApfError, ArgumentError, FieldError, SceneError
from apf.plugins import lazy_names

if TYPE_CHECKING:
    from apf.clearance import SafeZone, corner_level, face_distance, face_level
    from apf.field import Field
    from apf.geometry import (
        inside_bounds,
        path_collides,
        path_length,
        path_min_clearance,
        point_box_distance,
        polyline_clearance,
        segment_box_distance,
    )
    from apf.judge import TOLERANCE_M, Verdict, effective_clearance, judge_path
    from apf.obstacles import Obstacle, ObstacleSet
    from apf.obstacles.box import Box
    from apf.obstacles.cylinder import Cylinder
    from apf.plot import plot_scene
    from apf.scene import Origin, Scene, load_scene, scene_from_dict, scene_from_rotorpy_world

__all__ = [
    "ApfError", "ArgumentError", "Box", "Cylinder", "Field", "FieldError", "Obstacle", "ObstacleSet", "Origin",
    "SafeZone", "Scene", "SceneError", "TOLERANCE_M", "Verdict", "corner_level", "effective_clearance",
    "face_distance", "face_level", "inside_bounds", "judge_path", "load_scene", "path_collides", "path_length",
    "path_min_clearance", "plot_scene", "point_box_distance", "polyline_clearance", "scene_from_dict",
    "scene_from_rotorpy_world", "segment_box_distance",
]

_SUBMODULES = {
    "apf.clearance": ("SafeZone", "corner_level", "face_distance", "face_level"),
    "apf.field": ("Field",),
    "apf.judge": ("TOLERANCE_M", "Verdict", "effective_clearance", "judge_path"),
    "apf.obstacles": ("Obstacle", "ObstacleSet"),
    "apf.obstacles.box": ("Box",),
    "apf.obstacles.cylinder": ("Cylinder",),
    "apf.geometry": ("inside_bounds", "path_collides", "path_length", "path_min_clearance", "point_box_distance",
                     "polyline_clearance", "segment_box_distance"),
    "apf.plot": ("plot_scene",),
    "apf.scene": ("Origin", "Scene", "load_scene", "scene_from_dict", "scene_from_rotorpy_world"),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())
