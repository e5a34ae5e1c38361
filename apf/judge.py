"""The one judge of a path: does it keep the clearance, the ground and the bounds?

Problem: every stage (planners, smoother, minimum snap, setpoints, the flight check, the comparison cells) must
decide whether a polyline, or the polyline through a sampled trajectory, is safe to fly in a scene. They all ask
:func:`judge_path`, so there is one rule with one tolerance.

The rule, for a path in the scene's dimension (a 2-D scene's obstacles are extruded columns, its path flies at
``altitude``):

- **bounds**: every point within the bounds, ``scene.bounds_min .. scene.bounds_max``;
- **ground**: in a 3-D scene without terrain the floor of the bounds is the ground, and every point and every part
  of a segment keeps ``scene.ground_clearance`` above it: z at least ``scene.flight_bounds_min[2]`` (the flight
  band), except inside the **climb column** of a low start and the **descent column** of a low goal
  (``Scene.low_start``, ``Scene.low_goal``: the take-off and the landing), the points within
  :data:`CLIMB_RADIUS_M` of the start's (goal's) x-y, from its height up to the band. z is linear along a segment
  and a column is convex, so the part of a segment below the band is one interval of the segment's parameter, and
  it lies in a column exactly when both its ends do. Where the scene has terrain, the terrain is the ground and
  every segment keeps ``max(clearance, ground_clearance)`` from it;
- **clearance**: every segment (not only its points) keeps ``scene.clearance`` from every obstacle, by the exact
  distances of ``apf/obstacles/``; inside the column of a take-off or landing leg that rises from an obstacle (a
  start on the terrain, a mesh or a box top: ``apf/takeoff.py``) the path may come closer than that to what the leg
  rises from, never into it (deeper than the endpoint itself stands), and keeps the clearance from everything else.

A path passes when each holds within :data:`TOLERANCE_M` (float noise of solvers that keep their bounds to a
tolerance), never by the field. What is not a path is refused with :class:`~apf.errors.ArgumentError` (never
judged): anything but a scene and an ``(n >= 1, d)`` array of finite numbers (a single point ``(d,)`` is one point),
strings, ``None``, ragged lists, NaN or infinity, a margin that is not a finite number >= 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from apf._types import BoolArray
from apf.errors import ArgumentError, short_repr
from apf.obstacles import ObstacleSet
from apf.scene import Scene
from apf.takeoff import Leg

__all__ = ["CLIMB_RADIUS_M", "TOLERANCE_M", "Problem", "Verdict", "as_path", "bounds_problem", "effective_clearance",
           "judge_path", "segments_pass"]

TOLERANCE_M = 1e-6
"""How far (metres) a path may fall short of a clearance or a bound and still pass: float noise only."""
CLIMB_RADIUS_M = 0.5
"""Radius (metres) of the climb column of a low start and the descent column of a low goal: below the flight band
a path may move this far horizontally from the start's (goal's) x-y, room for a minimum-snap trajectory that
leaves the vertical take-off leg at speed (``optplan.minsnap`` keeps that leg inside a polygon within this
radius)."""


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


def as_path(scene: Scene, path: object, who: str = "judge_path") -> np.ndarray:
    """``path`` as a float ``(n, d)`` array in ``scene``'s dimension (a single ``(d,)`` point as ``(1, d)``), or an
    :class:`~apf.errors.ArgumentError` naming ``who`` and what is wrong."""
    if not isinstance(scene, Scene):
        raise ArgumentError(f"{who}: scene must be an apf.Scene (apf.load_scene), got {type(scene).__name__}")
    d = scene.dimension
    try:
        raw = np.asarray(path)
    except (TypeError, ValueError) as e:          # ragged nesting
        raise ArgumentError(f"{who}: path must be an (n, {d}) array of numbers, got {short_repr(path)} ({e})") from None
    if raw.dtype.kind not in "iuf":
        raise ArgumentError(f"{who}: path must be an (n, {d}) array of numbers (metres), got {short_repr(path)} "
                            f"(numpy dtype {raw.dtype})")
    P = raw.astype(float)[None] if raw.shape == (d,) else raw.astype(float)
    if P.ndim != 2 or P.shape[1] != d or len(P) == 0:
        raise ArgumentError(f"{who}: path must have shape (n >= 1, {d}) in this {d}-D scene, got shape {raw.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(P), axis=1))
    if bad.size:
        raise ArgumentError(f"{who}: path point {int(bad[0])} is {P[bad[0]].tolist()}: every coordinate must be "
                            "finite")
    return P


def effective_clearance(scene: Scene, path: np.ndarray) -> tuple[float, int]:
    """The path's least clearance on the scale of ``scene.clearance``, and the segment where it is.

    The least distance to the obstacles, and to the terrain less ``ground_clearance - clearance`` where the ground
    asks for more than the clearance: the path keeps every obstacle and the terrain exactly when this is at least
    ``scene.clearance``. Inside the column of a take-off or landing leg (:mod:`apf.takeoff`) the obstacles the leg
    rises from count only when the path enters them (their distance where negative). Bounds (and the floor) are not
    in it. A bad path raises :class:`~apf.errors.ArgumentError` (:func:`as_path`).
    """
    P = as_path(scene, path, "effective_clearance")
    if not scene.geometry:
        return float("inf"), 0
    legs = [leg for leg in (scene.takeoff_leg, scene.landing_leg) if leg.low and leg.ground]
    if not legs:
        return _plain_clearance(scene, P)
    return _clearance_with_columns(scene, P, legs)


def _plain_clearance(scene: Scene, P: np.ndarray) -> tuple[float, int]:
    """:func:`effective_clearance` of a path that enters no take-off column."""
    geo = scene.geometry
    least, seg = geo.path_clearance(P, return_index=True)
    extra = float(scene.ground_clearance or 0.0) - scene.clearance
    ground = geo.ground
    if ground and extra > 0:
        g, gi = ground.path_clearance(P, return_index=True)
        if g - extra < least:
            least, seg = g - extra, gi
    return float(least), int(seg)


def _pieces_clearance(scene: Scene, geo: ObstacleSet | None, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The least clearance of each segment ``a_i b_i`` against ``geo`` (the terrain's extra requirement counted)."""
    if geo is None or not geo or not len(a):
        return np.full(len(a), np.inf)
    least: np.ndarray = geo.segment_distance(a, b)
    extra = float(scene.ground_clearance or 0.0) - scene.clearance
    if geo.ground and extra > 0:
        least = np.minimum(least, geo.ground.segment_distance(a, b) - extra)
    return least


