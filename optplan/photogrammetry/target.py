"""The surface to photograph, as area-weighted sample points with outward normals, and its face frame.

A region target takes the triangles of the scene's terrain and meshes (the same triangles the judge measures,
``apf/obstacles/triangles.py``) whose slope (the angle of the outward normal from the vertical) is at least
``min_slope_deg``; each is one sample at its centroid weighted by its area (a big one, as a coarse mesh's, is cut
into sub-triangles first: :func:`_subdivided`), kept where it lies inside the plan-view polygon and the height
band. A polygon target is sampled on a square grid in its plane (at most about
:data:`MAX_POINTS` cells), its normal pointing out of an obstacle it bounds (a box's face: 5 cm behind it is inside
the box), else towards the start. Samples facing away from the target's main horizontal direction (the back of a
slab inside the same region) are left out, with a warning: one heading cannot photograph both sides.

The face frame: ``n`` the area-weighted mean outward normal, ``u = z x n / |z x n|`` horizontal along the face and
``v = n x u`` up the face; a point's face coordinates are ``s = (p - c) . u`` and ``t = (p - c) . v`` about the
area-weighted centre ``c``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

import apf
from apf._types import FloatArray
from optplan.errors import InputError
from optplan.photogrammetry.spec import PolygonTarget, RegionTarget

__all__ = ["Target", "build_target", "MAX_POINTS", "MIN_FACE_SLOPE_DEG", "MIN_AREA_M2", "MIN_SAMPLES",
           "SURFACE_OFFSET_M"]

MAX_POINTS = 6000
"""Most sample points of a target (a larger set is thinned with a fixed seed, the weights kept)."""
SAMPLES = 1500
"""A region's triangles more than 4 times its area over this are cut into sub-triangles of about that area."""
MIN_FACE_SLOPE_DEG = 30.0
"""Least mean slope of a target: the survey flies horizontal lanes facing a face, not a roof."""
MIN_AREA_M2 = 0.01
"""Least area of a target, m^2 (a 10 cm square; a polygon's samples are at most 5 cm apart)."""
MIN_SAMPLES = 4
"""Fewest sample points of a target (a region's height band a hair thick holds one triangle's centroid)."""
SURFACE_OFFSET_M = 0.1
"""How far in front of a target point its line of sight is judged to end, m (the point lies on the surface): the
coverage's visibility and the target's own check of what no photo can see."""
_PLANAR_TOL = 0.05

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Target:
    """Sample points of the target surface and its face frame (see the module docstring)."""

    points: FloatArray
    """``(N, 3)`` ENU, m."""
    normals: FloatArray
    """``(N, 3)`` unit outward normals."""
    areas: FloatArray
    """``(N,)`` area each point stands for, m^2."""
    centre: FloatArray
    u: FloatArray
    v: FloatArray
    n: FloatArray

    @property
    def area_m2(self) -> float:
        return float(self.areas.sum())

    def face_coords(self, p: np.ndarray) -> np.ndarray:
        """``(s, t)`` of points ``(n, 3)``, ``(n, 2)``."""
        q = np.atleast_2d(p) - self.centre
        return np.column_stack([q @ self.u, q @ self.v])

    @property
    def slope_deg(self) -> float:
        """The mean slope of the face, degrees from horizontal."""
        return math.degrees(math.acos(float(np.clip(self.n[2], -1, 1))))


