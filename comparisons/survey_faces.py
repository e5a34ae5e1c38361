"""Survey scenes of faces that are not the shipped one, their DEMs written here (no download): a cliff with a rough
toe (seeded bumps of a few metres), a benched quarry face, a curved cliff (a bay), a face with a buttress in front
of part of it, a target whose lowest band starts just above the ground clearance; each with a survey section and
its start on the beach below (a take-off). Used by ``tests/optplan/photogrammetry/test_faces.py`` and
``comparisons/bench_survey.py``."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyproj
import yaml
from affine import Affine

from comparisons.terrain_scenes import write_dem

LAT, LON = 60.0, 17.5
"""The DEMs' centre (UTM zone 33N, 2.5 degrees east of its central meridian: the grid is rotated against ENU)."""

GEOID_HEIGHT_M = 24.12
"""The EGM96 geoid's height above the WGS84 ellipsoid there, m (PROJ's ``egm96_15`` grid): the DEMs' heights are
above mean sea level (``heights: geoid``)."""

SIZE = 90
"""Cells a side (1 m each); the scene spans +-40 m about the DEM's centre (a UTM grid is rotated against ENU)."""
HEIGHT_M = 24.0
"""Height of the faces above the beach, metres."""


def utm_dem(path: Path, fn: Callable[[np.ndarray, np.ndarray], np.ndarray], size: int = SIZE) -> Path:
    """Write a UTM 33N float32 DEM of ``size`` x ``size`` 1 m cells centred at (:data:`LAT`, :data:`LON`), heights
    ``fn(east, north)`` in metres from the centre."""
    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True).transform(LON, LAT)
    x = np.arange(size) + 0.5 - size / 2
    Z = fn(*np.meshgrid(x, -x)).astype("float32")
    return write_dem(path, Z, Affine(1.0, 0.0, e0 - size / 2, 0.0, -1.0, n0 + size / 2), "EPSG:32633")


def long_wall(width_m: float = 24.0) -> dict[str, Any]:
    """A box face ``width_m`` wide and 3 m high 10 m in front of the start, at a geodetic origin, surveyed at
    0.3 cm/px with the DJI P4P's optics fired by cable (1/2000 s): a scene mapping (``apf.scene_from_dict``)."""
    from optplan.photogrammetry import CAMERAS

    cam = {**CAMERAS["dji-p4p"].summary(), "shutter_s": 0.0005, "trigger": "cable"}
    cam.pop("name")
    w = width_m / 2
    return {"name": "long-wall", "dimension": 3, "origin": {"lat": 46.52, "lon": 6.57, "alt": 420.0},
            "bounds": {"min": [-w - 15, -20, 0], "max": [w + 15, 20, 15]}, "start": [0, 0, 2.5], "clearance": 1.5,
            "obstacles": [{"type": "box", "min": [-w, 10, 0], "max": [w, 11, 4]}],
            "survey": {"target": {"polygon": [[-w, 10, 1], [w, 10, 1], [w, 10, 4], [-w, 10, 4]]},
                       "gsd_cm": 0.3, "pitches_deg": [0], "camera": cam}}


