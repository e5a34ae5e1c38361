"""The survey camera: a pinhole with a rectangular sensor, and the photogrammetry relations it gives.

For a pinhole of focal length ``f`` and pixel pitch ``p`` (sensor width over image width), a point at depth ``z``
along the optical axis is imaged at a ground sample distance ``GSD = z p / f`` (the size, on a plane parallel to
the sensor through the point, of one pixel; across the ray a pixel off the axis covers less, so this bounds it from
above). A frame at depth ``z`` covers ``z w / f`` by ``z h / f`` (sensor width ``w`` and height ``h``); photos
``(1 - overlap)`` of a footprint apart overlap by ``overlap``. Motion blur during an exposure of ``shutter_s`` at
speed ``v`` is ``v shutter_s / GSD`` pixels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any, overload

import numpy as np

from apf.plugins import Registry
from optplan.errors import InputError

__all__ = ["Camera", "CAMERAS", "load_camera", "with_shutter", "shutter_hint", "camera_axes", "MAX_BLUR_PX", "RANGES"]

MAX_BLUR_PX = 0.5
"""Most motion blur accepted in a photo, pixels (design contract: speed x shutter <= GSD / 2)."""
RANGES: dict[str, tuple[float, float]] = {
    "sensor_width_mm": (1.0, 100.0), "sensor_height_mm": (1.0, 100.0), "focal_mm": (1.0, 2000.0),
    "image_width_px": (100, 100_000), "image_height_px": (100, 100_000), "shutter_s": (1e-6, 30.0),
    "min_trigger_interval_s": (0.01, 3600.0)}
"""Accepted range of each of a :class:`Camera`'s numbers (a phone's sensor to a medium-format back, a fisheye to a
2 m telephoto, 1/1,000,000 s to 30 s exposures, a photo every 10 ms to every hour)."""


def shutter_hint(shutter_s: str = "S") -> str:
    """Where a user sets the shutter time: ``optplan survey``'s ``--shutter``, or the scene file."""
    return (f"--shutter {shutter_s}, or survey.camera.shutter_s: {shutter_s} in the scene with the camera given as a "
            "mapping of its fields")


