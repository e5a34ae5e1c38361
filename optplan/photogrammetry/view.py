"""What a picture of a survey shows besides its flight: the photos and the outline of the target
(:class:`~optplan.setpoints.formats.SurveyView`, drawn by the KML/KMZ of :mod:`optplan.setpoints.kml`, ``mission.kmz``
of every survey folder).

- :func:`survey_view` takes them from a survey just planned (:class:`~optplan.photogrammetry.SurveyResult`).
- :func:`folder_view` reads them back from a survey folder (``optplan export DIR --format kml``): its
  ``photos.csv`` with every value checked (:func:`read_photos_csv`: nothing read from a file is trusted unchecked),
  the target's outline from the scene the folder's plan was checked in.
- :func:`target_outline`: a polygon target is its own polygon; a region target (the terrain or a mesh inside a
  plan-view polygon and a height band) is outlined by the concave hull of its sample points in the face's
  coordinates (:meth:`~optplan.photogrammetry.target.Target.face_coords`), each corner a sample point on the
  surface, so the outline lies on the rock.
"""

from __future__ import annotations

import csv
import math
import os
import stat
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from optplan.errors import InputError
from optplan.photogrammetry.photos import PHOTO_COLUMNS
from optplan.photogrammetry.spec import PolygonTarget, RegionTarget
from optplan.setpoints.formats import SurveyView

if TYPE_CHECKING:
    import apf
    from optplan.photogrammetry.result import SurveyResult
    from optplan.photogrammetry.target import Target
    from optplan.setpoints.mission import Home
    from optplan.setpoints.sampling import Setpoints

__all__ = ["survey_view", "folder_view", "read_photos_csv", "target_outline",
           "PHOTOS_CSV_COLUMNS"]

PHOTOS_CSV_COLUMNS = (*PHOTO_COLUMNS, "gimbal_yaw_deg", "lat", "lon", "alt_ellipsoid_m", "alt_msl_m", "yaw_deg",
                      "pitch_deg", "roll_deg", "flight")
"""Every column ``photos.csv`` may have (its first six always, in that order)."""
_MAX_PHOTOS_BYTES = 16 * 2 ** 20
_MAX_OFFSET_M = 1.0
"""A photo farther than this from the setpoints at its time is not of this flight."""
_GEO_TOL_M = 0.01
"""``lat,lon,alt_ellipsoid_m`` of a row and its ``x,y,z`` through the origin agree to this, m."""
_YAW_TOL_DEG = 0.01
_OUTLINE_RATIO = 0.3
"""``shapely.concave_hull``'s ratio for a region target's outline (1 is the convex hull)."""


def survey_view(result: SurveyResult) -> SurveyView | None:
    """The photos and the target's outline of a survey of one flight just planned (``None`` without photos)."""
    photos = result.photos
    if photos is None or not len(photos):
        return None
    rows = np.column_stack([photos.t, photos.position, photos.yaw, photos.pitch_deg])
    outline = None if result.target is None else target_outline(result.target, result.spec.target)
    return SurveyView(rows, result.first_photo, outline)


def target_outline(target: Target, spec: RegionTarget | PolygonTarget) -> np.ndarray:
    """The outline of the survey's target, ENU, m, ``(m, 3)``, closed (module docstring)."""
    import shapely

    if isinstance(spec, PolygonTarget):
        ring = np.asarray(spec.polygon, dtype=float)
    else:
        st = target.face_coords(target.points)
        points = shapely.MultiPoint(st)
        hull = shapely.concave_hull(points, ratio=_OUTLINE_RATIO)
        if not isinstance(hull, shapely.Polygon) or hull.is_empty:
            hull = points.convex_hull
        if not isinstance(hull, shapely.Polygon) or hull.is_empty:     # the samples on a line: their two ends
            ends = np.argsort(st[:, 0])[[0, -1]]
            return np.asarray(target.points[np.r_[ends, ends[:1]]], dtype=float)
        corners = np.asarray(hull.exterior.coords)[:-1]
        from scipy.spatial import cKDTree

        _, index = cKDTree(st).query(corners)         # the corners are sample points: their 3-D positions
        ring = np.asarray(target.points, dtype=float)[np.asarray(index, dtype=int)]
    return np.vstack([ring, ring[:1]])


def _photos_text(path: Path) -> str:
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise InputError(str(path), "<file>", str(path), "is not a regular file")
        if info.st_size > _MAX_PHOTOS_BYTES:
            raise InputError(str(path), "<file>", info.st_size, f"bytes, more than {_MAX_PHOTOS_BYTES} for a "
                             "photos.csv")
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(str(path), "<file>", str(path), f"cannot be read ({e}): re-run `optplan survey`") from None