def big_face(folder: Path, name: str = "big-face", width: float = 300.0, height: float = 80.0, seed: int = 7,
             cell_m: float = 2.0) -> Path:
    """Write ``name``.tif and ``name``.yaml in ``folder``: a face ``width`` m wide and ``height`` m high (70
    degrees, its foot wavy by up to 6 m, seeded), on a DEM of ``cell_m`` cells (UTM 33N about :data:`LAT`,
    :data:`LON`), surveyed whole at 1 cm/px with the default camera in a horizontal pass and one 30 degrees down,
    from a take-off on the beach 45 m in front of the face's middle, on a 30-minute battery."""
    rng = np.random.default_rng(seed)
    phase, waves = rng.uniform(0, 2 * math.pi, 3), rng.uniform(0.5, 2.0, 3)
    run = height / math.tan(math.radians(70.0))

    def fn(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        foot = sum(w * np.sin(X / (width / (k + 2)) * math.pi + p) for k, (w, p) in enumerate(zip(waves, phase,
                                                                                                strict=True)))
        return 1.0 + height * _smooth_step((Y - foot) / run)

    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True).transform(LON, LAT)
    nx, ny = int((width + 180) / cell_m), int((run + 200) / cell_m)      # the bounds and the grid's rotation
    x = (np.arange(nx) + 0.5) * cell_m - nx * cell_m / 2
    y = (np.arange(ny) + 0.5) * cell_m - 120.0
    Z = fn(*np.meshgrid(x, y[::-1])).astype("float32")
    dem = write_dem(folder / f"{name}.tif", Z, Affine(cell_m, 0.0, e0 - nx * cell_m / 2, 0.0, -cell_m,
                                                     n0 + y[-1] + cell_m / 2), "EPSG:32633")
    half = width / 2
    data = {"name": name, "dimension": 3,
            "origin": {"lat": LAT, "lon": LON, "alt": GEOID_HEIGHT_M, "geoid_height_m": GEOID_HEIGHT_M},
            "bounds": {"min": [-half - 50, -85, -4], "max": [half + 50, run + 50, height + 40]}, "clearance": 2.0,
            "start": [0.0, -45.0, round(float(fn(np.array([0.0]), np.array([-45.0]))[0]), 3)],
            "obstacles": [{"type": "terrain", "file": dem.name, "heights": "geoid"}],
            "survey": {"target": {"region": [[-half, -15], [half, -15], [half, run + 10], [-half, run + 10]],
                                  "z": [4.0, height - 2.0], "min_slope_deg": 40},
                       "gsd_cm": 1.0, "overlap": {"front": 0.75, "side": 0.65}, "pitches_deg": [0, -30],
                       "camera": "sony-a6000-16mm", "coverage": 0.95, "max_flight_min": 30}}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _smooth_step(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _face(foot: Callable[[np.ndarray], np.ndarray], slope_deg: float = 70.0,
          steps: int = 1) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Heights of a face rising north of ``foot(x)`` (metres north of the centre), in ``steps`` equal benches."""
    run = HEIGHT_M / steps / math.tan(math.radians(slope_deg))

    def fn(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        y0 = foot(X)
        z = np.zeros_like(X)
        for k in range(steps):                      # each bench 4 m deep behind the last one's top
            z += HEIGHT_M / steps * _smooth_step((Y - y0 - k * (run + 4.0)) / run)
        return 1.0 + 0.01 * X + z
    return fn


def rough_toe(seed: int, bump_m: float = 2.0) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """A straight cliff whose toe is a rough beach: seeded bumps up to ``bump_m`` within ~10 m of its foot."""
    rng = np.random.default_rng(seed)
    centres = np.column_stack([rng.uniform(-40, 40, 14), rng.uniform(-14, -3, 14)])
    heights, widths = rng.uniform(0.3, 1.0, 14) * bump_m, rng.uniform(1.5, 4.0, 14)
    base = _face(lambda x: np.zeros_like(x))

    def fn(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        bumps = sum(h * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * w * w))
                    for (cx, cy), h, w in zip(centres, heights, widths, strict=True))
        return base(X, Y) + bumps
    return fn


SHAPES: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "quarry": _face(lambda x: np.zeros_like(x), slope_deg=75.0, steps=2),
    "bay": _face(lambda x: 8.0 * (1.0 - np.cos(x / 45.0 * math.pi / 2.0))),
    "buttress": lambda X, Y: _face(lambda x: np.zeros_like(x))(X, Y)
    + 9.0 * np.exp(-(((X - 14.0) / 3.0) ** 2 + ((Y + 4.0) / 2.5) ** 2)),
}
"""Faces of other shapes: a benched quarry face, a bay (a curved cliff), a buttress standing in front of the face."""


def survey_scene(folder: Path, name: str, heights: Callable[[np.ndarray, np.ndarray], np.ndarray], *,
                 z: tuple[float, float] = (4.0, 16.0), width: float = 24.0, camera: str = "sony-a6000-16mm",
                 geoid: bool = True) -> Path:
    """Write ``name``.tif and ``name``.yaml in ``folder``: the face, a target ``width`` m wide from ``z[0]`` to
    ``z[1]`` m up it (a horizontal pass, 70 % front and 60 % side overlap) with a shipped ``camera`` at the GSD
    that puts it ~22 m from the face (0.7 cm/px with the DJI P4P's optics), the start on the beach 20 m south of the
    face (on the ground: a take-off). With ``geoid`` the DEM's heights are above mean sea level and the origin gives
    the geoid's height (the mission's altitudes are then above mean sea level); without, only ellipsoidal heights
    are known (the mission's altitudes are relative to home)."""
    from optplan.photogrammetry import CAMERAS

    cam, p4p = CAMERAS[camera], CAMERAS["dji-p4p"]
    ratio = (cam.sensor_width_mm / cam.image_width_px / cam.focal_mm) / (
        p4p.sensor_width_mm / p4p.image_width_px / p4p.focal_mm)
    dem = utm_dem(folder / f"{name}.tif", heights)
    half = width / 2
    origin = {"lat": LAT, "lon": LON, "alt": GEOID_HEIGHT_M if geoid else 0.0}
    terrain = {"type": "terrain", "file": dem.name}
    if geoid:
        origin["geoid_height_m"] = GEOID_HEIGHT_M
        terrain["heights"] = "geoid"
    data = {"name": name, "dimension": 3, "origin": origin,
            "bounds": {"min": [-40, -40, -4], "max": [40, 40, 45]}, "clearance": 2.0,
            "start": [0.0, -22.0, round(float(heights(np.array([0.0]), np.array([-22.0]))[0]), 3)],
            "obstacles": [terrain],
            "survey": {"target": {"region": [[-half, -12], [half, -12], [half, 25], [-half, 25]], "z": list(z),
                                  "min_slope_deg": 40},
                       "gsd_cm": round(0.7 * ratio, 3), "overlap": {"front": 0.7, "side": 0.6},
                       "pitches_deg": [0], "camera": camera, "coverage": 0.95, "max_flight_min": 25}}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def write_faces(folder: Path, seeds: tuple[int, ...] = (1, 2, 3, 4, 5)) -> list[Path]:
    """Every face of this module as a scene in ``folder``: the rough toes of ``seeds`` with their target's lowest
    band 3 m up (just above the ground clearance over the beach's bumps), then the other shapes."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = [survey_scene(folder, f"rough-toe-{s}", rough_toe(s), z=(3.0, 14.0)) for s in seeds]
    return paths + [survey_scene(folder, name, fn) for name, fn in SHAPES.items()]
