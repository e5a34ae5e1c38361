"""What a sparse model says of the photos: aligned to ENU, measured against the true surface and the target.

Problem
-------
Judge a reconstruction as the geologist's model would be judged: is every image in it, how far are its points from
the rock, how much of the target does it cover densely enough, where are the holes, and does it bend (doming)?

Method
------
- **Alignment**: the similarity (scale, rotation, translation) that takes the model's cameras (centres, and points
  ahead along their axes) onto the planned ones in the least-squares sense (Umeyama 1991), as a survey
  georeferenced by its cameras' GNSS positions and attitudes is; the camera residuals are what remains at each
  centre. A model whose residuals exceed :data:`MAX_RESIDUAL_PX` rendered pixels at the GSD's depth, or whose
  refined focal length is off the camera's by more than :data:`MAX_FOCAL_ERROR`, is not the scene (a degenerate
  reconstruction: a single strip of photos leaves the focal length free).
- **Distance to the surface**: the exact signed distance of every aligned point to the scene
  (``apf.ObstacleSet.distance``: the judge's, for terrain, meshes, boxes and cylinders; the floor of a scene without
  terrain by its height), for the points within :data:`RADIUS_M` of a target sample.
- **Completeness**: a target sample's density is the number of those points within :data:`RADIUS_M` of it over the
  disc's area; the completeness at a density is the target's area where it is reached (:data:`DENSITIES`).
- **Holes**: the target samples below :data:`HOLE_DENSITY`, joined into places where they neighbour one another,
  largest first.
- **Doming**: the least-squares quadratic in the face coordinates ``(s, t)`` of the signed distances; the spread
  of its quadratic terms over the target (largest less smallest) is the model's bend, its RMS about the mean the
  systematic error that ground control would have to remove.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import apf
from optplan.photogrammetry.places import place
from optplan.photogrammetry.spec import REHEARSAL_DENSITIES
from optplan.photogrammetry.target import Target

__all__ = ["Similarity", "align", "surface_distance", "Completeness", "completeness", "Hole", "holes", "Doming",
           "doming", "MAX_RESIDUAL_PX", "MAX_FOCAL_ERROR", "RADIUS_M", "DENSITIES", "HOLE_DENSITY"]

MAX_RESIDUAL_PX = 10.0
"""Largest median camera residual of a model that is the scene, in rendered pixels at the GSD's depth."""
MAX_FOCAL_ERROR = 0.1
"""Largest relative error of the refined focal length of a model that is the scene."""
RADIUS_M = 1.0
"""Radius of the disc about a target sample in which points are counted, m."""
DENSITIES = REHEARSAL_DENSITIES
"""Point densities at which the completeness is reported, points/m^2."""
HOLE_DENSITY = 3.0
"""Density below which a target sample is in a hole, points/m^2 (fewer than ten points in its disc)."""


class AlignmentError(ValueError):
    """The model's cameras do not fix a similarity (fewer than two)."""


@dataclass(frozen=True)
class Similarity:
    """``x -> scale * R @ x + t``."""

    scale: float
    R: np.ndarray
    t: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.scale * np.atleast_2d(x) @ self.R.T + self.t, dtype=float)


def align(model: np.ndarray, world: np.ndarray, model_axes: np.ndarray, world_axes: np.ndarray,
          depth_m: float) -> Similarity:
    """The similarity taking the camera centres ``model`` ``(k, 3)`` onto ``world`` ``(k, 3)``, and the points
    ``depth_m`` ahead of them along their optical axes (``model_axes``, ``world_axes``, unit) onto each other, in
    least squares (Umeyama): the cameras' positions and attitudes, as GNSS and the gimbal's IMU give them; the axes
    fix the roll about a single strip of cameras, which the centres alone leave free.

    Raises
    ------
    AlignmentError
        Fewer than two cameras.
    """
    if len(model) < 2:
        raise AlignmentError(f"{len(model)} camera registered: at least two are needed to place the model")
    spread = float(np.sqrt(((model - model.mean(axis=0)) ** 2).sum() / len(model)))
    scale = float(np.sqrt(((world - world.mean(axis=0)) ** 2).sum() / len(world))) / max(spread, 1e-300)
    return _umeyama(np.vstack([model, model + depth_m / scale * model_axes]),
                    np.vstack([world, world + depth_m * world_axes]))


def _umeyama(model: np.ndarray, world: np.ndarray) -> Similarity:
    mu_m, mu_w = model.mean(axis=0), world.mean(axis=0)
    A, B = model - mu_m, world - mu_w
    U, S, Vt = np.linalg.svd(B.T @ A / len(A))
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1.0
    R = U @ D @ Vt
    scale = float(np.trace(np.diag(S) @ D) / (A ** 2).sum(axis=1).mean())
    return Similarity(scale, R, mu_w - scale * R @ mu_m)