def _clearance_with_columns(scene: Scene, P: np.ndarray, legs: list[Leg]) -> tuple[float, int]:
    """:func:`effective_clearance` of a path whose segments may enter the columns of ``legs``: the segments that
    do not are judged as one polyline per run, the others cut into pieces, all the pieces of a kind at once (outside
    a column against every obstacle, inside it against the others and by the entry into what the leg rises
    from)."""
    a, b = (P, P) if len(P) == 1 else (P[:-1], P[1:])
    spans = [_column_span(a, b, leg) for leg in legs]
    touched = np.zeros(len(a), dtype=bool)
    for t0, t1 in spans:
        touched |= t0 <= t1
    least, seg = float("inf"), 0
    for first, last in _runs(~touched):
        value, k = _plain_clearance(scene, P[first:last + 2] if len(P) > 1 else P)
        if value < least:
            least, seg = value, first + k
    owner, q0, q1, where = [], [], [], []
    for k in np.flatnonzero(touched).tolist():
        cuts = sorted({0.0, 1.0, *(float(np.clip(t[k], 0.0, 1.0)) for span in spans for t in span)})
        for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
            mid = 0.5 * (lo + hi)
            inside = [j for j, (t0, t1) in enumerate(spans) if t0[k] <= mid <= t1[k]]
            owner.append(k)
            q0.append(a[k] + lo * (b[k] - a[k]))
            q1.append(a[k] + hi * (b[k] - a[k]))
            where.append(inside[0] if inside else -1)
    if owner:
        Q0, Q1, W = np.array(q0), np.array(q1), np.array(where)
        vals = np.full(len(W), np.inf)
        for j in np.unique(W).tolist():
            m = W == j
            if j < 0:
                vals[m] = _pieces_clearance(scene, scene.geometry, Q0[m], Q1[m])
                continue
            leg = legs[j]
            vals[m] = _pieces_clearance(scene, leg.clear_of, Q0[m], Q1[m])
            for i in leg.ground:        # what the leg rises from: only entering it (deeper than its base) counts
                o = scene.obstacles[i]
                entered = type(o).segment_distance((o,), Q0[m], Q1[m])
                vals[m] = np.minimum(vals[m], np.where(entered < -(leg.depth + TOLERANCE_M), entered, np.inf))
        k = int(np.argmin(vals))
        if vals[k] < least:
            least, seg = float(vals[k]), owner[k]
    return least, seg


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The first and last index of each run of true values of ``mask``."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    return [(int(s), int(e)) for s, e in zip(starts, ends, strict=True)]


