"""The one judge of a path: does it keep the clearance, the ground and the bounds?

Problem: every stage (planners, smoother, minimum snap, setpoints, the flight check, the comparison cells) must
decide whether a polyline, or the polyline through a sampled trajectory, is safe to fly in a scene. They all ask
:func:`judge_path`, so there is one rule with one tolerance.

The rule, for a path in the scene's dimension (a 2-D scene's obstacles are extruded columns, its path flies at
``altitude``):

- **bounds**: every point within the flight bounds, ``scene.flight_bounds_min .. scene.bounds_max``;
- **ground**: in a 3-D scene without terrain the floor of the bounds is the ground and the flight bounds keep the
  vehicle ``scene.ground_clearance`` above it (``Scene.flight_bounds_min``: a start or goal lower than that lowers
  the rule to its own height, the take-off and the landing); the terrain is the ground where the scene has
  terrain, and every segment keeps ``max(clearance, ground_clearance)`` from it;
- **clearance**: every segment (not only its points) keeps ``scene.clearance`` from every obstacle, by the exact
  distances of ``apf/obstacles/``.

A path passes when each holds within :data:`TOLERANCE_M` (float noise of solvers that keep their bounds to a
tolerance), never by the field.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from apf.scene import Scene

__all__ = ["TOLERANCE_M", "Problem", "Verdict", "effective_clearance", "judge_path"]

TOLERANCE_M = 1e-6
"""How far (metres) a path may fall short of a clearance or a bound and still pass: float noise only."""


class Problem(StrEnum):
    """What a path that fails breaks first."""

    BOUNDS = "leaves the bounds"
    GROUND = "comes too close to the ground"
    CLEARANCE = "breaks the clearance"


@dataclass(frozen=True)
class Verdict:
    """The judge's answer on one path.

    Attributes
    ----------
    ok : bool
        True when the path keeps the bounds, the ground and the clearance.
    min_clearance_m : float
        Exact least distance of the path (segments included) to any obstacle, metres (``inf`` without obstacles;
        negative: inside one); the terrain's distance counts less ``ground_clearance - clearance`` where the ground
        asks for more (:func:`effective_clearance`).
    segment : int
        The segment (``path[i]`` to ``path[i + 1]``) of the least clearance, or of the first point out of bounds.
    problem : Problem or None
        What the path breaks (bounds first, then the ground, then the clearance); ``None`` when ``ok``.
    detail : str
        A sentence saying where and by how much (empty when ``ok``).
    """

    ok: bool
    min_clearance_m: float
    segment: int = 0
    problem: Problem | None = None
    detail: str = ""

    def __bool__(self) -> bool:
        return self.ok


def effective_clearance(scene: Scene, path: np.ndarray) -> tuple[float, int]:
    """The path's least clearance on the scale of ``scene.clearance``, and the segment where it is.

    The least distance to the obstacles, and to the terrain less ``ground_clearance - clearance`` where the ground
    asks for more than the clearance: the path keeps every obstacle and the terrain exactly when this is at least
    ``scene.clearance``. Bounds (and the floor) are not in it.
    """
    P = np.atleast_2d(np.asarray(path, dtype=float))
    geo = scene.geometry
    if not geo:
        return float("inf"), 0
    least, seg = geo.path_clearance(P, return_index=True)
    extra = scene.ground_clearance - scene.clearance
    ground = geo.ground
    if ground and extra > 0:
        g, gi = ground.path_clearance(P, return_index=True)
        if g - extra < least:
            least, seg = g - extra, gi
    return float(least), int(seg)


def judge_path(scene: Scene, path: np.ndarray, *, margin: float = 0.0) -> Verdict:
    """Judge a polyline ``(n, d)`` in ``scene`` (see the module docstring).

    Parameters
    ----------
    scene : Scene
    path : array, shape (n, d)
        Points in the scene's dimension; one point is judged as a point.
    margin : float, optional
        Metres added to the clearance and the ground's requirement (e.g. the chord error of a sampled curve).
    """
    P = np.atleast_2d(np.asarray(path, dtype=float))
    c = scene.clearance + margin
    least, seg = effective_clearance(scene, P)
    low, high = scene.flight_bounds_min, scene.bounds_max
    out = np.flatnonzero(np.any((P < low - TOLERANCE_M) | (P > high + TOLERANCE_M), axis=1))
    if out.size:
        i = int(out[0])
        below_floor = scene.dimension == 3 and P[i, 2] < low[2] - TOLERANCE_M and P[i, 2] >= scene.bounds_min[2]
        if below_floor:
            return Verdict(False, least, max(i - 1, 0), Problem.GROUND,
                           f"point {i} at z = {P[i, 2]:.3f} m flies lower than {low[2]:.3f} m, "
                           f"{scene.ground_clearance} m above the floor")
        return Verdict(False, least, max(i - 1, 0), Problem.BOUNDS,
                       f"point {i} {np.round(P[i], 3).tolist()} is outside the bounds {low.tolist()} .. "
                       f"{high.tolist()}")
    if least < c - TOLERANCE_M:
        inside = "enters an obstacle" if least < 0 else f"comes {least:.3f} m from an obstacle"
        if scene.geometry.ground and scene.geometry.ground.path_clearance(P[seg:seg + 2]) <= least + 1e-12 + max(
                scene.ground_clearance - scene.clearance, 0.0):
            need = max(scene.ground_clearance, scene.clearance) + margin
            return Verdict(False, least, seg, Problem.GROUND, f"segment {seg} comes too close to the terrain "
                                                              f"({need} m required)")
        return Verdict(False, least, seg, Problem.CLEARANCE, f"segment {seg} {inside}, {c} m required")
    return Verdict(True, least, seg)
