"""apf: scenes of box obstacles, the paper's sigmoid potential field in CasADi, and exact box geometry.

>>> from apf import load_scene, Field, SafeZone
"""

from apf.clearance import SafeZone, corner_level, face_distance, face_level
from apf.errors import ApfError, ArgumentError, SceneError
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
from apf.plot import plot_scene
from apf.scene import Box, Origin, Scene, load_scene, scene_from_dict, scene_from_rotorpy_world

__all__ = [
    "ApfError", "ArgumentError", "Box", "Field", "Origin", "SafeZone", "Scene", "SceneError", "corner_level",
    "face_distance", "face_level", "inside_bounds", "load_scene", "path_collides", "path_length",
    "path_min_clearance", "plot_scene", "point_box_distance", "polyline_clearance", "scene_from_dict",
    "scene_from_rotorpy_world", "segment_box_distance",
]
