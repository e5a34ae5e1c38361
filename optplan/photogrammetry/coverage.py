"""Coverage of a target by photos as photogrammetry counts it, computed on exact geometry (``docs/survey.md``).

A photo *views* a target point when the point is inside its frame (pinhole, no roll), within
:data:`MAX_INCIDENCE_DEG` of the point's normal, and at a GSD on the rock no worse than asked. The GSD on the rock is
the longest footprint, on the surface's tangent plane at the point, of a one-pixel step in any image direction:
``p * sigma_max(J)``, where ``p`` is the pixel pitch and ``J`` the ``3 x 2`` Jacobian of the map from the sensor to
the tangent plane (the ray through a sensor point meets the plane at ``C + (h / s) D``, ``D`` the ray's direction
scaled to depth ``f``, ``h`` the camera's height over the plane and ``s = -D . n``); its columns are
``(h / s) (e + D (e . n) / s)`` for the image's right and up vectors ``e``. On the optical axis this is
``r p / (f cos i)`` (slant range ``r``, incidence ``i``): the slant-range GSD over the cosine of the incidence; on a
plane parallel to the sensor it is ``z p / f`` (depth ``z``) everywhere in the frame. The depth GSD ``z p / f``
alone, what a plane parallel to the sensor gets, understates the pixel's size on rock seen obliquely: on a face
60 degrees from the ray a pixel is twice as long.

A point is covered when at least ``min_views`` (:data:`MIN_VIEWS` by default) of its views are unoccluded (the segment
from the camera to a point :data:`SURFACE_OFFSET_M` in front of the target point keeps a positive distance from every
obstacle: the judge's certified segment test, ``apf.ObstacleSet.segments_keep``) and two of those counted views'
rays meet at the point at :data:`MIN_TRIANGULATION_DEG` or more (its triangulation angle: the largest angle between
two of its counted views). The coverage is the covered fraction of the target's area. Motion blur of a photo is its
speed times the shutter time over the finest *depth* GSD among its views (the image moves by ``v t f / z`` on the
sensor, whatever the surface's tilt).

:func:`photo_overlaps` measures the forward overlap of each photo with the next of its lane and the side overlap of
each lane with the next one up of its pass, on the target's points each photo views (occlusion not counted: the
overlap of the frames on the rock, as a flight planner's is of the frames on the ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

import apf
from optplan.photogrammetry.camera import Camera, camera_axes
from optplan.photogrammetry.spec import MIN_VIEWS, SurveySpec
from optplan.photogrammetry.target import SURFACE_OFFSET_M, Target

__all__ = ["Coverage", "Overlaps", "Shots", "compute_coverage", "photo_overlaps", "photo_gsd_bounds", "rock_gsd_m",
           "MIN_VIEWS", "MIN_TRIANGULATION_DEG", "MAX_INCIDENCE_DEG", "SURFACE_OFFSET_M"]

MIN_TRIANGULATION_DEG = 10.0
"""Least triangulation angle of a covered point, degrees: the largest angle between two of its counted views' rays.
COLMAP does not triangulate below 1.5 degrees (``IncrementalTriangulator``'s ``min_angle``); depth error grows as
the inverse of the base-to-depth ratio, and 10 degrees (``B/H`` about 0.18) is the offset PhotoMesh asks between the
at least three cameras that see each point."""
MAX_INCIDENCE_DEG = 60.0

Shots = tuple[np.ndarray, np.ndarray, np.ndarray]
"""Photos as ``(positions (k, 3) ENU m, yaw (k,) rad, gimbal pitch (k,) degrees)``."""


@dataclass(frozen=True)
class Coverage:
    """Views of each target point and what they give."""

    views: np.ndarray
    """``(N,)`` photos that view each target point (in frame, within the incidence limit, at the GSD on the rock)."""
    covered: np.ndarray
    """``(N,)`` whether at least ``min_views`` of those views are unoccluded and two of them meet at
    :data:`MIN_TRIANGULATION_DEG` or more."""
    best_gsd_m: np.ndarray
    """``(N,)`` finest GSD on the rock among each point's views, m/px (``inf`` unseen)."""
    photo_gsd_m: np.ndarray
    """``(k,)`` finest depth GSD (``z p / f``, what sets the motion blur) among each photo's views, m/px (``nan`` where
    it gives none)."""
    fraction: float
    """Covered fraction of the target's area."""
    worst_gsd_m: float
    """Largest GSD on the rock among the views counted for the covered points, m/px (``nan`` when nothing is
    covered)."""
    occluded_views: int
    """Views tested and found hidden."""
    triangulation_deg: np.ndarray
    """``(N,)`` largest angle between two of each point's counted views, degrees (``nan`` with fewer than two)."""
    min_views: int = MIN_VIEWS
    """Unoccluded views a covered point needs."""

    def summary(self) -> dict[str, Any]:
        covered = self.covered
        angles = self.triangulation_deg[covered]
        return {"coverage": self.fraction, "worst_gsd_cm": 100 * self.worst_gsd_m,
                "median_gsd_cm": 100 * float(np.median(self.best_gsd_m[covered])) if covered.any() else math.nan,
                "occluded_views": self.occluded_views,
                "views": {"median": float(np.median(self.views)), "max": int(self.views.max(initial=0))},
                "coverage_rule": {"min_views": self.min_views, "min_triangulation_deg": MIN_TRIANGULATION_DEG,
                                  "max_incidence_deg": MAX_INCIDENCE_DEG, "gsd": "on the rock (incidence counted)"},
                "triangulation_deg": {"min": float(angles.min()), "p05": float(np.percentile(angles, 5)),
                                      "median": float(np.median(angles))} if covered.any() else None}


def compute_coverage(target: Target, shots: Shots, camera: Camera, gsd_m: float, scene: apf.Scene,
                     min_views: int = MIN_VIEWS) -> Coverage:
    """The coverage of ``target`` by the photos ``shots`` (:data:`Shots`), each covered point needing ``min_views``
    unoccluded views (see the module docstring).

    Lines of sight cost an exact segment test each (about 10 us on the sea cliff's 93,000 triangles), so they are
    tested in rounds, finest GSD first, until every point has ``min_views`` unoccluded views two of which meet at
    :data:`MIN_TRIANGULATION_DEG` (then one more view a round), or no views left: which points are covered is
    decided exactly, at a fraction of the cost of testing every view. The views counted are those found unoccluded;
    a point's triangulation angle is the largest among them (at least that among all its views)."""
    positions, yaw, pitch_deg = shots
    C = np.atleast_2d(np.asarray(positions, dtype=float))
    pi, ki, g = _candidates(target, C, yaw, pitch_deg, camera, gsd_m)
    order = np.lexsort((g, pi))                       # by point, finest GSD first
    pi, ki, g = pi[order], ki[order], g[order]
    rays = target.points[pi] - C[ki]
    rays /= np.linalg.norm(rays, axis=1)[:, None]
    n = len(target.points)
    views = np.bincount(pi, minlength=n)
    first = np.concatenate([[0], np.cumsum(views)[:-1]])
    found, tried = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
    visible = np.zeros(len(pi), dtype=bool)
    angle = np.full(n, np.nan)
    distances = _camera_distances(C, scene)                              # each camera's, once
    while True:
        met = (found >= min_views) & (angle >= MIN_TRIANGULATION_DEG)
        take = np.minimum(np.maximum(min_views - found, 1), views - tried)
        take[met] = 0
        if not take.any():
            break
        pts = np.repeat(np.arange(n), take)
        idx = first[pts] + tried[pts] + (np.arange(len(pts)) - np.repeat(np.cumsum(take) - take, take))
        visible[idx] = _lines_of_sight(C, ki[idx], target.points[pi[idx]], scene, distances)
        np.add.at(found, pts, visible[idx])
        tried += take
        angle = _largest_angles(n, pi[visible], rays[visible])
    covered = (found >= min_views) & (angle >= MIN_TRIANGULATION_DEG)
    best = _finest(n, pi, g)
    depth = camera.gsd_m(((target.points[pi] - C[ki]) * camera_axes(yaw, pitch_deg)[0][ki]).sum(axis=1))
    photo = _finest(len(C), ki, depth)
    photo[~np.isfinite(photo)] = np.nan
    counted = visible & covered[pi]
    return Coverage(views, covered, best, photo, float(target.areas[covered].sum() / target.areas.sum()),
                    float(g[counted].max()) if counted.any() else math.nan, int(tried.sum() - found.sum()), angle,
                    int(min_views))


def _largest_angles(n: int, point: np.ndarray, rays: np.ndarray) -> np.ndarray:
    """The largest angle between two of the unit ``rays`` of each of ``n`` points (``point`` sorted: the ray's
    point), degrees, ``(n,)`` (``nan`` with fewer than two)."""
    counts = np.bincount(point, minlength=n)
    start = np.cumsum(counts) - counts
    size = counts[point]
    a = np.repeat(np.arange(len(point)), size)                  # every pair of rays of one point
    b = start[point][a] + np.arange(len(a)) - np.repeat(np.cumsum(size) - size, size)
    least = np.full(n, 1.0)
    np.minimum.at(least, point[a], (rays[a] * rays[b]).sum(axis=1))
    out: np.ndarray = np.where(counts >= 2, np.degrees(np.arccos(np.clip(least, -1.0, 1.0))), np.nan)
    return out


def rock_gsd_m(points: np.ndarray, normals: np.ndarray, camera_position: np.ndarray, axis: np.ndarray,
               right: np.ndarray, up: np.ndarray, camera: Camera) -> np.ndarray:
    """The GSD on the rock (see the module docstring) of ``points`` ``(n, 3)`` with unit outward ``normals`` seen
    from one camera (its position and its unit optical axis, image right and image up), m/px, ``(n,)``; ``inf``
    where the ray meets the surface from behind or along it."""
    v = points - camera_position
    z = v @ axis
    D = (camera.focal_mm / 1000.0) * v / np.where(z > 0, z, np.nan)[:, None]   # the ray, scaled to depth f
    s = -(D * normals).sum(axis=1)
    h = -(v * normals).sum(axis=1)                                              # the camera's height over the plane
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = h / s
        cols = [lam[:, None] * (e[None] + D * ((normals @ e) / s)[:, None]) for e in (right, up)]
        a, b, c = ((cols[0] ** 2).sum(axis=1), (cols[0] * cols[1]).sum(axis=1), (cols[1] ** 2).sum(axis=1))
        sigma = np.sqrt((a + c) / 2 + np.sqrt(((a - c) / 2) ** 2 + b**2))
    out: np.ndarray = np.where((s > 0) & (h > 0) & np.isfinite(sigma), sigma * camera.pixel_pitch_mm / 1000.0,
                               np.inf)
    return out


@dataclass(frozen=True)
class Overlaps:
    """The forward overlap of each photo and the side overlap of each lane, achieved on the rock
    (:func:`photo_overlaps`)."""

    forward: np.ndarray
    """``(k,)`` per photo: the area it and the next photo of its lane both view over the smaller of their views
    (``nan``: the last of its lane, or one of them views nothing)."""
    side: np.ndarray
    """``(L,)`` per lane: the area its photos and those of the next lane up of its pass both view over the smaller
    of the two (``nan``: the top lane of its pass, or one of them views nothing)."""
    lane: np.ndarray
    """``(k,)`` each photo's lane (an index of :attr:`side`)."""
    lane_pitch_deg: np.ndarray
    """``(L,)`` each lane's gimbal pitch (its pass)."""
    front_asked: float
    side_asked: float
    centres: np.ndarray
    """``(k, 3)`` the area-weighted centre of what each photo views, ENU (``nan`` where it views nothing)."""

    def below(self) -> tuple[np.ndarray, np.ndarray]:
        """The photos whose forward overlap and the lanes whose side overlap fall below what was asked (1 % slack for
        the target's sampling), as boolean masks."""
        with np.errstate(invalid="ignore"):
            return self.forward < self.front_asked - 0.01, self.side < self.side_asked - 0.01

    def summary(self, scene: apf.Scene, positions: np.ndarray, first_photo: int = 1) -> dict[str, Any]:
        """``summary.json``'s ``survey.overlap_achieved``: asked against achieved, per lane, the worst photo and lane
        with their places (the camera's and the centre of what it views on the face)."""
        from optplan.photogrammetry.places import place

        low_f, low_s = self.below()

        def stats(v: np.ndarray) -> dict[str, Any]:
            v = v[np.isfinite(v)]
            return {"min": float(v.min()), "median": float(np.median(v))} if len(v) else {"min": None, "median": None}

        def r(v: float) -> float | None:
            return round(float(v), 4) if np.isfinite(v) else None

        per_lane = [[r(v) for v in self.forward[self.lane == j]] for j in range(len(self.side))]
        front: dict[str, Any] = {"asked": self.front_asked, **stats(self.forward), "photos_below": int(low_f.sum()),
                                 "per_lane": per_lane}
        if np.isfinite(self.forward).any():
            k = int(np.nanargmin(self.forward))
            front["worst_photo"] = {"photo": first_photo + k, "lane": int(self.lane[k]), "overlap": r(self.forward[k]),
                                    "camera": place(scene, positions[k]),
                                    "on_face": place(scene, self.centres[k]) if np.isfinite(self.centres[k]).all()
                                    else None}
        side: dict[str, Any] = {"asked": self.side_asked, **stats(self.side), "lanes_below": int(low_s.sum()),
                                "per_lane": [r(v) for v in self.side]}
        if np.isfinite(self.side).any():
            j = int(np.nanargmin(self.side))
            mine = np.flatnonzero(self.lane == j)
            side["worst_lane"] = {"lane": j, "pitch_deg": float(self.lane_pitch_deg[j]), "overlap": r(self.side[j]),
                                  "camera": place(scene, positions[mine[len(mine) // 2]])}
        return {"front": front, "side": side, "measured_on": "the target points each photo views: in frame, within "
                f"{MAX_INCIDENCE_DEG:g} degrees of the normal, at the GSD on the rock; occlusion not counted"}


def photo_overlaps(target: Target, shots: Shots, spec: SurveySpec, lane: np.ndarray, rank: np.ndarray) -> Overlaps:
    """The overlaps achieved by the photos ``shots`` (:data:`Shots`) in lanes ``lane`` ``(k,)`` (``0 .. L-1``), in
    the order ``rank`` ``(k,)`` along each lane, against those ``spec`` asks for, at its GSD with its camera.

    What a photo views is the set of target points it views (in frame, within :data:`MAX_INCIDENCE_DEG`, at ``gsd_m``
    or finer on the rock; occlusion not counted), weighted by area. The forward overlap of a photo is the area it
    and the next photo of its lane (by ``rank``) both view over the smaller of the two views (equal views on a plane
    parallel to the sensor: the share of a frame, as a flight planner counts it; at the target's end, where the next
    photo views only what is left of it, not a shortfall); the side overlap of a lane is the same of the area its
    photos view and the next lane up of its pass views (lanes of one gimbal pitch, ordered by the median face height
    of their photos)."""
    positions, yaw, pitch_deg = shots
    C = np.atleast_2d(np.asarray(positions, dtype=float))
    lane = np.asarray(lane, dtype=int)
    pi, ki, _ = _candidates(target, C, yaw, pitch_deg, spec.camera, spec.gsd_m)
    seen = np.zeros((len(target.points), len(C)), dtype=bool)
    seen[pi, ki] = True
    A = target.areas
    own = A @ seen
    with np.errstate(invalid="ignore", divide="ignore"):
        centres = (seen * A[:, None]).T @ target.points / own[:, None]
    forward = np.full(len(C), np.nan)
    order = np.lexsort((rank, lane))
    same = lane[order[:-1]] == lane[order[1:]]
    k, nxt = order[:-1][same], order[1:][same]
    with np.errstate(invalid="ignore", divide="ignore"):
        least = np.minimum(own[k], own[nxt])
        forward[k] = np.where(least > 0, (A @ (seen[:, k] & seen[:, nxt])) / least, np.nan)
    n_lanes = int(lane.max(initial=-1)) + 1
    pitch = np.array([pitch_deg[lane == j][0] if (lane == j).any() else np.nan for j in range(n_lanes)])
    height = np.array([np.median(target.face_coords(C[lane == j])[:, 1]) if (lane == j).any() else np.nan
                       for j in range(n_lanes)])
    union = np.column_stack([seen[:, lane == j].any(axis=1) for j in range(n_lanes)]) if n_lanes else seen[:, :0]
    sides = np.full(n_lanes, np.nan)
    for p in np.unique(pitch[np.isfinite(pitch)]):
        up = [j for j in np.argsort(height) if pitch[j] == p]
        for j, above in zip(up[:-1], up[1:], strict=True):
            least = min(A @ union[:, j], A @ union[:, above])
            sides[j] = A @ (union[:, j] & union[:, above]) / least if least > 0 else np.nan
    return Overlaps(forward, sides, lane, pitch, spec.front, spec.side, centres)


def photo_gsd_bounds(target: Target, positions: np.ndarray, yaw: float | np.ndarray, pitch_deg: np.ndarray,
                     camera: Camera, gsd_m: float) -> np.ndarray:
    """The finest depth GSD (what sets the motion blur) among each photo's views (occlusion not tested: at most the
    finest of its unoccluded views), ``(k,)``, m/px (``nan`` where it has none)."""
    C = np.atleast_2d(positions)
    yaw = np.broadcast_to(yaw, len(C))
    pi, ki, _ = _candidates(target, C, yaw, pitch_deg, camera, gsd_m)
    depth = camera.gsd_m(((target.points[pi] - C[ki]) * camera_axes(yaw, pitch_deg)[0][ki]).sum(axis=1))
    out = _finest(len(C), ki, depth)
    return np.where(np.isfinite(out), out, np.nan)


def _finest(n: int, index: np.ndarray, gsd: np.ndarray) -> np.ndarray:
    """The least ``gsd`` of each of ``n`` items over the views ``index`` holds, ``(n,)`` (``inf`` with none)."""
    out = np.full(n, np.inf)
    np.minimum.at(out, index, gsd)
    return out


class SurfacePoints(Protocol):
    """Points on a surface with their outward normals (a :class:`Target`, or ground control markers)."""

    @property
    def points(self) -> np.ndarray: ...

    @property
    def normals(self) -> np.ndarray: ...


def _candidates(target: SurfacePoints, C: np.ndarray, yaw: np.ndarray, pitch_deg: np.ndarray, camera: Camera,
                gsd_m: float, max_incidence_deg: float = MAX_INCIDENCE_DEG
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every (point, photo) pair in frame, at ``gsd_m`` or finer on the rock (:func:`rock_gsd_m`) and within
    ``max_incidence_deg`` of the point's normal: point index, photo index, GSD on the rock (occlusion not tested)."""
    from optplan.photogrammetry._views import views  # compiled: Numba imported at the first survey

    def rows(a: np.ndarray, n: int) -> np.ndarray:  # n float64 rows, writable (one compiled signature); the
        return np.array(np.broadcast_to(a, (n, 3)), dtype=float, order="C")    # kernel reads them unchecked

    th, tv = camera.half_tangents
    limits = (float(th), float(tv), math.cos(math.radians(max_incidence_deg)), float(gsd_m),
              camera.focal_mm / 1000.0, float(camera.pixel_pitch_mm))
    n, k = len(target.points), len(C)
    axis, right, up = camera_axes(yaw, pitch_deg)
    cameras = (rows(C, k), rows(axis, k), rows(right, k), rows(up, k))
    return views(rows(target.points, n), rows(target.normals, n), cameras, limits)


def _camera_distances(C: np.ndarray, scene: apf.Scene) -> np.ndarray | None:
    """The cameras' signed distances to the scene, as :func:`_lines_of_sight` takes them (``None`` without
    obstacles)."""
    return scene.geometry.distance(C) if scene.obstacles else None


def _lines_of_sight(C: np.ndarray, k: np.ndarray, points: np.ndarray, scene: apf.Scene,
                    distances: np.ndarray | None) -> np.ndarray:
    """Whether nothing lies between each camera ``C[k_i]`` and the point :data:`SURFACE_OFFSET_M` in front of its
    target point ``points_i`` (the judge's exact segment test); ``distances``: :func:`_camera_distances` of ``C``."""
    if distances is None or not len(k):
        return np.ones(len(k), dtype=bool)
    w = C[k] - points
    end = points + SURFACE_OFFSET_M * w / np.linalg.norm(w, axis=1)[:, None]
    return scene.geometry.segments_keep(C[k], end, 0.0, da=distances[k])