def _column_span(a: np.ndarray, b: np.ndarray, leg: Leg) -> tuple[np.ndarray, np.ndarray]:
    """For each segment ``a_i b_i``, the interval ``[t0, t1]`` of its parameter inside the leg's column (within
    :data:`CLIMB_RADIUS_M` of its x-y, between its ends' heights); ``t0 > t1`` where it does not enter it. The
    column is convex, so that part is one interval."""
    n, r = len(a), CLIMB_RADIUS_M + TOLERANCE_M
    t0, t1 = np.zeros(n), np.ones(n)
    d = b - a
    e = a[:, :2] - leg.base[:2]
    A = np.einsum("ij,ij->i", d[:, :2], d[:, :2])
    B = 2.0 * np.einsum("ij,ij->i", e, d[:, :2])
    C = np.einsum("ij,ij->i", e, e) - r * r
    flat = A < 1e-18
    disc = B * B - 4.0 * A * C
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        h0, h1 = (-B - root) / (2.0 * A), (-B + root) / (2.0 * A)
    t0 = np.where(flat, np.where(C <= 0, 0.0, 2.0), np.maximum(t0, h0))
    t1 = np.where(flat, np.where(C <= 0, 1.0, -1.0), np.minimum(t1, h1))
    t1 = np.where(~flat & (disc < 0), -1.0, t1)
    lo, hi = float(leg.base[2]) - TOLERANCE_M, float(leg.top[2]) + TOLERANCE_M
    level = np.abs(d[:, 2]) < 1e-15
    with np.errstate(divide="ignore", invalid="ignore"):
        z0, z1 = (lo - a[:, 2]) / d[:, 2], (hi - a[:, 2]) / d[:, 2]
    zl, zh = np.minimum(z0, z1), np.maximum(z0, z1)
    within = (a[:, 2] >= lo) & (a[:, 2] <= hi)
    t0 = np.where(level, np.where(within, t0, 2.0), np.maximum(t0, zl))
    t1 = np.where(level, np.where(within, t1, -1.0), np.minimum(t1, zh))
    return t0, t1


