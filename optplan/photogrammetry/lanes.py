"""Survey lanes: horizontal passes facing the face at the standoff of the GSD, one pass per gimbal pitch.

Problem
-------
Place camera stations so that every point of the target is viewed by at least ``min_views`` photos at no worse
than the GSD on the rock (the coverage rule, ``optplan/photogrammetry/coverage.py``): each pass's standoff ``R`` is
:data:`STANDOFF` of the range at which its optical axis gives the GSD on the face's mean plane (:func:`standoff_m`:
the depth giving the GSD on a plane parallel to the sensor times the cosine of the axis' incidence on the face);
along a lane the photos are ``d_s`` apart and the lanes of a pass ``d_t`` apart up the face, the largest shifts of
the part of the mean plane a photo views (in frame, within the incidence limit, at the GSD on the rock) that keep
``front`` (``side``) of it (:func:`_spacings`: on a plane parallel to the sensor ``W (1 - front)`` and
``H (1 - side)``, ``W`` and ``H`` the frame's width and height at the standoff).

Method
------
The camera faces the face: yaw along the horizontal part of ``-n`` (the target's face frame,
``optplan/photogrammetry/target.py``), the pass's pitch. A lane aims at a height ``t_k`` on the face's mean plane; at
every :data:`STEP_M` along the face (and at each photo station) a ray along the optical axis is cast onto the scene by
sphere tracing on the judge's exact signed distance (``apf.ObstacleSet.distance``), which gives the depth of the
real surface behind the plane (the ray starts at the nominal camera position, or :data:`_BACK_M` further back where
that lies inside rock); that depth, averaged over one photo spacing, puts the camera ``R`` in front of the
surface: the lane follows the ledges, bulges and gullies at the scale of a frame, never a flat plane through rock.
A camera point below the flight band (the floor plus the ground clearance, plus :data:`FLOOR_M`) is raised to
it, and over terrain to ``max(clearance, ground_clearance) + FLOOR_M`` above the highest ground near it (the ray is
cast from there: a lane over a rising beach rises with it, smoothly, the greatest rise within a photo spacing); a
station whose frame is centred within half a photo spacing of one of a lower lane of the pass (two low lanes raised
onto each other) is not taken twice, and a lane left without a station is not flown; a run-in or run-out that meets
rock beyond the target's end is shortened to its clear part;
one closer than the clearance plus :data:`MARGIN_M` to an obstacle is moved back along the axis; a lane that
then still breaks the clearance (judged on its segments), or leaves the bounds, refuses the survey.
Lanes are flown as a serpentine, pass after pass, each one starting at the end nearest to where the last ended.

Convergent views
----------------
Photos that all share one heading leave a systematic ("doming") error in self-calibrating structure from motion
(James and Robson 2014, Earth Surf. Process. Landforms 39:1413); convergent views remove it. The vehicle keeps its
heading facing the face; the gimbal yaws the camera ``c`` (:attr:`SurveySpec.convergence_deg`) to the right on
alternate lanes of a pass and to the left on the others, starting the other way on the next pass, so that a point
seen by two neighbouring lanes (the side overlap), or by two passes, is seen from headings ``2c`` apart. A yawed
lane aims its optical axis at the face as a facing one does, its aims moved along the face so that its frame's
footprint on the face's mean plane is centred where the facing one's is (its near half narrower, its far half
wider: the ends of the target stay covered), and is placed, lifted and backed away from rock as above. The lanes are
planned facing the face first (any refusal is the survey's), then at ``c`` and at ``c / 2``: the first that keeps the
clearance, the bounds, the blur and trigger limits and, counted on the stations (in frame, at the GSD, within the
incidence limit; occlusion not tested), the area seen by two photos within :data:`COVERAGE_SLACK` of the facing
lanes' is flown; else the facing lanes, and the summary says why (a survey of one lane has no neighbour to converge
with).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

import apf
from apf._types import FloatArray
from optplan.errors import InputError
from optplan.photogrammetry.camera import MAX_BLUR_PX, camera_axes, shutter_hint
from optplan.photogrammetry.coverage import MAX_INCIDENCE_DEG, _candidates, photo_gsd_bounds, rock_gsd_m
from optplan.photogrammetry.places import where
from optplan.photogrammetry.spec import SurveySpec
from optplan.photogrammetry.status import SurveyRefusal, SurveyStatus
from optplan.photogrammetry.target import Target

__all__ = ["Lane", "LaneGrid", "LanePlan", "lane_grid", "plan_lanes", "standoff_m", "STANDOFF", "MARGIN_M",
           "FLOOR_M", "STEP_M", "RUN_M", "MIN_SPEED_MPS", "COVERAGE_SLACK", "round_down", "serpentine"]

STANDOFF = 0.85
"""Standoff as a fraction of the range giving the GSD on the rock (room for the surface's relief within a frame)."""
MARGIN_M = 0.5
"""Clearance margin of the lanes over the scene's clearance, m (room for minimum snap's corridor)."""
STEP_M = 2.0
"""Spacing of the lane points along the face, m."""
FLOOR_M = 1.0
"""Height of the lowest lanes above the flight band (the floor plus the ground clearance), m: room for minimum
snap's waypoint tolerance and its corners."""
RUN_M = 4.0
"""Straight run before the first and after the last station of a lane, m (the turns to the next lane happen
outside the stations)."""
MIN_SPEED_MPS = 0.2
"""Slowest lane speed flown, m/s (slower, a gust moves the vehicle more than the lane does)."""
COVERAGE_SLACK = 0.005
"""Most predicted coverage convergent lanes may lose against lanes facing the face (a fraction of the target's
area) before the convergence is reduced."""
_BACK_M = 30.0
_TRACE_TOL_M = 0.02
_SAME_LANE_M = 0.01
"""Lanes of a pass whose camera positions all lie within this of one another are one lane (flown once), m."""

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Lane:
    """One lane, in flying order."""

    pitch_deg: float
    path: np.ndarray
    """``(m, 3)`` camera positions, ENU, m."""
    stations: np.ndarray
    """``(k, 3)`` the planned photo positions (points of ``path``)."""
    gimbal_yaw_deg: float = 0.0
    """The gimbal's yaw from the vehicle's heading, degrees, positive to the right (clockwise seen from above, as
    MAVLink's ``DO_GIMBAL_MANAGER_PITCHYAW`` counts it): the camera's heading is :meth:`camera_yaw`."""

    def camera_yaw(self, vehicle_yaw_rad: float) -> float:
        """The camera's heading, rad (ENU, counter-clockwise from east), on the vehicle's heading ``vehicle_yaw_rad``:
        that less the gimbal's yaw."""
        return vehicle_yaw_rad - math.radians(self.gimbal_yaw_deg)


@dataclass(frozen=True)
class LanePlan:
    """The lanes of a survey and the numbers that made them."""

    lanes: tuple[Lane, ...]
    yaw_rad: float
    """The vehicle's heading, rad, ENU: facing the face (the camera's where the gimbal does not yaw it,
    :attr:`Lane.gimbal_yaw_deg`)."""
    standoff_m: float
    photo_spacing_m: float
    lane_spacing_m: tuple[float, ...]
    """Per pass, m along the face."""
    speed_mps: float
    """Lane speed, m/s: the least of :attr:`speed_limits_mps`."""
    speed_limits_mps: dict[str, float] = field(default_factory=dict)
    """What bounds the lane speed, m/s: ``blur`` (half a pixel at the finest GSD each station's frame holds, occlusion
    not counted: a bound, over the shutter time), ``trigger interval`` (the photo spacing over 1.1 times the
    camera's interval) and ``vehicle`` (its horizontal speed)."""
    convergence_deg: float = 0.0
    """The convergence flown, degrees: each lane's gimbal yaw is plus or minus it (module docstring)."""
    convergence_note: str = ""
    """Why the convergence flown is less than asked for (empty when it is what was asked)."""
    two_headings: float = 0.0
    """Fraction of the target's area seen from both headings of the convergence, counted on the stations (in frame,
    at the GSD, within the incidence limit; occlusion not tested)."""
    pass_standoffs_m: tuple[float, ...] = ()
    """Per pass, m (:func:`standoff_m`; :attr:`standoff_m` is the least)."""

    @property
    def held_by(self) -> str:
        """The limit that sets the lane speed (a key of :attr:`speed_limits_mps`)."""
        return min(self.speed_limits_mps, key=self.speed_limits_mps.__getitem__)

    @property
    def least_spacing_m(self) -> float:
        """The least spacing of the lanes (of a pass with more than one) and of the photos along them, m."""
        return min([h for h in self.lane_spacing_m if h > 0] + [self.photo_spacing_m])

    def summary(self) -> dict[str, Any]:
        return {"count": len(self.lanes), "standoff_m": self.standoff_m,
                "standoff_per_pass_m": list(self.pass_standoffs_m), "photo_spacing_m": self.photo_spacing_m,
                "lane_spacing_m": list(self.lane_spacing_m), "speed_mps": self.speed_mps,
                "speed_limits_mps": dict(self.speed_limits_mps),
                "yaw_deg": math.degrees(self.yaw_rad), "planned_photos": int(sum(len(ln.stations)
                                                                                   for ln in self.lanes)),
                "convergence_deg": self.convergence_deg, "convergence_note": self.convergence_note,
                "two_headings": self.two_headings,
                "gimbal_yaw_deg": [ln.gimbal_yaw_deg for ln in self.lanes],
                "camera_yaw_deg": [math.degrees(ln.camera_yaw(self.yaw_rad)) for ln in self.lanes]}


@dataclass(frozen=True)
class LaneGrid:
    """Where the lanes aim on the face's mean plane (face coordinates, ``optplan/photogrammetry/target.py``)."""

    standoff_m: float
    yaw_rad: float
    s: FloatArray
    """Face positions of the lane points (the stations, every :data:`STEP_M`, :data:`RUN_M` beyond the ends)."""
    stations: np.ndarray
    """Face positions of the photos."""
    passes: tuple[tuple[float, np.ndarray, np.ndarray], ...]
    """Per pass: the gimbal pitch, the optical axis, the face heights ``t`` of its lanes."""
    pass_standoffs_m: tuple[float, ...] = ()
    """Per pass, m (:func:`standoff_m`; :attr:`standoff_m`, the least, where not given)."""

    def for_pass(self, k: int) -> LaneGrid:
        """The grid at pass ``k``'s standoff."""
        return replace(self, standoff_m=self.pass_standoffs_m[k]) if self.pass_standoffs_m else self

    @property
    def spacing_m(self) -> float:
        return float(self.stations[1] - self.stations[0])

    def aims(self, target: Target, t: float) -> np.ndarray:
        """The points of the mean plane a lane at face height ``t`` aims at, ``(len(s), 3)``."""
        return target.centre + np.outer(self.s, target.u) + t * target.v


def standoff_m(spec: SurveySpec, axis: np.ndarray | None = None, n: np.ndarray | None = None) -> float:
    """A pass's standoff from the face along its optical ``axis``, m: :data:`STANDOFF` of the range at which the axis
    gives the GSD on the rock where it meets a plane of outward normal ``n`` (the face's mean plane): on the axis the
    GSD on the rock is the slant-range GSD over the cosine of the incidence (``optplan/photogrammetry/coverage.py``),
    so the range is the depth giving the GSD times that cosine (at most :data:`MAX_INCIDENCE_DEG`). Without ``axis``
    and ``n``: on a plane parallel to the sensor."""
    cos_i = 1.0 if axis is None or n is None else float(np.clip(-(axis @ n), math.cos(math.radians(
        MAX_INCIDENCE_DEG)), 1.0))
    return STANDOFF * spec.camera.depth_for_gsd(spec.gsd_m) * cos_i


_CELLS = 240
"""Cells a side of the sampling of the mean plane about a frame's footprint (:func:`_spacings`)."""


def _spacings(target: Target, spec: SurveySpec, yaw: float, pitch: float, R: float) -> tuple[float, float, float]:
    """The photo spacing along the face and the lane spacing up it of a pass, m: the largest shifts along ``u``
    (``v``) of the part of the face's mean plane that a photo ``R`` in front of it views (in frame, within
    :data:`MAX_INCIDENCE_DEG` of the normal, at the GSD on the rock), sampled on a grid of :data:`_CELLS` cells a
    side, that keep ``front`` (``side``) of its area; and how far up the face from where the axis meets it the
    centre of that part lies (a pass looking down views more above its aim than below), m. Where it views none of
    it: the frame's footprint at ``R`` foreshortened onto the face, and 0 (the pass is then refused by
    :func:`_check_pass_sees`)."""
    cam = spec.camera
    axis, right, up = (a[0] for a in camera_axes(yaw, pitch))
    width, height = cam.footprint_m(R)
    a, b = float(axis @ target.n), float(axis @ target.v)
    foreshortened = height / max(abs(a) / math.hypot(a, b), 0.5)
    span = 2.0 * max(width, foreshortened)
    cell = 2 * span / _CELLS
    x = (np.arange(_CELLS) + 0.5) * cell - span
    S, T = np.meshgrid(x, x, indexing="ij")                            # S along u (rows), T up v (columns)
    C = target.centre - R * axis
    Q = target.centre + S.reshape(-1, 1) * target.u + T.reshape(-1, 1) * target.v
    w = Q - C
    z = w @ axis
    th, tv = cam.half_tangents
    N = np.broadcast_to(target.n, Q.shape)
    seen = ((z > 0) & (np.abs(w @ right) <= z * th) & (np.abs(w @ up) <= z * tv)
            & (-(w @ target.n) >= math.cos(math.radians(MAX_INCIDENCE_DEG)) * np.linalg.norm(w, axis=1))
            & (rock_gsd_m(Q, N, C, axis, right, up, cam) <= spec.gsd_m)).reshape(_CELLS, _CELLS)
    if not seen.any():
        return width * (1 - spec.front), foreshortened * (1 - spec.side), 0.0

    def largest_shift(mask: np.ndarray, keep: float) -> float:
        area = mask.sum()
        k = 1
        while k < _CELLS and (mask[k:] & mask[:-k]).sum() >= keep * area:
            k += 1
        return max(k - 1, 1) * cell

    return largest_shift(seen, spec.front), largest_shift(seen.T, spec.side), float(T[seen].mean())


def lane_grid(target: Target, spec: SurveySpec, scene: apf.Scene) -> LaneGrid:
    """The standoff, the heading, the stations along the face and the lanes' heights of each pass.

    Raises
    ------
    SurveyRefusal
        ``GSD_UNREACHABLE`` when the GSD needs the camera within the clearance (with the best GSD reachable).
    """
    cam = spec.camera
    yaw = math.atan2(-target.n[1], -target.n[0])
    axes = [camera_axes(yaw, pitch)[0][0] for pitch in spec.pitches_deg]
    standoffs = tuple(standoff_m(spec, axis, target.n) for axis in axes)
    R = min(standoffs)
    need = scene.clearance + MARGIN_M
    if R < need:
        best = 100 * spec.gsd_m * need / R
        raise SurveyRefusal(SurveyStatus.GSD_UNREACHABLE,
                            f"{spec.gsd_cm:g} cm/px needs the {cam.name} camera {R:.2f} m from the face, inside the "
                            f"clearance {scene.clearance:g} m plus {MARGIN_M:g} m: the best GSD reachable is "
                            f"{best:.2f} cm/px (or lower the clearance, or use a longer lens)")
    spacings = [_spacings(target, spec, yaw, pitch, r) for pitch, r in zip(spec.pitches_deg, standoffs, strict=True)]
    st = target.face_coords(target.points)
    (s_lo, t_lo), (s_hi, t_hi) = st.min(axis=0), st.max(axis=0)
    step = min(d_s for d_s, _, _ in spacings)
    if s_hi - s_lo < step:          # narrower than the photo spacing: min_views photos a spacing apart about its middle
        stations = (s_lo + s_hi) / 2 + step * (np.arange(spec.min_views) - (spec.min_views - 1) / 2)
    else:
        stations = np.linspace(s_lo, s_hi, math.ceil((s_hi - s_lo) / step) + 1)
    first, last = stations[0] - RUN_M, stations[-1] + RUN_M
    s = np.union1d(stations, np.append(np.arange(first, last, STEP_M), last))
    passes = []
    for k, (pitch, axis) in enumerate(zip(spec.pitches_deg, axes, strict=True)):
        _, d_t, centre_t = spacings[k]      # the lanes aim so that what their photos view spans the face
        n_lanes = max(1, math.ceil((t_hi - t_lo) / d_t) + 1)
        heights = (np.linspace(t_lo, t_hi, n_lanes) if n_lanes > 1 else np.array([(t_lo + t_hi) / 2])) - centre_t
        passes.append((float(pitch), axis, heights))
        _check_pass_sees(target, spec, LaneGrid(standoffs[k], yaw, s, stations, tuple(passes)), k)
    return LaneGrid(R, yaw, s, stations, tuple(passes), standoffs)


def _check_pass_sees(target: Target, spec: SurveySpec, grid: LaneGrid, k: int) -> None:
    """Refuse pass ``k`` when its photos, the standoff in front of the face's mean plane, would see no point of the
    target at the GSD within the incidence limit (a pitch of -90 over a vertical wall): what the pitch is, not the
    vehicle or the lanes, is the reason."""
    pitch, axis, heights = grid.passes[k]
    cams = np.concatenate([grid.aims(target, t)[np.isin(grid.s, grid.stations)] for t in heights])
    cams = cams[:: max(1, len(cams) // 200)] - grid.standoff_m * axis
    seen = photo_gsd_bounds(target, cams, grid.yaw_rad, np.full(len(cams), pitch), spec.camera, spec.gsd_m)
    if np.isfinite(seen).any():
        return
    facing = round(float(np.clip(math.degrees(math.asin(float(np.clip(-target.n[2], -1, 1)))), -90, 30))) + 0
    raise InputError(spec.source, f"survey.pitches_deg[{k}]", pitch,
                     f"a camera pitched {pitch:g} degrees {grid.standoff_m:.1f} m from the face (the standoff of "
                     f"{spec.gsd_cm:g} cm/px) sees no point of the target within {MAX_INCIDENCE_DEG:g} degrees of its "
                     f"surface normal at that GSD: the face's mean slope is {target.slope_deg:.0f} degrees, so a "
                     f"pitch near {facing:d} faces it squarely (give pitches within about {MAX_INCIDENCE_DEG:g} "
                     "degrees of that)")


def plan_lanes(target: Target, spec: SurveySpec, scene: apf.Scene, max_speed_mps: float) -> LanePlan:
    """The lanes of ``spec`` over ``target`` (see the module docstring), at the convergence the face allows.

    Raises
    ------
    SurveyRefusal
        ``GSD_UNREACHABLE`` when the GSD needs the camera within the clearance, ``OUT_OF_BOUNDS`` when a lane leaves
        the bounds, ``LANE_BLOCKED`` when a lane cannot keep the clearance, ``PHOTO_LIMITS`` when the blur limit and
        the trigger interval leave less than :data:`MIN_SPEED_MPS`; each says what would work (of the lanes facing
        the face: a convergence that cannot be flown is reduced instead).
    """
    grid = lane_grid(target, spec, scene)
    facing = _plan(grid, target, spec, scene, max_speed_mps, 0.0)
    wanted = spec.convergence_deg
    if wanted == 0:
        return facing
    if len(facing.lanes) < 2:
        return _reduced(facing, wanted, "the survey has a single lane, with no neighbour to converge with (more "
                        "side overlap, or a second pitch, gives it one)")
    base = _predicted(target, facing, spec)[0]
    why = []
    for c in (wanted, wanted / 2):
        try:
            plan = _plan(grid, target, spec, scene, max_speed_mps, c)
        except SurveyRefusal as e:
            why.append(f"at {c:g} degrees {e.reason}")
            continue
        seen, both = _predicted(target, plan, spec)
        if seen >= base - COVERAGE_SLACK:
            note = "" if c == wanted else f"reduced from {wanted:g} degrees: {'; '.join(why)}"
            if note:
                log.info("survey: convergence %s", note)
            return replace(plan, convergence_deg=c, convergence_note=note, two_headings=both)
        why.append(f"at {c:g} degrees the stations see {seen:.3f} of the target's area in {spec.min_views} photos "
                   f"at the GSD, facing the face {base:.3f}")
    return _reduced(facing, wanted, "; ".join(why))


def _reduced(facing: LanePlan, wanted: float, why: str) -> LanePlan:
    """The lanes facing the face, saying why the convergence ``wanted`` was not flown."""
    note = f"reduced from {wanted:g} degrees to 0: {why}"
    log.info("survey: convergence %s", note)
    return replace(facing, convergence_note=note)


def _plan(grid: LaneGrid, target: Target, spec: SurveySpec, scene: apf.Scene, max_speed_mps: float,
          convergence_deg: float) -> LanePlan:
    """The lanes of ``grid``, the gimbal of the ``j``-th lane flown of pass ``p`` yawed ``+convergence_deg`` (to the
    right) when ``j + p`` is even, else ``-convergence_deg`` (module docstring)."""
    lanes = []
    for k, (pitch, _, heights) in enumerate(grid.passes):
        placed: list[np.ndarray] = []
        shots = np.zeros((0, 3))
        at = grid.for_pass(k)
        for t in heights:
            gimbal = convergence_deg if (len(placed) + k) % 2 == 0 else -convergence_deg
            axis = camera_axes(grid.yaw_rad - math.radians(gimbal), pitch)[0][0]
            shift = _aim_shift(at, spec, target, axis, gimbal)
            path, clear = _lane_points(at, target, scene, axis, t, shift)
            stations = path[np.isin(grid.s, grid.stations)]
            looks = stations + at.standoff_m * axis - shift * target.u      # where the frames are centred
            new = np.min(np.linalg.norm(looks[:, None] - shots[None], axis=2), axis=1, initial=np.inf) > (
                0.5 * grid.spacing_m)
            if any(np.abs(path - other).max() < _SAME_LANE_M for other in placed) or not new.any():
                log.info("survey: pitch %g: the lane at face height %.2f m coincides with one below it (both raised "
                         "over the ground): flown once", pitch, t)
                continue
            placed.append(path)
            shots = np.vstack([shots, looks[new]])
            kept, keep = _trimmed(path, clear, at, scene, scene.clearance + MARGIN_M)
            lanes.append(Lane(pitch, kept, stations[new], gimbal + 0.0))
            _check_lane(lanes, scene, keep)
    limits = _speed_limits(lanes, grid, target, spec, max_speed_mps)
    spacing = tuple(float(h[1] - h[0]) if len(h) > 1 else 0.0 for _, _, h in grid.passes)
    return LanePlan(serpentine(lanes, scene.start), grid.yaw_rad, grid.standoff_m, grid.spacing_m, spacing,
                    min(limits.values()), limits, convergence_deg=convergence_deg,
                    pass_standoffs_m=grid.pass_standoffs_m)


def _aim_shift(grid: LaneGrid, spec: SurveySpec, target: Target, axis: np.ndarray, gimbal_deg: float) -> float:
    """How far along the face (m, along ``target.u``) a lane yawed ``gimbal_deg`` moves its aims so that its frame's
    footprint on a plane facing the lanes is centred where a facing lane's is: a camera ``R cos d`` from the plane,
    its axis ``d`` off the normal and half the horizontal field of view ``h``, sees from ``tan(d - h)`` to
    ``tan(d + h)`` times that distance about the foot of the normal, its axis meeting the plane at ``tan d``."""
    d, h = math.radians(abs(gimbal_deg)), math.atan(spec.camera.half_tangents[0])
    if d == 0:
        return 0.0
    half_gap = 0.5 * grid.standoff_m * math.cos(d) * (math.tan(d + h) - 2 * math.tan(d) + math.tan(d - h))
    return -math.copysign(half_gap, float(axis @ target.u))


def _station_yaws(lanes: list[Lane] | tuple[Lane, ...], yaw_rad: float) -> np.ndarray:
    """The camera's heading at every station of ``lanes``, in their order, rad."""
    return np.concatenate([np.full(len(ln.stations), ln.camera_yaw(yaw_rad)) for ln in lanes])


def _predicted(target: Target, plan: LanePlan, spec: SurveySpec) -> tuple[float, float]:
    """Counted on the stations of ``plan`` (in frame, at the GSD, within the incidence limit; occlusion not tested):
    the fraction of the target's area seen by ``spec.min_views`` photos, and the fraction seen from a gimbal yawed to
    the right and from one yawed to the left."""
    stations = np.concatenate([ln.stations for ln in plan.lanes])
    pitches = np.concatenate([np.full(len(ln.stations), ln.pitch_deg) for ln in plan.lanes])
    side = np.concatenate([np.full(len(ln.stations), np.sign(ln.gimbal_yaw_deg)) for ln in plan.lanes])
    pi, ki, _ = _candidates(target, stations, _station_yaws(plan.lanes, plan.yaw_rad), pitches, spec.camera,
                            spec.gsd_m)
    n, share = len(target.points), target.areas / target.areas.sum()
    views = np.bincount(pi, minlength=n)
    right, left = (np.bincount(pi[side[ki] == s], minlength=n) > 0 for s in (1, -1))
    return float(share[views >= spec.min_views].sum()), float(share[right & left].sum())


def _speed_limits(lanes: list[Lane], grid: LaneGrid, target: Target, spec: SurveySpec,
                  max_speed_mps: float) -> dict[str, float]:
    """The three bounds of the lane speed (:attr:`LanePlan.speed_limits_mps`): half a pixel of blur at the finest GSD
    each station's frame holds, the trigger interval, the vehicle's; refused when their least is below
    :data:`MIN_SPEED_MPS`, or when no station's frame holds the target at the GSD."""
    cam = spec.camera
    stations = np.concatenate([ln.stations for ln in lanes])
    pitches = np.concatenate([np.full(len(ln.stations), ln.pitch_deg) for ln in lanes])
    gsd = photo_gsd_bounds(target, stations, _station_yaws(lanes, grid.yaw_rad), pitches, cam, spec.gsd_m)
    if not np.isfinite(gsd).any():
        raise SurveyRefusal(SurveyStatus.COVERAGE_SHORT,
                            f"no photo station sees the target at {spec.gsd_cm:g} cm/px: the lanes were moved from "
                            f"the standoff {grid.standoff_m:.1f} m (raised to the flight band's floor, or backed away "
                            "from obstacles); ask for a coarser GSD or other pitches")
    finest = float(np.nanmin(gsd))
    spacing = grid.spacing_m
    blur_m = 0.95 * MAX_BLUR_PX * finest          # what the vehicle may move during an exposure, with 5 % margin
    limits = {"blur": blur_m / cam.shutter_s, "trigger interval": spacing / (1.1 * cam.min_trigger_interval_s),
              "vehicle": float(max_speed_mps)}
    speed = min(limits.values())
    if speed < MIN_SPEED_MPS:
        shutter = round_down(blur_m / MIN_SPEED_MPS)
        hint = {"blur": f"use a shutter of at most {shutter} s ({shutter_hint(shutter)})",
                "trigger interval": f"photos {spacing:.2f} m apart at one every {cam.min_trigger_interval_s:g} s "
                                    "need less front overlap (--overlap, or survey.overlap.front)",
                "vehicle": "the vehicle's max_speed_xy is below it"}[min(limits, key=limits.__getitem__)]
        raise SurveyRefusal(SurveyStatus.PHOTO_LIMITS,
                            f"half a pixel of blur at the finest GSD in frame ({100 * finest:.2f} cm/px) with a "
                            f"{cam.shutter_s:g} s shutter allows {limits['blur']:.3f} m/s, the trigger interval "
                            f"{cam.min_trigger_interval_s:g} s over {spacing:.2f} m {limits['trigger interval']:.3f} "
                            f"m/s: below the slowest lane speed {MIN_SPEED_MPS:g} m/s; {hint}")
    return limits


def round_down(v: float) -> str:
    """``v`` to 3 significant figures, rounded towards zero (advice that still holds once rounded)."""
    e = math.floor(math.log10(v)) - 2
    return f"{math.floor(v / 10.0**e) * 10.0**e:.3g}"


def _lane_points(grid: LaneGrid, target: Target, scene: apf.Scene, axis: np.ndarray, t: float,
                 shift: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The camera positions of the lane aiming at face height ``t``, at the grid's face positions moved ``shift``
    along the face (m, :func:`_aim_shift`), its optical axis ``axis``; and their signed distances to the scene."""
    R = grid.standoff_m
    q0 = grid.aims(target, t) + shift * target.u
    q0[:, 2] += _ground_lift(scene, q0 - R * axis, grid)           # a lane over rising ground rises with it
    back = np.where(scene.geometry.distance(q0 - R * axis) > 0, R, R + _BACK_M)    # from inside rock: further back
    behind = _cast(scene.geometry, q0 - back[:, None] * axis, axis, 2 * R + _BACK_M) - back
    behind = np.where(np.isfinite(behind), behind, 0.0)
    window = np.abs(grid.s[:, None] - grid.s[None, :]) <= grid.spacing_m / 2
    behind = (window * behind).sum(axis=1) / window.sum(axis=1)
    cams: FloatArray = q0 + (behind - R)[:, None] * axis
    cams[:, 2] = np.maximum(cams[:, 2], scene.flight_bounds_min[2] + FLOOR_M)   # a low lane flies above the floor
    cams[:, 2] += _ground_lift(scene, cams, grid)                                # and above the terrain
    for _ in range(5):                      # back away along the axis from what is too close
        clear = scene.geometry.distance(cams)
        gap = scene.clearance + MARGIN_M - clear
        if not np.any(gap > 0):
            return cams, clear
        cams = cams - (1.2 * np.maximum(gap, 0.0))[:, None] * axis
    return cams, scene.geometry.distance(cams)


_RING = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.7, 0.7], [0.7, -0.7],
                  [-0.7, 0.7], [-0.7, -0.7]])


def _ground_lift(scene: apf.Scene, cams: np.ndarray, grid: LaneGrid) -> np.ndarray:
    """How far (m) each camera point of a lane must rise to fly ``max(clearance, ground_clearance) + FLOOR_M`` above
    the highest ground within that distance of it (the terrain under a lane: a beach, scree, a bench), as a smooth
    envelope along the lane: the greatest rise within one photo spacing, so that the lane climbs before a bump and
    comes down after it. Zero without terrain."""
    ground = [o for o in scene.obstacles if type(o).ground]
    if not ground:
        return np.zeros(len(cams))
    need = max(scene.clearance, float(scene.ground_clearance or 0.0)) + FLOOR_M
    xy = (cams[:, None, :2] + need * _RING[None]).reshape(-1, 2)
    inside = np.all((xy >= scene.bounds_min[:2]) & (xy <= scene.bounds_max[:2]), axis=1)
    xy = np.clip(xy, scene.bounds_min[:2], scene.bounds_max[:2])
    heights = np.max([np.where(inside, o.height(xy), -np.inf) for o in ground], axis=0).reshape(len(cams), -1)
    lift = np.maximum(heights.max(axis=1) + need - cams[:, 2], 0.0)
    window = np.abs(grid.s[:, None] - grid.s[None, :]) <= grid.spacing_m
    out: FloatArray = np.max(np.where(window, lift[None, :], 0.0), axis=1)
    return out


def _cast(geometry: apf.obstacles.ObstacleSet, origin: np.ndarray, axis: np.ndarray, reach: float) -> np.ndarray:
    """Distance along ``axis`` from each origin to the first obstacle surface (``inf`` within ``reach``), by sphere
    tracing on the exact signed distance (1-Lipschitz: a step of the distance never crosses a surface)."""
    lam = np.zeros(len(origin))
    hit = np.full(len(origin), np.inf)
    live = np.arange(len(origin))
    for _ in range(500):
        if not live.size:
            break
        d = geometry.distance(origin[live] + lam[live, None] * axis)
        done = d < _TRACE_TOL_M
        hit[live[done]] = lam[live[done]] + np.maximum(d[done], 0.0)
        lam[live] += np.maximum(d, _TRACE_TOL_M)
        live = live[~done & (lam[live] < reach)]
    return hit


def _trimmed(path: np.ndarray, clear: np.ndarray, grid: LaneGrid, scene: apf.Scene,
             need: float) -> tuple[np.ndarray, np.ndarray]:
    """The lane with a run-in (run-out) that comes closer than ``need`` less half the margin to an obstacle (rock
    standing beyond the target's end) shortened to its clear part next to the first (last) station; and whether
    each of its segments keeps that distance. ``clear``: the points' signed distances to the scene."""
    if not scene.obstacles:
        return path, np.ones(len(path) - 1, dtype=bool)
    i0, i1 = (int(np.searchsorted(grid.s, grid.stations[k])) for k in (0, -1))
    keep = scene.geometry.segments_keep(path[:-1], path[1:], need - MARGIN_M / 2, da=clear[:-1], db=clear[1:])
    bad_in, bad_out = np.flatnonzero(~keep[:i0]), np.flatnonzero(~keep[i1:])
    start = int(bad_in[-1]) + 1 if bad_in.size else 0
    end = i1 + int(bad_out[0]) if bad_out.size else len(path) - 1
    if (start, end) != (0, len(path) - 1):
        log.info("survey: a lane's run-in or run-out shortened by %.1f m where rock stands",
                 float(np.linalg.norm(path[0] - path[start]) + np.linalg.norm(path[-1] - path[end])))
    return path[start:end + 1], keep[start:end]


def _check_lane(lanes: list[Lane], scene: apf.Scene, keep: np.ndarray) -> None:
    """Refuse the last of ``lanes`` where it leaves the bounds or where one of its segments does not ``keep`` the
    clearance and the margin from obstacles (:func:`_trimmed`), saying where (ENU and, with the scene's origin,
    latitude and longitude), what is in the way and what would work; the refusal carries the place and the lanes
    planned so far (the picture marks them)."""
    lane, k = lanes[-1], len(lanes) - 1
    P, paths = lane.path, [ln.path for ln in lanes]
    lo, hi = scene.flight_bounds_min, scene.bounds_max
    out = np.flatnonzero(np.any((P < lo) | (P > hi), axis=1))
    if out.size:
        p = P[out[0]]
        raise SurveyRefusal(SurveyStatus.OUT_OF_BOUNDS,
                            f"lane {k} (pitch {lane.pitch_deg:g} deg) reaches {where(scene, p)}, outside the "
                            f"bounds {lo.tolist()} .. {hi.tolist()}: enlarge the bounds, narrow the target, or ask for "
                            "a finer GSD (a closer standoff)", p, paths)
    if not keep.all():
        i = int(np.flatnonzero(~keep)[0])
        mid = 0.5 * (P[i] + P[i + 1])
        j = scene.geometry.nearest(mid)[1]
        o = scene.obstacles[j]
        dist = float(type(o).segment_distance((o,), P[i:i + 1], P[i + 1:i + 2])[0])
        what = ("the terrain in front of the face (a buttress, a ledge or a rise of the ground)" if type(o).ground
                else f"obstacles[{j}] ({o.kind})")
        raise SurveyRefusal(SurveyStatus.LANE_BLOCKED,
                            f"lane {k} (pitch {lane.pitch_deg:g} deg) near {where(scene, mid)} comes {dist:.2f} m from "
                            f"{what}, closer than the clearance {scene.clearance:g} m and the lanes' margin "
                            f"{MARGIN_M / 2:g} m: narrow the target's region to leave that part out, move the target "
                            "away from what stands in front of it, or change the pitches (a pass looking down flies "
                            "higher)", mid, paths)


def serpentine(lanes: list[Lane], start: np.ndarray) -> tuple[Lane, ...]:
    """The lanes in flying order: each pass from the lane nearest to where the last one ended, each lane from its
    end nearest to that point."""
    out: list[Lane] = []
    here = np.asarray(start, dtype=float)
    passes: dict[float, list[Lane]] = {}
    for lane in lanes:
        passes.setdefault(lane.pitch_deg, []).append(lane)
    for group in passes.values():
        ends = [min(np.linalg.norm(g.path[[0, -1]] - here, axis=1)) for g in (group[0], group[-1])]
        for lane in (group if ends[0] <= ends[1] else group[::-1]):
            if np.linalg.norm(lane.path[-1] - here) < np.linalg.norm(lane.path[0] - here):
                lane = replace(lane, path=lane.path[::-1], stations=lane.stations[::-1])
            out.append(lane)
            here = lane.path[-1]
    return tuple(out)