def _finite(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


@dataclass(frozen=True)
class Camera:
    """A frame camera on a gimbal (landscape: the image width lies horizontal, along the survey lanes).

    Raises
    ------
    InputError
        On a value that is not a number in its :data:`RANGES` (the image sizes whole numbers), or a pixel that is
        not square within 5 %.
    """

    sensor_width_mm: float
    """Sensor width, mm."""
    sensor_height_mm: float
    """Sensor height, mm."""
    focal_mm: float
    """Focal length, mm (the lens's real one, not the 35 mm equivalent)."""
    image_width_px: int
    """Image width, pixels."""
    image_height_px: int
    """Image height, pixels."""
    shutter_s: float
    """Exposure time, s (what sets the motion blur)."""
    min_trigger_interval_s: float
    """Shortest time between two photos the camera sustains, s."""
    name: str = "custom"
    """Profile name (for the summary)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not 0 < len(self.name) <= 100:
            raise InputError("camera", "name", self.name, "expected a name of 1 to 100 characters")
        for f in fields(self):
            if f.name == "name":
                continue
            v, (lo, hi) = getattr(self, f.name), RANGES[f.name]
            whole = f.name.startswith("image_")
            if not _finite(v) or not lo <= v <= hi or (whole and v != int(v)):
                raise InputError(f"camera {self.name}", f.name, v, f"must be a {'whole ' if whole else ''}number in "
                                 f"{lo:g}..{hi:g}")
        ratio = (self.sensor_width_mm / self.image_width_px) / (self.sensor_height_mm / self.image_height_px)
        if not 0.95 <= ratio <= 1.05:
            raise InputError(f"camera {self.name}", "sensor_height_mm", self.sensor_height_mm,
                             f"pixels {ratio:.2f} times as wide as high: check the sensor and image sizes")

    @property
    def pixel_pitch_mm(self) -> float:
        """The larger of the pixel's width and height, mm."""
        return max(self.sensor_width_mm / self.image_width_px, self.sensor_height_mm / self.image_height_px)

    @overload
    def gsd_m(self, depth_m: float) -> float: ...

    @overload
    def gsd_m(self, depth_m: np.ndarray) -> np.ndarray: ...

    def gsd_m(self, depth_m: float | np.ndarray) -> float | np.ndarray:
        """Ground sample distance at ``depth_m`` along the optical axis, m/px."""
        return depth_m * self.pixel_pitch_mm / self.focal_mm

    def depth_for_gsd(self, gsd_m: float) -> float:
        """The depth at which the GSD is ``gsd_m`` (m/px), m."""
        return gsd_m * self.focal_mm / self.pixel_pitch_mm

    def footprint_m(self, depth_m: float) -> tuple[float, float]:
        """Width and height covered by one frame on a plane parallel to the sensor at ``depth_m``, m."""
        return depth_m * self.sensor_width_mm / self.focal_mm, depth_m * self.sensor_height_mm / self.focal_mm

    @property
    def half_tangents(self) -> tuple[float, float]:
        """``tan`` of the half field of view across the width and across the height."""
        return self.sensor_width_mm / (2 * self.focal_mm), self.sensor_height_mm / (2 * self.focal_mm)

    def summary(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


CAMERAS: Registry[Camera] = Registry("camera", {
    # DJI Phantom 4 Pro / P4 RTK camera (FC6310): 1" CMOS 13.2 x 8.8 mm, 8.8 mm lens (24 mm equivalent), 5472 x 3648
    # px, mechanical shutter to 1/2000 s, interval shooting from 2 s (DJI's published specifications); 1/500 s.
    "dji-p4p": Camera(13.2, 8.8, 8.8, 5472, 3648, 0.002, 2.0, "dji-p4p"),
    # Sony a6000 (APS-C 23.5 x 15.6 mm, 6000 x 4000 px) with the 16 mm f/2.8 pancake, 1/1000 s, triggered at most
    # once a second (Sony's specifications; the interval is what survey integrations of this body use).
    "sony-a6000-16mm": Camera(23.5, 15.6, 16.0, 6000, 4000, 0.001, 1.0, "sony-a6000-16mm"),
    # DJI Zenmuse P1 with the DL 35 mm lens: full frame 35.9 x 24 mm, 8192 x 5460 px, 1/1000 s, photo interval from
    # 0.7 s (DJI's published specifications).
    "zenmuse-p1-35mm": Camera(35.9, 24.0, 35.0, 8192, 5460, 0.001, 0.7, "zenmuse-p1-35mm"),
})
"""Built-in camera profiles, by name in any case (sources in the comments of ``optplan/photogrammetry/camera.py``;
one of one's own: ``CAMERAS.register(name, Camera(...))``, or a mapping of its fields in the scene)."""


def load_camera(raw: Any, source: str = "survey", key: str = "survey.camera") -> Camera:
    """A :class:`Camera` from a profile name, a mapping of its fields, or a Camera.

    Raises
    ------
    InputError
        Naming ``source`` and ``key`` on an unknown name, an unknown or missing field, or a bad value.
    """
    if isinstance(raw, Camera):
        return raw
    if isinstance(raw, str):
        raw = CAMERAS.canonical(raw)
        if raw not in CAMERAS:
            raise InputError(source, key, raw, f"unknown camera: choose one of {', '.join(CAMERAS)} or give a "
                             "mapping {sensor_width_mm, sensor_height_mm, focal_mm, image_width_px, ...}")
        return CAMERAS[raw]
    if not isinstance(raw, Mapping):
        raise InputError(source, key, raw, "expected a camera name or a mapping of its fields")
    names = [f.name for f in fields(Camera)]
    unknown = sorted(set(raw) - set(names), key=str)
    if unknown:
        raise InputError(source, f"{key}.{unknown[0]}", raw[unknown[0]], f"unknown key (allowed: {', '.join(names)})")
    missing = [n for n in names if n != "name" and n not in raw]
    if missing:
        raise InputError(source, f"{key}.{missing[0]}", None, "is required")
    try:
        return Camera(**raw)
    except InputError as e:
        raise InputError(source, f"{key}.{e.key}", e.value, e.problem) from None


def with_shutter(camera: Camera, shutter_s: Any, option: str = "--shutter") -> Camera:
    """``camera`` with another exposure time (the command line's ``--shutter``).

    Raises
    ------
    InputError
        Naming ``option`` on a shutter outside :data:`RANGES`.
    """
    try:
        return replace(camera, shutter_s=shutter_s, name=f"{camera.name} at {shutter_s:g} s" if _finite(shutter_s)
                       else camera.name)
    except InputError as e:
        raise InputError("command line", option, shutter_s, f"the shutter time in seconds {e.problem}") from None


def camera_axes(yaw_rad: float | np.ndarray, pitch_deg: float | np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                    np.ndarray]:
    """The camera's optical axis, image right and image up in ENU, each ``(n, 3)``.

    ``yaw_rad`` is the vehicle's heading (ENU: from east, counter-clockwise), ``pitch_deg`` the gimbal's (0
    horizontal, negative down); the camera does not roll.
    """
    psi = np.atleast_1d(np.asarray(yaw_rad, dtype=float))
    th = np.radians(np.atleast_1d(np.asarray(pitch_deg, dtype=float)))
    psi, th = np.broadcast_arrays(psi, th)
    axis = np.column_stack([np.cos(th) * np.cos(psi), np.cos(th) * np.sin(psi), np.sin(th)])
    right = np.column_stack([np.sin(psi), -np.cos(psi), np.zeros_like(psi)])
    up = np.cross(right, axis)
    return axis, right, up