def bounds_problem(scene: Scene, path: np.ndarray) -> tuple[int, Problem, str] | None:
    """Where a polyline ``(n, d)`` breaks the bounds or the ground rule (the module docstring), or ``None``.

    Returns
    -------
    (index, problem, detail) or None
        The first point out of the bounds (:attr:`Problem.BOUNDS`), else the first segment (``path[index]`` to
        ``path[index + 1]``; a single point: 0) whose part below the flight band lies outside the columns of the
        low start and the low goal (:attr:`Problem.GROUND`), and a sentence saying where and by how much.

    Raises
    ------
    ArgumentError
        If ``path`` is not a path of the scene (:func:`as_path`).
    """
    P = as_path(scene, path, "bounds_problem")
    low, high = scene.bounds_min, scene.bounds_max
    out = np.flatnonzero(np.any((P < low - TOLERANCE_M) | (P > high + TOLERANCE_M), axis=1))
    if out.size:
        i = int(out[0])
        return i, Problem.BOUNDS, (f"point {i} {np.round(P[i], 3).tolist()} is outside the bounds {low.tolist()} .. "
                                   f"{high.tolist()}")
    band = float(scene.flight_bounds_min[2]) if scene.dimension == 3 else -np.inf
    if not np.any(P[:, 2:3] < band - TOLERANCE_M):
        return None
    a, b = (P, P) if len(P) == 1 else (P[:-1], P[1:])
    za, zb, lim = a[:, 2], b[:, 2], band - TOLERANCE_M
    below = np.minimum(za, zb) < lim
    dz = zb - za
    tc = np.clip((lim - za) / np.where(dz != 0, dz, 1.0), 0.0, 1.0)     # where z = lim (a level segment: unused)
    t0 = np.where(za < lim, 0.0, tc)[:, None]
    t1 = np.where(zb < lim, 1.0, tc)[:, None]
    q0, q1 = a + t0 * (b - a), a + t1 * (b - a)         # the ends of the part below the band
    columns = [(name, p) for name, p, is_low in (("climb column of the start", scene.start, scene.low_start),
                                                 ("descent column of the goal", scene.goal, scene.low_goal)) if is_low]
    inside = np.zeros(len(a), dtype=bool)
    for _, c in columns:
        inside |= _in_column(q0, c) & _in_column(q1, c)
    bad = np.flatnonzero(below & ~inside)
    if not bad.size:
        return None
    i = int(bad[0])
    zmin = min(za[i], zb[i])
    what = f"point {i}" if len(P) == 1 else f"segment {i}"
    detail = (f"{what} flies down to z = {zmin:.3f} m, {band - zmin:.3f} m lower than {band:.3f} m "
              f"({scene.ground_clearance} m above the floor)")
    if columns:
        name, c = min(columns, key=lambda nc: _column_excess(q0[i], q1[i], nc[1]))
        h = max(np.linalg.norm(q0[i, :2] - c[:2]), np.linalg.norm(q1[i, :2] - c[:2]))
        detail += (f", outside the {name} (within {CLIMB_RADIUS_M} m of x-y {np.round(c[:2], 3).tolist()}, from "
                   f"z = {c[2]:.3f} m up): {h:.3f} m from that x-y")
    return i, Problem.GROUND, detail