def build_target(spec: RegionTarget | PolygonTarget, scene: apf.Scene, source: str = "survey", *,
                 coverage: float = 0.95) -> Target:
    """Sample the target of a survey in ``scene``.

    Checked: the target is at least :data:`MIN_AREA_M2` and holds :data:`MIN_SAMPLES` sample points, lies inside
    the scene's bounds, is a face (mean slope at least :data:`MIN_FACE_SLOPE_DEG`), and can be seen: a sample whose
    point :data:`SURFACE_OFFSET_M` in front of it (along its normal) lies inside or on an obstacle is one no photo can
    cover (the coverage's line of sight ends there); more of them than ``1 - coverage`` of the area (inside a box,
    behind one standing flush against it, under the terrain) is refused, fewer are a warning.

    Raises
    ------
    InputError
        Naming ``survey.target`` (or its key) and the target on any of those, a region that holds no surface steep
        enough, or a polygon that is not planar or not simple.
    """
    if isinstance(spec, PolygonTarget):
        P, N, A = _polygon_samples(spec, scene, source)
    elif isinstance(spec, RegionTarget):
        P, N, A = _region_samples(spec, scene, source)
    else:
        raise InputError(source, "survey.target", spec, "expected a RegionTarget or a PolygonTarget")
    _check_size(spec, P, A, source)
    _check_bounds(spec, P, A, scene, source)
    P, N, A, away = _one_side(P, N, A, scene.start)
    if away > 0:
        log.warning("%s: survey.target: %.0f m^2 of it faces away from the rest (the back of a slab, an overhang "
                    "seen from behind): left out, one heading cannot photograph both sides", source, away)
    if len(P) > MAX_POINTS:
        keep = np.sort(np.random.default_rng(0).choice(len(P), MAX_POINTS, replace=False))
        P, N, A = P[keep], N[keep], A[keep] * (A.sum() / A[keep].sum())
    _check_seen(spec, P, N, A, scene, source, coverage)
    n = (A[:, None] * N).sum(axis=0)
    if np.linalg.norm(n) < 1e-6 * A.sum():
        raise InputError(source, "survey.target", _described(spec), "its parts face opposite ways and cancel out: "
                         "no heading faces it (narrow the region to one face)")
    n /= np.linalg.norm(n)
    slope = math.degrees(math.acos(float(np.clip(n[2], -1, 1))))
    if not MIN_FACE_SLOPE_DEG <= slope <= 180 - MIN_FACE_SLOPE_DEG:
        raise InputError(source, "survey.target", _described(spec),
                         f"its mean slope is {slope:.0f} degrees: the survey flies horizontal lanes facing a face, so "
                         f"the target's mean slope must be at least {MIN_FACE_SLOPE_DEG:g} degrees (narrow the region "
                         "to the face, or raise min_slope_deg)")
    u = np.cross([0.0, 0.0, 1.0], n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    centre = (A[:, None] * P).sum(axis=0) / A.sum()
    for a in (P, N, A, centre, u, v, n):
        a.setflags(write=False)
    return Target(P, N, A, centre, u, v, n)


def _described(spec: RegionTarget | PolygonTarget) -> dict[str, Any]:
    """The target as the scene file gives it (for messages)."""
    if isinstance(spec, PolygonTarget):
        return {"polygon": [list(p) for p in spec.polygon]}
    return {"region": [list(p) for p in spec.region], "z": list(spec.z), "min_slope_deg": spec.min_slope_deg}


def _check_size(spec: RegionTarget | PolygonTarget, P: np.ndarray, A: np.ndarray, source: str) -> None:
    area = float(A.sum()) if len(A) else 0.0
    if len(P) < MIN_SAMPLES or not area >= MIN_AREA_M2:
        raise InputError(source, "survey.target", _described(spec), f"the target is {area:.2g} m^2 and holds "
                         f"{len(P)} sample points: at least {MIN_AREA_M2:g} m^2 and {MIN_SAMPLES} points (5 cm apart "
                         "on a polygon) are needed: too small or too thin to photograph (widen the polygon, the "
                         "region or the height band)")


def _check_bounds(spec: RegionTarget | PolygonTarget, P: np.ndarray, A: np.ndarray, scene: apf.Scene,
                  source: str) -> None:
    lo, hi = scene.bounds_min, scene.bounds_max
    out = np.any((P < lo - 1e-6) | (P > hi + 1e-6), axis=1)
    if out.any():
        raise InputError(source, "survey.target", _described(spec), f"{A[out].sum():.3g} m^2 of it (points such as "
                         f"{np.round(P[np.flatnonzero(out)[0]], 2).tolist()}) lies outside the scene's bounds "
                         f"{lo.tolist()} .. {hi.tolist()}: move or narrow the target, or enlarge the bounds")


def _check_seen(spec: RegionTarget | PolygonTarget, P: np.ndarray, N: np.ndarray, A: np.ndarray, scene: apf.Scene,
                source: str, coverage: float) -> None:
    """Refuse a target of which more than ``1 - coverage`` no photo can see (see :func:`build_target`); name the
    obstacle that hides most of it."""
    if not scene.obstacles:
        return
    front = P + SURFACE_OFFSET_M * N
    hidden = np.flatnonzero(scene.geometry.distance(front) <= 0)
    if not hidden.size:
        return
    share = float(A[hidden].sum() / A.sum())
    where = [float(A[hidden][type(o).distance([o], front[hidden]) <= 0].sum()) for o in scene.obstacles]
    i = int(np.argmax(where))
    what = (f"{share:.0%} of the target ({A[hidden].sum():.3g} m^2) lies inside obstacles[{i}] "
            f"({scene.obstacles[i].kind}) or right behind it: no photo can see it")
    if share > 1 - coverage + 1e-9:
        raise InputError(source, "survey.target", _described(spec), f"{what}, and coverage {coverage:g} is asked "
                         "for: move the target onto a face in the open (a box's outer face), or lower the coverage")
    log.warning("%s: survey.target: %s (it counts as uncovered)", source, what)


def _one_side(P: np.ndarray, N: np.ndarray, A: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                  np.ndarray, float]:
    """The samples facing the target's main horizontal direction (the principal axis of the area-weighted
    horizontal normals, on the side with more area, towards the start on a tie), and the area left out: the samples
    facing more than about 100 degrees away from it."""
    h = N[:, :2]
    _, vecs = np.linalg.eigh((A[:, None, None] * h[:, :, None] * h[:, None, :]).sum(axis=0))
    d = vecs[:, -1]
    side = h @ d
    ahead, behind = A[side > 0].sum(), A[side < 0].sum()
    if abs(ahead - behind) <= 0.05 * (ahead + behind):
        ahead = float((start[:2] - (A[:, None] * P).sum(axis=0)[:2] / A.sum()) @ d)
        behind = -ahead
    keep = side * (1.0 if ahead >= behind else -1.0) > -0.2
    return P[keep], N[keep], A[keep], float(A[~keep].sum())


def _surfaces(scene: apf.Scene) -> list[tuple[apf.obstacles.Obstacle, np.ndarray]]:
    """Each terrain or mesh obstacle with its triangles ``(F, 3, 3)``."""
    out = []
    for o in scene.obstacles:
        surface = getattr(o, "surface", None)
        if surface is not None:
            out.append((o, np.asarray(surface.vertices)[np.asarray(surface.faces)]))
    return out


def _region_samples(spec: RegionTarget, scene: apf.Scene, source: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    region = shapely.Polygon(spec.region)
    if not region.is_valid or region.area <= 0:
        raise InputError(source, "survey.target.region", [list(p) for p in spec.region],
                         "expected a simple polygon (corners in order, edges not crossing) of non-zero area")
    surfaces = _surfaces(scene)
    if not surfaces:
        raise InputError(source, "survey.target", _described(spec), "a region target photographs terrain or a mesh, "
                         "and the scene has neither: give target: {polygon: [[x, y, z], ...]} for a box face")
    x0, y0, x1, y1 = region.bounds
    (z0, z1), box = spec.z, np.array([[x0, y0, spec.z[0]], [x1, y1, spec.z[1]]])
    tris, normals = [], []
    for o, T in surfaces:
        T = T[np.all((T.max(axis=1) >= box[0]) & (T.min(axis=1) <= box[1]), axis=1)]    # near the region
        cr = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
        twice = np.linalg.norm(cr, axis=1)
        T, nrm = T[twice > 1e-12], cr[twice > 1e-12] / twice[twice > 1e-12, None]
        if type(o).ground:
            nrm *= np.where(nrm[:, 2] < 0, -1.0, 1.0)[:, None]          # a height field's outside is up
        elif len(T):
            c, step = T.mean(axis=1), 0.01 * np.sqrt(twice[twice > 1e-12])[:, None]
            outside = scene.geometry.distance(c + step * nrm) >= scene.geometry.distance(c - step * nrm)
            nrm *= np.where(outside, 1.0, -1.0)[:, None]
        steep = np.degrees(np.arccos(np.clip(nrm[:, 2], -1, 1))) >= spec.min_slope_deg
        tris.append(T[steep])
        normals.append(nrm[steep])
    T, nrm = np.concatenate(tris), np.concatenate(normals)
    P, N, A = _subdivided(T, nrm)
    inside = shapely.contains_xy(region, P[:, 0], P[:, 1]) & (P[:, 2] >= z0) & (P[:, 2] <= z1)
    kept_P, kept_N, kept_A = ([P[inside]], [N[inside]], [A[inside]]) if inside.any() else ([], [], [])
    if not kept_P:
        raise InputError(source, "survey.target", _described(spec), f"no surface steeper than "
                         f"{spec.min_slope_deg:g} degrees lies inside the region and the height band {list(spec.z)} m: "
                         "check them against the terrain (optplan scene draws it)")
    return np.concatenate(kept_P), np.concatenate(kept_N), np.concatenate(kept_A)


def _subdivided(T: np.ndarray, nrm: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample points of triangles ``(F, 3, 3)``: each triangle's centroid, or where it is more than 4 times the
    area a sample may stand for (the total over :data:`SAMPLES`; a coarse mesh's big faces), the centroids of its
    ``k^2`` sub-triangles (each side cut in ``k``); with their normals and areas."""
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    a_max = max(float(area.sum()) / SAMPLES, 1e-9)
    k = np.where(area > 4 * a_max, np.ceil(np.sqrt(area / a_max)), 1).astype(int)
    P, N, A = [T[k == 1].mean(axis=1)], [nrm[k == 1]], [area[k == 1]]
    for f in np.flatnonzero(k > 1):
        n = k[f]
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        up, down = (i + j) <= n - 1, (i + j) <= n - 2
        b = np.vstack([np.column_stack([i[up], j[up]]) + 1 / 3, np.column_stack([i[down], j[down]]) + 2 / 3]) / n
        P.append(T[f, 0] + b[:, :1] * (T[f, 1] - T[f, 0]) + b[:, 1:] * (T[f, 2] - T[f, 0]))
        N.append(np.tile(nrm[f], (len(b), 1)))
        A.append(np.full(len(b), area[f] / n**2))
    return np.concatenate(P), np.concatenate(N), np.concatenate(A)


def _polygon_samples(spec: PolygonTarget, scene: apf.Scene, source: str) -> tuple[np.ndarray, np.ndarray,
                                                                                    np.ndarray]:
    key = "survey.target.polygon"
    corners = np.array(spec.polygon, dtype=float)
    c = corners.mean(axis=0)
    _, sv, Vt = np.linalg.svd(corners - c)
    e1, e2, n = Vt
    off = float(np.abs((corners - c) @ n).max())
    if sv[1] < 1e-9 or off > _PLANAR_TOL:
        raise InputError(source, key, corners.tolist(), f"expected a planar polygon of non-zero area (a corner is "
                         f"{off:.3f} m off its plane, at most {_PLANAR_TOL} m accepted)")
    flat = shapely.Polygon((corners - c) @ np.column_stack([e1, e2]))
    if not flat.is_valid or flat.area <= 0:
        raise InputError(source, key, corners.tolist(), "expected a simple polygon (corners in order, edges not "
                         "crossing)")
    ahead, behind = (scene.geometry.distance(np.array([c + 0.05 * n, c - 0.05 * n])) if scene.obstacles
                     else (np.inf, np.inf))
    flip = ahead < 0 <= behind if (ahead < 0) != (behind < 0) else float((scene.start - c) @ n) < 0
    n = -n if flip else n
    h = float(np.clip(math.sqrt(flat.area / MAX_POINTS), 0.05, 1.0))
    x0, y0, x1, y1 = flat.bounds
    gx, gy = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h))
    gx, gy = gx.ravel(), gy.ravel()
    inside = shapely.contains_xy(flat, gx, gy)
    P = c + np.outer(gx[inside], e1) + np.outer(gy[inside], e2)
    return P, np.tile(n, (len(P), 1)), np.full(len(P), flat.area / max(int(inside.sum()), 1))
