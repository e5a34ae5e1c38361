"""The vertical take-off and landing legs of a scene's start and goal: a start on the ground is a take-off.

Problem: a geologist puts the drone on the beach, on a ledge or on a box and takes off from there; the start is
then on the ground (or closer to it than the clearances), which no point of a path may be. The start's leg is the
vertical segment from the start up to the lowest point above it that keeps every rule of the flight band (the
*take-off point*): at least the flight band's floor (``floor + ground_clearance`` in a scene without terrain), the
clearance from every obstacle and ``max(clearance, ground_clearance)`` from the terrain. The goal's leg is the
landing, the same way. The judge (``apf/judge.py``) lets a path below the band, and closer than the clearance to
the obstacles the leg rises from, only inside the leg's column (within :data:`~apf.judge.CLIMB_RADIUS_M` of its
x-y, between its two ends); even there nothing may be entered.

What the leg rises from is found by exact distance alone, for every obstacle type: an obstacle closer than its
requirement is *beneath* the endpoint when its distance grows as the endpoint is raised by :data:`PROBE_M`. An
endpoint is refused (:class:`~apf.errors.SceneError`, with the distance and what is in the way) when it lies inside
an obstacle, when an obstacle closer than the clearance is not beneath it (beside it: a wall), when no point above
it up to ``bounds.max`` keeps the rules (no room to climb), when the leg comes closer than the clearance to an
obstacle it does not rise from (an overhang, a box above), or when it comes closer to one it rises from after
first moving away from it (the underside of the same rock).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from apf.errors import SceneError
from apf.obstacles import Obstacle, ObstacleSet

__all__ = ["Leg", "PROBE_M", "endpoint_leg"]

PROBE_M = 0.01
"""How far (m) an endpoint is raised to tell whether an obstacle is beneath it (its distance grows)."""
STEP_M = 0.05
"""Spacing (m) of the heights at which the take-off point is looked for, then found by bisection to 0.1 mm."""
TOL_M = 1e-6
"""Round-off allowed on distances (the judge's tolerance)."""
MARGIN = 0.1
"""A leg that rises from an obstacle ends this fraction of the clearance higher than the lowest point that keeps the
band's rules (at least 5 cm): room for the trajectory that turns away from the leg there, which would otherwise
start on the boundary of the clearance it must keep (a leg from the floor alone ends at the band, as ever)."""
ON_GROUND_M = 0.1
"""An endpoint up to this far (m) inside what it rises from stands on it: a DEM's height is known to centimetres at
best, and a height written rounded lies a little inside the ground; deeper is inside it, and refused."""


class Scene(Protocol):
    """What a leg is derived from: a :class:`apf.Scene` whose obstacles, bounds and flight band are set."""

    @property
    def source(self) -> str: ...

    @property
    def dimension(self) -> int: ...

    @property
    def obstacles(self) -> tuple[Obstacle, ...]: ...

    @property
    def geometry(self) -> ObstacleSet: ...

    @property
    def bounds_max(self) -> np.ndarray: ...

    @property
    def flight_bounds_min(self) -> np.ndarray: ...

    @property
    def clearance(self) -> float: ...

    @property
    def ground_clearance(self) -> float | None: ...


@dataclass(frozen=True)
class Leg:
    """The vertical leg of an endpoint: from ``base`` (the endpoint) up to ``top`` (where the path joins the band).

    Attributes
    ----------
    base, top : numpy.ndarray
        The endpoint and its take-off (landing) point, ENU metres; equal when the endpoint is not low.
    ground : tuple of int
        Indices of the obstacles the leg rises from (the terrain under it, the box it stands on): inside the leg's
        column a path may come closer than the clearance to these, not enter them deeper than ``depth``.
    depth : float
        How far (m) the endpoint lies inside what it rises from (at most :data:`ON_GROUND_M`; 0 on or above it).
    clear_of : ObstacleSet or None
        The scene's other obstacles, which keep the clearance inside the column too (``None``: no ``ground``).
    """

    base: np.ndarray
    top: np.ndarray
    ground: tuple[int, ...] = ()
    depth: float = 0.0
    clear_of: ObstacleSet | None = field(default=None, repr=False, compare=False)

    @property
    def low(self) -> bool:
        """Whether there is a leg to fly (the endpoint lies lower than its take-off point)."""
        return bool(self.top[-1] > self.base[-1] + TOL_M)


def endpoint_leg(scene: Scene, key: str, p: np.ndarray) -> Leg:
    """The leg of the endpoint ``p`` (``key``: ``"start"`` or ``"goal"``) of a scene whose obstacles, bounds and
    flight band are set (see the module docstring).

    Raises
    ------
    SceneError
        For an endpoint inside an obstacle, beside one closer than the clearance, without room to climb, or whose
        leg comes too close to what it does not rise from.
    """
    if scene.dimension == 2 or not scene.obstacles and p[2] >= scene.flight_bounds_min[2] - TOL_M:
        _refuse_close(scene, key, p, ())
        return Leg(p, p)
    near, dist, need = _near(scene, p)
    close = [(i, d) for i, d, r in zip(near, dist, need, strict=True) if d < r - TOL_M]
    if p[2] >= scene.flight_bounds_min[2] - TOL_M and not close:
        return Leg(p, p)
    above = p + np.array([0.0, 0.0, PROBE_M])
    beneath = tuple(i for i, d in close if d >= -ON_GROUND_M and _distance(scene, i, above) > d + 0.1 * PROBE_M)
    _refuse_close(scene, key, p, beneath)
    others = ObstacleSet([o for i, o in enumerate(scene.obstacles) if i not in beneath], scene.dimension)
    top = _top(scene, key, p, others)
    if beneath:
        top[2] = min(top[2] + max(MARGIN * scene.clearance, 0.05), float(scene.bounds_max[2]))
    _check_leg(scene, key, p, top, beneath, others)
    depth = max([0.0] + [-d for i, d in close if i in beneath])
    return Leg(p, top, beneath, depth, others if beneath else None)


def _near(scene: Scene, p: np.ndarray) -> tuple[list[int], list[float], list[float]]:
    """The obstacles whose bounding box lies within their requirement of ``p``: indices, exact distances and
    requirements (the clearance; ``max(clearance, ground_clearance)`` for the terrain)."""
    geo, c = scene.geometry, scene.clearance
    gc = max(c, float(scene.ground_clearance or 0.0))
    gap = np.linalg.norm(np.maximum(np.maximum(geo.lo - p, p - geo.hi), 0.0), axis=1)
    near = [int(i) for i in np.flatnonzero(gap < gc + TOL_M)]
    need = [gc if type(scene.obstacles[i]).ground else c for i in near]
    return near, [_distance(scene, i, p) for i in near], need


def _distance(scene: Scene, i: int, p: np.ndarray) -> float:
    o = scene.obstacles[i]
    return float(type(o).distance((o,), p[None])[0])


def _refuse_close(scene: Scene, key: str, p: np.ndarray, beneath: tuple[int, ...]) -> None:
    """Refuse an endpoint inside an obstacle, or closer than the clearance to one it does not rise from."""
    if not scene.obstacles:
        return
    others = [i for i in range(len(scene.obstacles)) if i not in beneath]
    if not others:
        return
    geo = scene.geometry if not beneath else ObstacleSet([scene.obstacles[i] for i in others], scene.dimension)
    dist, k = geo.nearest(p)
    i = others[k]
    kind = scene.obstacles[i].kind
    if dist < 0:
        raise SceneError(scene.source, key, p.tolist(), f"is inside obstacles[{i}] ({kind}), {-dist:.3g} m from its "
                         f"surface (closer than the clearance {scene.clearance} m): move it out")
    if dist < scene.clearance:
        raise SceneError(scene.source, key, p.tolist(), f"is {dist:.3f} m from obstacles[{i}] ({kind}), closer than "
                         f"the clearance {scene.clearance} m beside it (not under it: a take-off rises from what is "
                         "beneath): move it or lower the clearance")


def _keeps(scene: Scene, points: np.ndarray) -> np.ndarray:
    """Whether each point keeps the band's rules: the band's floor, the clearance, the terrain's requirement."""
    geo, c = scene.geometry, scene.clearance
    ok = points[:, 2] >= scene.flight_bounds_min[2] - TOL_M
    if geo:         # the clearance from every obstacle; the terrain's larger requirement below
        ok &= geo.distance(points) >= c - TOL_M
    if geo.ground:
        ok &= geo.ground.distance(points) >= max(c, float(scene.ground_clearance or 0.0)) - TOL_M
    return np.asarray(ok, dtype=bool)


def _top(scene: Scene, key: str, p: np.ndarray, others: ObstacleSet) -> np.ndarray:
    """The lowest point above ``p`` that keeps the band's rules (found on a grid, then by bisection); refused where
    the climb comes closer than the clearance to an obstacle it does not rise from (``others``) before it."""
    z_max, z0 = float(scene.bounds_max[2]), max(float(p[2]), float(scene.flight_bounds_min[2]))
    zs = np.append(np.arange(z0, z_max, STEP_M), z_max)
    column = np.column_stack([np.full(len(zs), p[0]), np.full(len(zs), p[1]), zs])
    ok = _keeps(scene, column)
    blocked = others.distance(column) < scene.clearance - TOL_M if others else np.zeros(len(zs), dtype=bool)
    k = int(np.argmax(ok)) if ok.any() else len(zs)
    if blocked[:k + 1].any():
        _refuse_blocked(scene, key, p, column[int(np.argmax(blocked))], others)
    if k == len(zs):
        verb = "take off" if key == "start" else "land"
        raise SceneError(scene.source, key, p.tolist(), f"is on the ground or closer to it than the clearances, and "
                         f"no point above it up to bounds.max z = {z_max:g} m keeps the clearance {scene.clearance} m "
                         f"and the ground clearance {scene.ground_clearance} m: no room to {verb} there; move it")
    if k == 0:                  # the band's floor itself (or the endpoint's height) keeps the rules
        return np.array([p[0], p[1], z0])
    lo, hi = float(zs[k - 1]), float(zs[k])
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _keeps(scene, np.array([[p[0], p[1], mid]]))[0] else (mid, hi)
    return np.array([p[0], p[1], hi])


def _refuse_blocked(scene: Scene, key: str, p: np.ndarray, q: np.ndarray, others: ObstacleSet) -> None:
    """Refuse a climb from ``p`` that comes closer than the clearance to an obstacle it does not rise from by the
    time it reaches ``q``; the message names the obstacle and the least distance on the way."""
    verb = "climb out of" if key == "start" else "descent into"
    d = others.segment_distance(p[None], q[None])
    k = int(np.argmin([float(type(o).segment_distance((o,), p[None], q[None])[0]) for o in others.obstacles]))
    i = next(j for j, o in enumerate(scene.obstacles) if o is others.obstacles[k])
    why = (f"lies below the flight band (z >= {scene.flight_bounds_min[2]:g} m, {scene.ground_clearance:g} m above "
           "the floor)" if p[2] < scene.flight_bounds_min[2] - TOL_M else
           "is on the ground or closer to it than the clearances")
    raise SceneError(scene.source, key, p.tolist(),
                     f"{why} and the vertical {verb} it comes {max(float(d[0]), 0.0):.3f} m from obstacles[{i}] "
                     f"({scene.obstacles[i].kind}), closer than the clearance {scene.clearance} m: move it clear of "
                     "what is above it")


def _check_leg(scene: Scene, key: str, p: np.ndarray, top: np.ndarray, beneath: tuple[int, ...],
               others: ObstacleSet) -> None:
    """Refuse a leg that comes closer than the clearance to what it does not rise from, or back towards what it
    rises from (an overhang of the same rock)."""
    verb = "climb out of" if key == "start" else "descent into"
    if others and not others.segments_keep(p[None], top[None], scene.clearance)[0]:
        _refuse_blocked(scene, key, p, top, others)
    zs = np.append(np.arange(float(p[2]), float(top[2]), PROBE_M), top[2])
    column = np.column_stack([np.full(len(zs), p[0]), np.full(len(zs), p[1]), zs])
    for i in beneath:
        o = scene.obstacles[i]
        d = type(o).distance((o,), column)
        back = np.flatnonzero(np.diff(d) < -TOL_M)
        if back.size:
            z = float(zs[back[0] + 1])
            raise SceneError(scene.source, key, p.tolist(),
                             f"takes a vertical {verb} it that comes back towards obstacles[{i}] ({o.kind}) at "
                             f"z = {z:.2f} m (an overhang above it, {float(d[back[0] + 1]):.3f} m away): move it "
                             "where the climb is clear")