def _in_column(q: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Whether each point ``q`` (m, 3) lies in the column of the low endpoint ``c`` (below the band is implied)."""
    inside: BoolArray = ((np.linalg.norm(q[:, :2] - c[:2], axis=1) <= CLIMB_RADIUS_M + TOLERANCE_M)
                         & (q[:, 2] >= c[2] - TOLERANCE_M))
    return inside


def _column_excess(q0: np.ndarray, q1: np.ndarray, c: np.ndarray) -> float:
    """How far (m) the worse of two points is outside the column of ``c`` (for the message's choice)."""
    h = max(np.linalg.norm(q0[:2] - c[:2]), np.linalg.norm(q1[:2] - c[:2])) - CLIMB_RADIUS_M
    return max(h, c[2] - q0[2], c[2] - q1[2], 0.0)


def segments_pass(scene: Scene, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether each segment ``a_i b_i``, judged alone, passes: ``judge_path(scene, [a_i, b_i]).ok`` for many
    segments at once (the chord tests of minimum snap's waypoint selection), ``(S,)`` bool.

    The same rule and tolerance: both ends in the bounds (a box: then the whole segment), the part below the
    flight band inside a take-off or landing column, every obstacle and the terrain's requirement kept by exact
    segment distance; a segment that enters the column of a leg rising from an obstacle is judged as a path.
    """
    A = as_path(scene, a, "segments_pass")
    B = as_path(scene, b, "segments_pass")
    if A.shape != B.shape:
        raise ArgumentError(f"segments_pass: {len(A)} segment starts but {len(B)} ends")
    low, high = scene.bounds_min - TOLERANCE_M, scene.bounds_max + TOLERANCE_M
    ok: BoolArray = np.all((A >= low) & (A <= high) & (B >= low) & (B <= high), axis=1)
    band = float(scene.flight_bounds_min[2]) if scene.dimension == 3 else -np.inf
    for k in np.flatnonzero(ok & (np.minimum(A[:, -1], B[:, -1]) < band - TOLERANCE_M)).tolist():
        ok[k] = bounds_problem(scene, np.array([A[k], B[k]])) is None
    geo = scene.geometry
    if not geo or not ok.any():
        return ok
    legs = [leg for leg in (scene.takeoff_leg, scene.landing_leg) if leg.low and leg.ground]
    touched = np.zeros(len(A), dtype=bool)
    for leg in legs:
        t0, t1 = _column_span(A, B, leg)
        touched |= t0 <= t1
    plain = np.flatnonzero(ok & ~touched)
    if plain.size:
        ok[plain] = _pieces_clearance(scene, geo, A[plain], B[plain]) >= scene.clearance - TOLERANCE_M
    for k in np.flatnonzero(ok & touched).tolist():
        ok[k] = effective_clearance(scene, np.array([A[k], B[k]]))[0] >= scene.clearance - TOLERANCE_M
    return ok


def judge_path(scene: Scene, path: np.ndarray, *, margin: float = 0.0) -> Verdict:
    """Judge a polyline ``(n, d)`` in ``scene`` (see the module docstring).

    Parameters
    ----------
    scene : Scene
    path : array, shape (n, d)
        Points in the scene's dimension; one point is judged as a point.
    margin : float, optional
        Metres (finite, >= 0) added to the clearance and the terrain's requirement (e.g. the chord error of a
        sampled curve).

    Raises
    ------
    ArgumentError
        If ``scene`` is not a scene, ``path`` not an ``(n >= 1, d)`` array of finite numbers (:func:`as_path`), or
        ``margin`` not a finite number >= 0.
    """
    P = as_path(scene, path)
    if isinstance(margin, bool) or not isinstance(margin, int | float | np.integer | np.floating) \
            or not np.isfinite(margin) or margin < 0:
        raise ArgumentError(f"judge_path: margin must be a finite number of metres >= 0, got {short_repr(margin)}")
    c = scene.clearance + margin
    least, seg = effective_clearance(scene, P)
    broken = bounds_problem(scene, P)
    if broken is not None:
        i, problem, detail = broken
        return Verdict(False, least, max(i - 1, 0) if problem is Problem.BOUNDS else i, problem, detail)
    if least < c - TOLERANCE_M:
        inside = "enters an obstacle" if least < 0 else f"comes {least:.3f} m from an obstacle"
        assert scene.ground_clearance is not None      # a Scene puts a number there (its clearance when not given)
        if scene.geometry.ground and scene.geometry.ground.path_clearance(P[seg:seg + 2]) <= least + 1e-12 + max(
                scene.ground_clearance - scene.clearance, 0.0):
            need = max(scene.ground_clearance, scene.clearance) + margin
            return Verdict(False, least, seg, Problem.GROUND, f"segment {seg} comes too close to the terrain "
                                                              f"({need} m required)")
        return Verdict(False, least, seg, Problem.CLEARANCE, f"segment {seg} {inside}, {c} m required")
    return Verdict(True, least, seg)