def surface_distance(scene: apf.Scene, points: np.ndarray) -> np.ndarray:
    """The exact signed distance of ``points`` ``(m, 3)`` to the scene's surface, m (see the module docstring)."""
    d = scene.geometry.distance(points) if scene.obstacles else np.full(len(points), np.inf)
    if not scene.geometry.ground:
        d = np.minimum(d, points[:, 2] - scene.bounds_min[2])
    return np.asarray(d, dtype=float)


def near_target(target: Target, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each target sample the number of ``points`` within :data:`RADIUS_M`, and which points lie within it of
    some sample."""
    from scipy.spatial import cKDTree

    if not len(points):
        return np.zeros(len(target.points), dtype=int), np.zeros(0, dtype=bool)
    tree = cKDTree(points)
    counts = np.array([len(c) for c in tree.query_ball_point(target.points, RADIUS_M)], dtype=int)
    d, _ = cKDTree(target.points).query(points, distance_upper_bound=RADIUS_M)
    return counts, np.isfinite(d)


@dataclass(frozen=True)
class Completeness:
    density: np.ndarray
    """``(N,)`` points/m^2 about each target sample."""
    fractions: dict[float, float]
    """Share of the target's area at each of :data:`DENSITIES` or more."""

    def at(self, density: float) -> float:
        return self.fractions[density]


def completeness(target: Target, counts: np.ndarray) -> Completeness:
    density = counts / (math.pi * RADIUS_M ** 2)
    area = target.areas.sum()
    return Completeness(density, {d: float(target.areas[density >= d].sum() / area) for d in DENSITIES})


@dataclass(frozen=True)
class Hole:
    area_m2: float
    centre: np.ndarray
    size_m: float
    """Largest extent of the hole's samples, m."""

    def summary(self, scene: apf.Scene) -> dict[str, Any]:
        return {"area_m2": self.area_m2, "size_m": self.size_m, "at": place(scene, self.centre)}


def holes(target: Target, density: np.ndarray, most: int = 5) -> list[Hole]:
    """The places below :data:`HOLE_DENSITY`, largest first (at most ``most``)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    low = np.flatnonzero(density < HOLE_DENSITY)
    if not len(low):
        return []
    P = target.points
    spacing = float(np.median(cKDTree(P).query(P, k=2)[0][:, 1]))
    pairs = cKDTree(P[low]).query_pairs(1.6 * spacing, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(low), len(low)))
    n, label = connected_components(graph, directed=False)
    out = []
    for k in range(n):
        idx = low[label == k]
        a = target.areas[idx]
        c = (P[idx] * a[:, None]).sum(axis=0) / a.sum()
        size = float(np.ptp(target.face_coords(P[idx]), axis=0).max()) if len(idx) > 1 else math.sqrt(a.sum())
        out.append(Hole(float(a.sum()), c, size))
    return sorted(out, key=lambda h: -h.area_m2)[:most]


@dataclass(frozen=True)
class Doming:
    spread_m: float
    """Largest less smallest value of the fitted quadratic over the target's points, m."""
    bend_m: float
    """The same of its quadratic terms alone (the bend, without the offset and tilt), m."""
    rms_m: float
    """RMS of the fitted quadratic about its mean over the target, m."""
    bias_m: float
    """Its mean: the model's offset from the rock, m."""


def doming(target: Target, points: np.ndarray, signed: np.ndarray) -> Doming:
    """The quadratic trend of the signed distances ``signed`` of ``points`` over the face (module docstring)."""
    if len(points) < 12:
        return Doming(math.nan, math.nan, math.nan, math.nan)
    st = target.face_coords(points)
    scale = max(float(np.abs(target.face_coords(target.points)).max()), 1e-9)

    def basis(q: np.ndarray) -> np.ndarray:
        s, t = q[:, 0] / scale, q[:, 1] / scale
        return np.column_stack([np.ones_like(s), s, t, s * s, s * t, t * t])

    coef, *_ = np.linalg.lstsq(basis(st), signed, rcond=None)
    B = basis(target.face_coords(target.points))
    fit, bend = B @ coef, B[:, 3:] @ coef[3:]
    w = target.areas / target.areas.sum()
    mean = float(w @ fit)
    return Doming(float(np.ptp(fit)), float(np.ptp(bend)), float(math.sqrt(w @ (fit - mean) ** 2)), mean)