def _header(path: Path, header: list[str] | None) -> tuple[str, ...]:
    columns = tuple(c.strip() for c in header or ())
    n = len(PHOTO_COLUMNS)
    if (columns[:n] != PHOTO_COLUMNS or not set(columns[n:]) <= set(PHOTOS_CSV_COLUMNS)
            or len(set(columns)) != len(columns)):
        raise InputError(str(path), "<header>", ",".join(columns), f"expected {','.join(PHOTO_COLUMNS)}, then any "
                         f"of {','.join(PHOTOS_CSV_COLUMNS[n:])} (optplan survey's photos.csv)")
    return columns


def _row(path: Path, k: int, row: list[str], columns: tuple[str, ...]) -> dict[str, float]:
    """Row ``k``'s values by column, each a finite number."""
    if len(row) != len(columns):
        raise InputError(str(path), f"row {k}", ",".join(row), f"expected {len(columns)} values "
                         f"({','.join(columns)})")
    out = {}
    for column, text in zip(columns, row, strict=True):
        try:
            out[column] = float(text)
        except ValueError:
            out[column] = math.nan
        if not math.isfinite(out[column]):
            raise InputError(str(path), f"row {k}, {column}", text, "expected a finite number")
    return out


def _check_row(path: Path, k: int, v: dict[str, float], before: float | None, setpoints: Setpoints,
               home: Home | None) -> None:
    """Row ``k`` against the flight: its time within the setpoints and after ``before``, its pitch a gimbal's, its
    position on the setpoints at its time, its geodetic columns its ENU ones through ``home``."""
    from optplan.setpoints.frames import yaw_enu_to_ned
    from optplan.setpoints.stream_settings import GIMBAL_PITCH_DEG

    source, when = str(path), v["t"]
    if not -1e-6 <= when <= setpoints.duration + 1e-6:
        raise InputError(source, f"row {k}, t", when, f"outside the setpoints' span 0..{setpoints.duration:.3f} s: "
                         "the photos are not of this flight; re-run `optplan survey`")
    if before is not None and when <= before:
        raise InputError(source, f"row {k}, t", when, f"not after the photo before it ({before:g} s): photo times "
                         "must increase")
    low, high = GIMBAL_PITCH_DEG
    if not low <= v["pitch"] <= high:
        raise InputError(source, f"row {k}, pitch", v["pitch"], f"outside the gimbal's {low:g}..{high:g} degrees "
                         "(0 level, negative down)")
    xyz = [v["x"], v["y"], v["z"]]
    at = [float(np.interp(when, setpoints.t, setpoints.position[:, i])) for i in range(3)]
    if (off := math.dist(at, xyz)) > _MAX_OFFSET_M:
        raise InputError(source, f"row {k}, x,y,z", xyz, f"{off:.2f} m from the setpoints at t = {when:g} s (more "
                         f"than {_MAX_OFFSET_M:g} m): the photos are not of this flight; re-run `optplan survey`")
    if "yaw_deg" in v:
        heading = math.degrees(float(yaw_enu_to_ned(np.asarray(v["yaw"])))) % 360.0
        if abs((v["yaw_deg"] - heading + 180.0) % 360.0 - 180.0) > _YAW_TOL_DEG:
            raise InputError(source, f"row {k}, yaw_deg", v["yaw_deg"], f"is not the row's yaw {v['yaw']:g} rad "
                             f"(ENU) as a heading from north ({heading:.3f} degrees): the file was edited")
    if "pitch_deg" in v and abs(v["pitch_deg"] - (v["pitch"] + 90.0)) > _YAW_TOL_DEG:
        raise InputError(source, f"row {k}, pitch_deg", v["pitch_deg"], f"is not the row's gimbal pitch "
                         f"{v['pitch']:g} + 90 degrees (0 looking down, 90 level): the file was edited")
    n = None if home is None else home.geoid_height_m
    if n is not None and {"alt_msl_m", "alt_ellipsoid_m"} <= set(v) and abs(
            v["alt_msl_m"] - (v["alt_ellipsoid_m"] - n)) > _GEO_TOL_M:
        raise InputError(source, f"row {k}, alt_msl_m", v["alt_msl_m"], f"is not the row's alt_ellipsoid_m less "
                         f"the origin's geoid height {n:g} m: the file was edited, or is of another origin")
    if home is not None and {"lat", "lon", "alt_ellipsoid_m"} <= set(v):
        back = home.enu(np.array([v["lat"]]), np.array([v["lon"]]), np.array([v["alt_ellipsoid_m"]]))[0]
        if (off := math.dist(back, xyz)) > _GEO_TOL_M:
            raise InputError(source, f"row {k}, lat,lon,alt_ellipsoid_m", [v["lat"], v["lon"], v["alt_ellipsoid_m"]],
                             f"{off:.3f} m from the row's x,y,z through the origin: the file was edited, or is of "
                             "another origin")


