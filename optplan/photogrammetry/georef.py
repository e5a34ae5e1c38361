"""Georeferenced photos and ground control: what structure-from-motion software imports, and where to put markers.

- **Positions**: each photo's ENU position converted about the scene's origin to WGS84 latitude, longitude and
  height above the ellipsoid (:meth:`optplan.setpoints.mission.Home.geodetic`, exact), and above mean sea level where
  the origin gives the geoid's height (``alt_msl_m = alt_ellipsoid_m - geoid_height_m``; absent otherwise: only
  ellipsoidal heights are known).
- **Orientation**, in the convention of OpenDroneMap's ``geo.txt`` and Agisoft Metashape's yaw/pitch/roll reference:
  ``yaw_deg`` clockwise from north (0..360), ``pitch_deg`` 0 for a camera looking straight down and 90 for one
  looking level (the gimbal's pitch + 90), ``roll_deg`` 0 (the gimbal holds the image level).
- **Camera reference files**: ``geo.txt`` (OpenDroneMap: ``EPSG:4326`` on the first line, then per photo ``name
  longitude latitude height yaw pitch roll``, whitespace separated; ODM reads it from the project folder) and
  ``reference.csv`` (Metashape, *Reference > Import Reference*: comma separated, one header row to skip, columns
  label, longitude, latitude, height, yaw, pitch, roll; coordinate system WGS 84, heights ellipsoidal). Photos are
  named ``photo_0001.jpg``... in the order they are taken, numbered on across the flights of a survey split into
  several (and after a resume): rename to the camera's file names in that order.
- **Ground control** (:func:`suggest_gcps`): markers spread over the target and the ground at its foot, each seen by
  at least :data:`GCP_MIN_PHOTOS` photos (in frame, unoccluded, at most twice the survey's GSD, within 75 degrees of
  the marker's normal); spread by farthest-point sampling, at least :data:`GCP_MIN_COUNT`, one per 400 m^2 of target
  up to 12, and one on the ground where the ground at the foot is seen. Well-spread control decides a model's
  accuracy on steep rock (Nesbit et al. 2022, Remote Sensing 14:490).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import apf
from optplan._io import atomic_write
from optplan.photogrammetry.camera import Camera
from optplan.photogrammetry.coverage import _camera_distances, _candidates, _lines_of_sight
from optplan.photogrammetry.photos import Photos
from optplan.photogrammetry.target import Target
from optplan.setpoints.frames import yaw_enu_to_ned
from optplan.setpoints.mission import Home

__all__ = ["PhotoGeo", "photo_geo", "write_geo_txt", "write_reference_csv", "Gcp", "suggest_gcps", "gcp_rows",
           "GCP_MIN_PHOTOS", "GCP_MIN_COUNT", "photo_name"]

GCP_MIN_PHOTOS = 5
"""Photos a marker must be seen in."""
GCP_MIN_COUNT = 5
"""Least number of markers suggested."""
_MARKER_INCIDENCE_DEG = 75.0
_CANDIDATES = 1500


def photo_name(i: int) -> str:
    """The label of photo ``i`` (0 the first) in the camera reference files."""
    return f"photo_{i + 1:04d}.jpg"


@dataclass(frozen=True)
class PhotoGeo:
    """The photos' geodetic positions and orientation (module docstring)."""

    lat: np.ndarray
    lon: np.ndarray
    alt_ellipsoid_m: np.ndarray
    alt_msl_m: np.ndarray | None
    yaw_deg: np.ndarray
    pitch_deg: np.ndarray
    roll_deg: np.ndarray

    def columns(self) -> dict[str, np.ndarray]:
        out = {"lat": self.lat, "lon": self.lon, "alt_ellipsoid_m": self.alt_ellipsoid_m}
        if self.alt_msl_m is not None:
            out["alt_msl_m"] = self.alt_msl_m
        return {**out, "yaw_deg": self.yaw_deg, "pitch_deg": self.pitch_deg, "roll_deg": self.roll_deg}


def photo_geo(photos: Photos, home: Home) -> PhotoGeo:
    """The geodetic position and the orientation of each photo about the origin ``home``."""
    lat, lon, h = home.geodetic(photos.position)
    msl = None if home.geoid_height_m is None else h - home.geoid_height_m
    yaw = np.degrees(yaw_enu_to_ned(np.asarray(photos.yaw))) % 360.0
    return PhotoGeo(lat, lon, h, msl, yaw, np.asarray(photos.pitch_deg) + 90.0, np.zeros(len(photos)))


def write_geo_txt(geo: PhotoGeo, path: Path, first_photo: int = 1) -> Path:
    """OpenDroneMap's ``geo.txt`` (module docstring), the photos numbered from ``first_photo``."""
    lines = ["EPSG:4326", "# optplan: heights above the WGS84 ellipsoid; yaw from north, pitch 0 nadir and 90 level"]
    lines += [f"{photo_name(first_photo - 1 + i)} {geo.lon[i]:.9f} {geo.lat[i]:.9f} {geo.alt_ellipsoid_m[i]:.3f} "
              f"{geo.yaw_deg[i]:.3f} {geo.pitch_deg[i]:.3f} {geo.roll_deg[i]:.3f}" for i in range(len(geo.lat))]
    return atomic_write(path, lambda f: f.write("\n".join(lines) + "\n"))