def read_photos_csv(path: str | os.PathLike[str], setpoints: Setpoints, home: Home | None = None,
                    columns: tuple[str, ...] = PHOTO_COLUMNS) -> np.ndarray:
    """The ``columns`` (default ``t,x,y,z,yaw,pitch``) of a survey folder's ``photos.csv``, ``(k, len(columns))``,
    every row checked against the flight it belongs to (``gimbal_yaw_deg`` 0 where the file has none: an older
    optplan's).

    Checked: a regular UTF-8 file of at most 16 MiB; the header (the six columns first, then only columns
    ``photos.csv`` has, :data:`PHOTOS_CSV_COLUMNS`); 1 to ``len(setpoints)`` rows, each of finite numbers; the
    times within the setpoints' span and increasing; the gimbal pitch within the gimbal's range; each position
    within 1 m of the setpoints at its time; ``yaw_deg`` the heading of ``yaw`` and ``pitch_deg`` the pitch + 90;
    and, given the origin ``home``, ``lat,lon,alt_ellipsoid_m`` its ``x,y,z`` to 1 cm and ``alt_msl_m`` the
    ellipsoidal height less the origin's geoid height.

    Raises
    ------
    InputError
        Naming the file, the row and column, and the value.
    """
    path = Path(path)
    reader = csv.reader(_photos_text(path).splitlines())
    header = _header(path, next(reader, None))
    rows = list(reader)
    if not rows or len(rows) > len(setpoints):
        raise InputError(str(path), "<rows>", len(rows), f"expected 1 to {len(setpoints)} photos (one a setpoint "
                         "at most): re-run `optplan survey`")
    out = np.empty((len(rows), len(columns)))
    before = None
    for k, row in enumerate(rows, start=1):
        values = {"gimbal_yaw_deg": 0.0, **_row(path, k, row, header)}
        _check_row(path, k, values, before, setpoints, home)
        out[k - 1] = [values[c] for c in columns]
        before = values["t"]
    return out


def folder_view(folder: str | os.PathLike[str], scene: apf.Scene, setpoints: Setpoints,
                home: Home | None = None) -> SurveyView | None:
    """The photos and the target's outline of a survey folder (``None`` for the folder of a plan: no survey).

    The photos are the folder's ``photos.csv`` (:func:`read_photos_csv`, against ``setpoints``: the folder's own);
    the outline is the target of the survey section of ``scene`` (the scene the folder's plan was checked in).

    Raises
    ------
    InputError
        Not a plan folder; a survey folder without ``photos.csv``, or a bad one; a ``survey.first_photo`` that is not
        a whole number from 1.
    """
    from optplan.folder import open_plan_folder

    folder = Path(folder)
    summary = open_plan_folder(folder).summary
    if "survey" not in summary:
        return None
    photos = folder / "photos.csv"
    if not photos.exists():
        raise InputError(str(folder), "photos.csv", None, "missing in a survey folder (summary.json has a 'survey' "
                         "key): re-run `optplan survey`")
    first = summary["survey"].get("first_photo", 1)
    if not isinstance(first, int) or isinstance(first, bool) or not 1 <= first <= 10 ** 7:
        raise InputError(str(folder / "summary.json"), "survey.first_photo", first, "expected a whole number from 1")
    rows = read_photos_csv(photos, setpoints, home)
    return SurveyView(rows, first, _scene_outline(scene))


def _scene_outline(scene: apf.Scene) -> np.ndarray | None:
    """The outline of the target of the scene's survey section (``None`` without one)."""
    if not scene.survey:
        return None
    from optplan.photogrammetry.spec import survey_spec
    from optplan.photogrammetry.target import build_target

    spec = survey_spec(scene.survey, scene.source)
    # coverage 0: a picture of the target the survey was planned for (with the coverage it was planned with, which
    # a command line may have lowered), not a second judgement of it
    return target_outline(build_target(spec.target, scene, scene.source, coverage=0.0), spec.target)