def write_reference_csv(geo: PhotoGeo, path: Path, first_photo: int = 1) -> Path:
    """Agisoft Metashape's camera reference (module docstring), the photos numbered from ``first_photo``."""
    lines = ["# Label,Longitude,Latitude,Altitude (ellipsoidal),Yaw,Pitch,Roll"]
    lines += [f"{photo_name(first_photo - 1 + i)},{geo.lon[i]:.9f},{geo.lat[i]:.9f},{geo.alt_ellipsoid_m[i]:.3f},"
              f"{geo.yaw_deg[i]:.3f},{geo.pitch_deg[i]:.3f},{geo.roll_deg[i]:.3f}" for i in range(len(geo.lat))]
    return atomic_write(path, lambda f: f.write("\n".join(lines) + "\n"))


@dataclass(frozen=True)
class Gcp:
    """A suggested ground control marker."""

    position: np.ndarray
    """ENU, m."""
    on: str
    """``"target"`` or ``"ground"``."""
    photos: int
    """Photos that see it."""


@dataclass(frozen=True)
class _Markers:
    points: np.ndarray
    normals: np.ndarray


def _seen_by(points: np.ndarray, normals: np.ndarray, photos: Photos, camera: Camera, gsd_m: float) -> np.ndarray:
    """``(m, k)``: whether photo ``k`` has marker ``m`` in frame, at most ``gsd_m`` and within the markers'
    incidence limit (the coverage's test, :func:`optplan.photogrammetry.coverage._candidates`; occlusion not
    tested)."""
    pi, ki, _ = _candidates(_Markers(points, normals), photos.position, photos.yaw, photos.pitch_deg, camera, gsd_m,
                            _MARKER_INCIDENCE_DEG)
    seen = np.zeros((len(points), len(photos)), dtype=bool)
    seen[pi, ki] = True
    return seen


def _ground_candidates(scene: apf.Scene, target: Target) -> np.ndarray:
    """Points on the ground at the target's foot: 2 to 12 m out from its lowest band, along its width."""
    low = target.points[target.points[:, 2] <= np.quantile(target.points[:, 2], 0.1)]
    out_dir = target.n[:2] / max(float(np.linalg.norm(target.n[:2])), 1e-9)
    pts = np.concatenate([low[:, :2] + d * out_dir for d in (2.0, 5.0, 8.0, 12.0)])
    pts = pts[np.all((pts >= scene.bounds_min[:2]) & (pts <= scene.bounds_max[:2]), axis=1)]
    if not len(pts):
        return np.zeros((0, 3))
    grounds = [o for o in scene.obstacles if type(o).ground]
    z = np.full(len(pts), float(scene.bounds_min[2]))
    for o in grounds:
        z = np.maximum(z, o.height(pts))
    xyz = np.column_stack([pts, z])
    clear = scene.geometry.distance(xyz + [0.0, 0.0, 0.05]) > 0       # not under a box or an overhang
    return xyz[clear]


def suggest_gcps(scene: apf.Scene, target: Target, photos: Photos, camera: Camera, gsd_m: float) -> list[Gcp]:
    """Ground control markers for the survey (module docstring); fewer than :data:`GCP_MIN_COUNT` only where fewer
    places are seen by :data:`GCP_MIN_PHOTOS` photos."""
    rng = np.random.default_rng(0)
    keep = rng.permutation(len(target.points))[:_CANDIDATES]
    ground = _ground_candidates(scene, target)
    points = np.concatenate([target.points[keep], ground])
    normals = np.concatenate([target.normals[keep], np.tile([0.0, 0.0, 1.0], (len(ground), 1))])
    on_ground = np.r_[np.zeros(len(keep), dtype=bool), np.ones(len(ground), dtype=bool)]
    seen = _seen_by(points, normals, photos, camera, 2.0 * gsd_m)
    usable = seen.sum(axis=1) >= GCP_MIN_PHOTOS
    want = int(np.clip(round(target.area_m2 / 400.0), GCP_MIN_COUNT, 12))
    chosen: list[Gcp] = []
    dist = np.full(len(points), np.inf)
    start = int(np.argmax(np.where(usable, np.linalg.norm(points - target.centre, axis=1), -1)))
    pick = start if usable.any() else -1
    C = photos.position
    distances = _camera_distances(C, scene)
    while pick >= 0 and len(chosen) < want:
        usable[pick] = False
        cams = np.flatnonzero(seen[pick])
        visible = _lines_of_sight(C, cams, np.repeat(points[pick][None], len(cams), axis=0), scene, distances)
        if visible.sum() >= GCP_MIN_PHOTOS:
            chosen.append(Gcp(points[pick].copy(), "ground" if on_ground[pick] else "target", int(visible.sum())))
            dist = np.minimum(dist, np.linalg.norm(points - points[pick], axis=1))
        if not usable.any():
            break
        needs_ground = len(chosen) == want - 1 and not any(g.on == "ground" for g in chosen)
        pool = usable & on_ground if needs_ground and (usable & on_ground).any() else usable
        pick = int(np.argmax(np.where(pool, dist, -1)))
    return chosen


def gcp_rows(gcps: list[Gcp], home: Home | None) -> list[dict[str, Any]]:
    """The markers as rows of ``gcp.csv`` and ``summary.json``."""
    rows: list[dict[str, Any]] = []
    for i, g in enumerate(gcps):
        row: dict[str, Any] = {"id": f"GCP{i + 1}", "on": g.on, "x": round(float(g.position[0]), 3),
                               "y": round(float(g.position[1]), 3), "z": round(float(g.position[2]), 3),
                               "photos": g.photos}
        if home is not None:
            lat, lon, h = home.geodetic(g.position[None])
            row.update(lat=round(float(lat[0]), 9), lon=round(float(lon[0]), 9),
                       alt_ellipsoid_m=round(float(h[0]), 3))
            if home.geoid_height_m is not None:
                row["alt_msl_m"] = round(float(h[0]) - home.geoid_height_m, 3)
        rows.append(row)
    return rows
