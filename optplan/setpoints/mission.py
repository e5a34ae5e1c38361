"""Missions from setpoints: a QGroundControl ``.plan`` and ArduPilot's ``QGC WPL 110`` text.

The path is decimated (Ramer-Douglas-Peucker: every sample stays within ``tolerance_m`` of the polyline through
the kept ones), then each kept ENU position is converted to latitude, longitude and height around the home point
with :func:`pymap3d.enu2geodetic` on the WGS84 ellipsoid (exact; PX4 itself reprojects on a 6,371 km sphere, which
differs by up to about 5 m at 1 km from home). The home altitude is the ENU origin's height; waypoint altitudes
are relative to it (``MAV_FRAME_GLOBAL_RELATIVE_ALT`` = 3). The mission is a take-off (``MAV_CMD_NAV_TAKEOFF`` =
22) to the first position's altitude, then ``MAV_CMD_NAV_WAYPOINT`` (16) items through the kept positions, each
with the setpoint's heading (PX4 convention, degrees from north, clockwise), then, by ``end`` (of
:class:`MissionOptions`, with ``tolerance_m`` and the waypoints' ``acceptance_radius_m``): return-to-launch
(``MAV_CMD_NAV_RETURN_TO_LAUNCH`` = 20, frame ``MAV_FRAME_MISSION`` = 2, no parameters; the default), land at the
last waypoint's latitude and longitude (``MAV_CMD_NAV_LAND`` = 21, altitude 0 above home, the last heading) or
nothing (the vehicle holds at the last waypoint).

The end is checked like the legs when a scene is given (:func:`check_mission_end`): PX4's return to launch climbs
at the last waypoint to its return altitude (``RTL_RETURN_ALT``, 60 m above home by default, or
``MissionOptions.rtl_alt_m``; a mission cannot set that parameter, so the ``.plan`` records it under ``"optplan"``
and ``export`` says it must be set), flies straight home at it and descends; a landing descends straight to the
ground at the last waypoint. A climb beyond the scene's bounds cannot be checked and is refused
(:class:`MissionEndError`).

Clearance: the vehicle flies straight legs between the kept waypoints, not the trajectory, so a coarse decimation
can cut an obstacle's corner. Given the scene, :func:`clear_decimation` checks every leg with
:func:`apf.effective_clearance` (exact segment distances; a 2-D scene judges the x-y projection, its
obstacles being extruded columns) and the judge's ground rule (:func:`apf.judge.bounds_problem`: no leg cuts
below the flight band outside the climb column of a low start and the descent column of a low goal), and halves
the tolerance until every leg keeps them; when even the polyline through all the samples breaks the clearance,
:class:`MissionClearanceError` names the leg. The take-off (vertical, from wherever the vehicle stands) is not
judged. From a low start (:attr:`apf.Scene.low_start`) the take-off flies the plan's vertical climb: the mission
starts at the first sample at the take-off point's height, and the take-off goes to that altitude (PX4 climbs to at
least ``MIS_TAKEOFF_ALT``, 2.5 m by default, and a take-off below about 0.7 m may not leave the ground: PX4 issue
12471), so no waypoint sends the vehicle back down to the start.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

import apf
import apf.judge
from optplan._io import atomic_write
from optplan._polyline import simplify_polyline
from optplan.errors import InputError, OptplanError
from optplan.setpoints.errors import MissionClearanceError
from optplan.setpoints.frames import yaw_enu_to_ned
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.sampling import Setpoints

__all__ = ["Home", "decimate", "LegCheck", "clear_decimation", "mission_waypoints", "write_qgc_plan", "write_wpl",
           "MissionOptions", "MissionEnd", "MISSION_ENDS", "MAV_CMD_NAV_TAKEOFF", "MAV_CMD_NAV_WAYPOINT",
           "MAV_CMD_NAV_RETURN_TO_LAUNCH", "MAV_CMD_NAV_LAND", "MAV_FRAME_GLOBAL_RELATIVE_ALT", "MAV_FRAME_MISSION",
           "HOME_ALT_RANGE_M", "EndCheck", "MissionEndError", "check_mission_end", "rtl_return_altitude",
           "RTL_RETURN_ALT_M"]

log = logging.getLogger(__name__)

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3

MissionEnd = Literal["rtl", "land", "none"]
MISSION_ENDS = ("rtl", "land", "none")
"""How a mission ends: return to launch, land at the last waypoint, or nothing (hold there)."""
HOME_ALT_RANGE_M = (-1000.0, 10000.0)
"""Home altitudes accepted, m (below the Dead Sea shore to above Everest, with margin)."""


@dataclass(frozen=True)
class Home:
    """The geodetic position of the ENU origin."""

    lat: float
    """Latitude, degrees (WGS84), -90..90."""
    lon: float
    """Longitude, degrees (WGS84), -180..180."""
    alt: float
    """Altitude of the origin, m (the mission's home altitude; waypoint altitudes are relative to it)."""

    def __post_init__(self) -> None:
        swapped = abs(self.lon) <= 90.0 < abs(self.lat) <= 180.0
        hint = f" (latitude first, then longitude: did you mean {self.lon:g},{self.lat:g}?)" if swapped else ""
        if not (math.isfinite(self.lat) and -90.0 <= self.lat <= 90.0):
            raise InputError("home", "lat", self.lat, f"latitude {self.lat:g} must be in -90..90 degrees{hint}")
        if not (math.isfinite(self.lon) and -180.0 <= self.lon <= 180.0):
            raise InputError("home", "lon", self.lon, f"longitude {self.lon:g} must be in -180..180 degrees")
        lo, hi = HOME_ALT_RANGE_M
        if not (math.isfinite(self.alt) and lo <= self.alt <= hi):
            raise InputError("home", "alt", self.alt, f"altitude {self.alt:g} m must be finite and in {lo:g}..{hi:g} "
                             "m (height of the ENU origin, not of the flight)")

    @classmethod
    def of(cls, home: Home | Sequence[float]) -> Home:
        """A :class:`Home` from itself or a ``(lat, lon, alt)`` sequence."""
        if isinstance(home, Home):
            return home
        values = list(home)
        if len(values) != 3:
            raise InputError("home", "lat,lon,alt", values, "expected three numbers: latitude, longitude, altitude")
        return cls(*(float(v) for v in values))


def decimate(points: np.ndarray, tolerance_m: float, keep: Sequence[int] = ()) -> np.ndarray:
    """Indices of the points kept by Ramer-Douglas-Peucker: first, last, every index in ``keep``, and enough between
    them that every point lies within ``tolerance_m`` (m) of the polyline through the kept ones."""
    if not (math.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError("decimate", "tolerance_m", tolerance_m, "must be a finite distance > 0 m")
    points = np.asarray(points, dtype=float)
    cuts = np.unique(np.concatenate([[0, len(points) - 1], np.asarray(keep, dtype=int)]))
    if len(points) == 0 or len(cuts) <= 2:
        return simplify_polyline(points, tolerance_m)
    return np.unique(np.concatenate([a + simplify_polyline(points[a:b + 1], tolerance_m)
                                     for a, b in zip(cuts[:-1], cuts[1:], strict=True)]))


CLEARANCE_TOL_M = apf.TOLERANCE_M
"""Slack of the leg clearance test, m (the pipeline's own clearance test uses the same)."""
MIN_TOLERANCE_M = 1e-4
"""Below this decimation tolerance every sample is kept (the sample polyline itself, already checked)."""


@dataclass(frozen=True)
class LegCheck:
    """The decimation whose legs keep the clearance (see :func:`clear_decimation`)."""

    indices: np.ndarray
    """Indices of the kept samples (the waypoints)."""
    tolerance_m: float
    """Decimation tolerance that gave them, m (the one asked for, or a refinement of it; 0: every sample)."""
    min_clearance_m: float
    """Smallest distance of a leg to an obstacle, m (``inf`` without obstacles)."""
    required_m: float
    """The scene's clearance, m."""


def clear_decimation(points: np.ndarray, scene: apf.Scene, tolerance_m: float = 0.1,
                     keep: Sequence[int] = ()) -> LegCheck:
    """Decimate ``points`` so that every straight leg between kept points keeps the scene's clearance.

    Parameters
    ----------
    points : numpy.ndarray
        Positions, ENU, m, shape ``(n, 3)``.
    scene : apf.Scene
        Obstacles and clearance; a 2-D scene judges the x-y projection (its boxes are extruded columns).
    tolerance_m : float
        First decimation tolerance, m; halved while a leg is too close, down to :data:`MIN_TOLERANCE_M`, below
        which every point is kept.
    keep : sequence of int
        Indices that stay waypoints whatever the tolerance (where a mission item acts, e.g. a camera trigger).

    Raises
    ------
    MissionClearanceError
        The polyline through all the points already breaks the clearance (no decimation can help).
    """
    points = np.asarray(points, dtype=float)
    d = scene.dimension
    required = float(scene.clearance)
    flat = points[:, :d]
    if not scene.obstacles and not (scene.low_start or scene.low_goal):
        return LegCheck(decimate(points, tolerance_m, keep), float(tolerance_m), math.inf, required)

    def worst(idx: np.ndarray) -> tuple[float, int]:
        return apf.effective_clearance(scene, flat[idx])

    everything = np.arange(len(points))
    full, leg = worst(everything)
    if full < required - CLEARANCE_TOL_M:
        raise MissionClearanceError(leg, full, required, 0.0)
    tol = float(tolerance_m)
    while tol >= MIN_TOLERANCE_M:
        idx = decimate(points, tol, keep)
        clearance, leg = worst(idx)
        low = apf.judge.bounds_problem(scene, flat[idx])     # a leg that cuts below the flight band
        if clearance >= required - CLEARANCE_TOL_M and low is None:
            return LegCheck(idx, tol, clearance, required)
        if low is not None:
            log.info("mission leg %d at tolerance %g m: %s: halving the tolerance", low[0], tol, low[2])
            tol /= 2.0
            continue
        log.info("mission leg %d (of %d) at tolerance %g m comes %.3f m from an obstacle (< %.3f m): halving the "
                 "tolerance", leg, len(idx) - 1, tol, clearance, required)
        tol /= 2.0
    return LegCheck(everything, 0.0, full, required)


@dataclass(frozen=True)
class _Waypoint:
    lat: float
    lon: float
    alt: float   # m above home
    yaw_deg: float  # PX4 convention, 0..360


def mission_waypoints(setpoints: Setpoints, home: Home | Sequence[float], tolerance_m: float = 0.1,
                      scene: apf.Scene | None = None, keep: Sequence[int] = ()) -> tuple[np.ndarray, list[_Waypoint]]:
    """The decimated samples and their geodetic waypoints.

    Parameters
    ----------
    setpoints : Setpoints
    home : Home or (lat, lon, alt)
    tolerance_m : float
        Decimation tolerance, m (see :func:`decimate`).
    scene : apf.Scene, optional
        When given, the legs keep its clearance (:func:`clear_decimation`; the tolerance may be refined).
    keep : sequence of int
        Sample indices that must be waypoints.

    Returns
    -------
    indices : numpy.ndarray
        Indices of the kept samples.
    waypoints : list
        Per kept sample: ``lat``, ``lon`` (deg, WGS84), ``alt`` (m above home) and ``yaw_deg`` (PX4: from north,
        clockwise, 0..360).
    """
    home = Home.of(home)
    if scene is None:
        idx = decimate(setpoints.position, tolerance_m, keep)
    else:
        idx = _after_climb(clear_decimation(setpoints.position, scene, tolerance_m, keep).indices, setpoints, scene)
    import pymap3d  # only a mission needs geodetic coordinates (pymap3d probes for astropy and dateutil)

    p = setpoints.position[idx]
    lat, lon, h = pymap3d.enu2geodetic(p[:, 0], p[:, 1], p[:, 2], home.lat, home.lon, home.alt,
                                       ell=pymap3d.Ellipsoid.from_name("wgs84"), deg=True)
    yaw = np.degrees(yaw_enu_to_ned(setpoints.yaw[idx])) % 360.0
    wps = [_Waypoint(float(a), float(b), float(c) - home.alt, float(y))
           for a, b, c, y in zip(np.atleast_1d(lat), np.atleast_1d(lon), np.atleast_1d(h), yaw, strict=True)]
    if wps[0].alt <= 0:
        raise InputError("mission", "start altitude", wps[0].alt,
                         "the trajectory must start above the home altitude for a take-off (z > 0 m)")
    return idx, wps


def _after_climb(idx: np.ndarray, setpoints: Setpoints, scene: apf.Scene) -> np.ndarray:
    """The kept samples from the top of a low start's vertical climb on (all of them otherwise).

    The take-off item flies the climb (PX4 climbs vertically to the take-off altitude, and to at least its parameter
    ``MIS_TAKEOFF_ALT``, 2.5 m by default), so the mission starts at the first sample that reaches the take-off
    point's height (:attr:`apf.Scene.takeoff_point`): a first waypoint at the low start would send the vehicle back
    down to it after the take-off."""
    if not scene.low_start:
        return idx
    top = float(scene.takeoff_point[-1]) - apf.TOLERANCE_M
    k = int(np.argmax(setpoints.position[:, -1] >= top))
    if setpoints.position[k, -1] < top:
        return idx
    return np.concatenate([[k], idx[idx > k]])


def _mean_speed(sp: Setpoints) -> float:
    return apf.path_length(sp.position) / sp.duration if sp.duration > 0 else 0.0


def _check_end(end: Any) -> MissionEnd:
    if end not in MISSION_ENDS:
        raise InputError("mission", "end", end, f"expected one of {', '.join(MISSION_ENDS)} (return to launch, land "
                         "at the last waypoint, or nothing)")
    checked: MissionEnd = end
    return checked


@dataclass(frozen=True)
class MissionOptions:
    """How a mission is built from the setpoints (:func:`write_qgc_plan`, :func:`write_wpl`); ``end`` is checked
    at construction (:class:`~optplan.errors.InputError`), ``tolerance_m`` when the mission is written."""

    end: MissionEnd = "rtl"
    """The last item: ``"rtl"`` return to launch (default), ``"land"`` land at the last waypoint, or ``"none"``
    (hold there)."""
    tolerance_m: float = 0.1
    """Decimation tolerance, m (see :func:`decimate`; with a scene, the first of a refinement, see
    :func:`clear_decimation`)."""
    acceptance_radius_m: float = 0.5
    """Waypoint acceptance radius (param 2 of each waypoint), m."""
    rtl_alt_m: float | None = None
    """With ``end="rtl"``: the ``RTL_RETURN_ALT`` (m above home) the vehicle will have, which the end is checked
    with (and which must be set on it: a mission cannot); ``None``: PX4's default, 60 m."""

    def __post_init__(self) -> None:
        _check_end(self.end)
        alt = self.rtl_alt_m
        if alt is not None:
            lo, hi = RTL_ALT_RANGE_M
            if isinstance(alt, bool) or not isinstance(alt, int | float) or not (math.isfinite(alt)
                                                                                   and lo <= alt <= hi):
                raise InputError("mission", "rtl_alt_m", alt, f"RTL_RETURN_ALT must be a number of metres in "
                                 f"{lo:g}..{hi:g} (PX4's range)")
            if self.end != "rtl":
                raise InputError("mission", "rtl_alt_m", alt, f"only used with end rtl (the end is {self.end})")


def _options(options: MissionOptions | None) -> MissionOptions:
    """The options given, or the defaults for ``None``."""
    if options is None:
        return MissionOptions()
    if not isinstance(options, MissionOptions):
        raise InputError("mission", "options", options, "expected MissionOptions (end, tolerance_m, "
                         "acceptance_radius_m) or None")
    return options


def write_qgc_plan(setpoints: Setpoints, path: str | Path, home: Home | Sequence[float], vehicle: Any = None, *,
                   scene: apf.Scene | None = None,
                   actions: Mapping[int, Sequence[tuple[int, Sequence[float | None]]]] | None = None,
                   options: MissionOptions | None = None) -> Path:
    """Write a QGroundControl ``.plan`` mission (PX4 firmware, multirotor).

    Parameters
    ----------
    setpoints : Setpoints
    path : str or Path
        Destination file (folder must exist); written atomically after the limits are checked.
    home : Home or (lat, lon, alt)
        Geodetic position of the ENU origin (degrees, m); ``plannedHomePosition``.
    vehicle
        Limits to check (see :func:`check_setpoints`).
    scene : apf.Scene, optional
        Obstacles the straight legs between waypoints must clear by ``scene.clearance`` (the decimation is refined
        until they do; see :func:`clear_decimation`). ``None``: not checked.
    actions : mapping, optional
        ``{sample index: [(command, params), ...]}``: each sample becomes a waypoint, followed by these commands
        (MAV_CMD ``DO_*`` items, frame ``MAV_FRAME_MISSION``, seven params, ``None`` for NaN), which PX4 runs when
        it reaches that waypoint: a camera trigger, a gimbal pitch. An index inside a low start's climb (flown by
        the take-off) acts at the first waypoint.
    options : MissionOptions, optional
        How the mission ends (``end``: return to launch by default), the decimation tolerance (``tolerance_m``,
        0.1 m) and the waypoints' acceptance radius (``acceptance_radius_m``, 0.5 m); ``None``: the defaults.

    Raises
    ------
    SetpointLimitError, InputError
    MissionClearanceError
        With ``scene``: a leg breaks the clearance even through every sample. Nothing is written.
    MissionEndError
        With ``scene``: the end (return to launch or landing, :func:`check_mission_end`) breaks the scene's rule or
        cannot be checked against it. Nothing is written.
    """
    options = _options(options)
    check_setpoints(setpoints, vehicle)
    home = Home.of(home)
    actions = dict(actions or {})
    idx, wps = mission_waypoints(setpoints, home, options.tolerance_m, scene, sorted(actions))
    ending = None if scene is None else check_mission_end(setpoints.position, scene, options)
    # an action before the first waypoint (in a take-off's climb) goes with it
    at: dict[int, list[tuple[int, Sequence[float | None]]]] = {}
    for k in sorted(actions):
        at.setdefault(int(idx[min(int(np.searchsorted(idx, k)), len(idx) - 1)]), []).extend(actions[k])
    first, last = wps[0], wps[-1]
    items = [{"type": "SimpleItem", "command": MAV_CMD_NAV_TAKEOFF, "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
              "params": [0, 0, 0, None, first.lat, first.lon, first.alt], "autoContinue": True, "doJumpId": 1}]
    for k, wp in zip(idx, wps, strict=True):
        items.append({"type": "SimpleItem", "command": MAV_CMD_NAV_WAYPOINT, "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
                      "params": [0, float(options.acceptance_radius_m), 0, wp.yaw_deg, wp.lat, wp.lon, wp.alt],
                      "autoContinue": True, "doJumpId": len(items) + 1})
        for command, params in at.get(int(k), ()):
            items.append({"type": "SimpleItem", "command": int(command), "frame": MAV_FRAME_MISSION,
                          "params": [None if p is None else float(p) for p in params], "autoContinue": True,
                          "doJumpId": len(items) + 1})
    if options.end == "rtl":
        items.append({"type": "SimpleItem", "command": MAV_CMD_NAV_RETURN_TO_LAUNCH, "frame": MAV_FRAME_MISSION,
                      "params": [0, 0, 0, 0, 0, 0, 0], "autoContinue": True, "doJumpId": len(items) + 1})
    elif options.end == "land":
        items.append({"type": "SimpleItem", "command": MAV_CMD_NAV_LAND, "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
                      "params": [0, 0, 0, last.yaw_deg, last.lat, last.lon, 0], "autoContinue": True,
                      "doJumpId": len(items) + 1})
    speed = round(_mean_speed(setpoints), 3)
    doc = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
           "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": speed,
                       "hoverSpeed": speed, "plannedHomePosition": [home.lat, home.lon, home.alt], "items": items},
           "geoFence": {"version": 2, "polygons": [], "circles": []},
           "rallyPoints": {"version": 2, "points": []}}
    if ending is not None:          # QGroundControl reads the keys above and ignores this one
        doc["optplan"] = {"end": ending.summary, "vehicle_parameters": ending.parameters,
                          "note": ("set these parameters on the vehicle before flying: a mission cannot set them, "
                                   "and the end was checked with them") if ending.parameters else ""}
    return atomic_write(path, lambda f: json.dump(doc, f, indent=2))


_WplRow = tuple[int, int, int, tuple[float, float, float, float], float, float, float]
"""A row of :func:`write_wpl`: current, frame, command, param1..4, latitude, longitude, altitude."""


def write_wpl(setpoints: Setpoints, path: str | Path, home: Home | Sequence[float], vehicle: Any = None, *,
              scene: apf.Scene | None = None, options: MissionOptions | None = None) -> Path:
    """Write the mission of :func:`write_qgc_plan` as ArduPilot's ``QGC WPL 110`` text.

    Line 0 is home (frame 0, absolute altitude); then the take-off and the waypoints (frame 3), then the
    ``options.end`` item (return to launch: frame 2, no parameters; land: frame 3 at the last waypoint). Columns,
    tab separated: index, current, frame, command, param1..4, latitude, longitude, altitude, autocontinue.
    Parameters (``scene`` and ``options`` included; no ``actions``) and errors as :func:`write_qgc_plan`.
    """
    options = _options(options)
    check_setpoints(setpoints, vehicle)
    home = Home.of(home)
    _, wps = mission_waypoints(setpoints, home, options.tolerance_m, scene)
    if scene is not None:
        check_mission_end(setpoints.position, scene, options)
    rows: list[_WplRow] = [
        (1, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), home.lat, home.lon, home.alt),
        (0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0), wps[0].lat, wps[0].lon, wps[0].alt)]
    radius = options.acceptance_radius_m
    rows += [(0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT, (0, radius, 0, wp.yaw_deg), wp.lat, wp.lon,
              wp.alt) for wp in wps]
    last = wps[-1]
    if options.end == "rtl":
        rows.append((0, MAV_FRAME_MISSION, MAV_CMD_NAV_RETURN_TO_LAUNCH, (0, 0, 0, 0), 0.0, 0.0, 0.0))
    elif options.end == "land":
        rows.append((0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_LAND, (0, 0, 0, last.yaw_deg), last.lat, last.lon,
                     0.0))
    lines = ["QGC WPL 110"]
    for i, (current, frame, cmd, params, lat, lon, alt) in enumerate(rows):
        fields = [str(i), str(current), str(frame), str(cmd), *(f"{float(p):.6f}" for p in params),
                  f"{lat:.10f}", f"{lon:.10f}", f"{alt:.6f}", "1"]
        lines.append("\t".join(fields))
    return atomic_write(path, lambda f: f.write("\n".join(lines) + "\n"))


# ------------------------------------------------------------------------------------------------ the mission's end

RTL_RETURN_ALT_M = 60.0
"""PX4's ``RTL_RETURN_ALT`` default, m above home."""
RTL_ALT_RANGE_M = (0.0, 150.0)
"""The values PX4 accepts for ``RTL_RETURN_ALT``, m."""
NAV_ACC_RAD_M = 10.0
"""PX4's ``NAV_ACC_RAD`` default, m: within it of home RTL returns at twice its distance; beyond it at no less than
twice this."""
RTL_MIN_DIST_M = 10.0
"""PX4's ``RTL_MIN_DIST`` default, m: within it of home the return altitude follows the cone ``RTL_CONE_ANG``."""
RTL_CONE_ANG_DEG = 45.0
"""PX4's ``RTL_CONE_ANG`` default, degrees (half-angle of the cone over home)."""


class MissionEndError(OptplanError, ValueError):
    """The mission's end (return to launch, or the landing) may not be flown in the scene, or cannot be checked
    against it (a climb beyond its bounds); raised before anything is written. ``exit_code`` 2, as for unsafe
    setpoints."""


def rtl_return_altitude(distance_m: float, altitude_m: float, return_alt_m: float = RTL_RETURN_ALT_M) -> float:
    """The altitude above home (m) PX4's RTL climbs to before flying home, for a multicopter (navigator
    ``RTL::calculate_return_alt_from_cone_half_angle``, PX4 v1.14-1.16), with ``NAV_ACC_RAD``, ``RTL_MIN_DIST``
    and ``RTL_CONE_ANG`` at their defaults (:data:`NAV_ACC_RAD_M`, :data:`RTL_MIN_DIST_M`,
    :data:`RTL_CONE_ANG_DEG`).

    Within ``NAV_ACC_RAD`` of home (horizontally, ``distance_m``) twice that distance; beyond it ``return_alt_m``
    (``RTL_RETURN_ALT``; within ``RTL_MIN_DIST`` capped by the cone), and no less than ``2 NAV_ACC_RAD``; never
    below ``altitude_m``, the vehicle's altitude above home (PX4 keeps a higher one).
    """
    if distance_m <= NAV_ACC_RAD_M:
        target = 2.0 * distance_m
    else:
        target = return_alt_m
        if distance_m <= RTL_MIN_DIST_M:
            target = min(target, distance_m / math.tan(math.radians(RTL_CONE_ANG_DEG)))
        target = max(target, 2.0 * NAV_ACC_RAD_M)
    return max(target, altitude_m)


@dataclass(frozen=True)
class EndCheck:
    """The mission's end as PX4 flies it, checked (:func:`check_mission_end`)."""

    end: MissionEnd
    """``"rtl"``, ``"land"`` or ``"none"``."""
    path: np.ndarray
    """The polyline flown after the last waypoint, ENU, m, shape ``(k, 3)`` (the last waypoint first)."""
    summary: str
    """One sentence: what is flown and that it was checked."""
    parameters: dict[str, float]
    """Vehicle parameters the check assumed that a mission cannot set (``{"RTL_RETURN_ALT": m}`` for an RTL)."""


def _end_error(what: str, problem: str, advice: str) -> MissionEndError:
    return MissionEndError(f"the mission's end ({what}) {problem}; {advice}; nothing was written")


def _where(scene: apf.Scene, path: np.ndarray) -> str | None:
    """Why the polyline ``path`` (3-D, its degenerate legs dropped) breaks the judge's rule in ``scene``, or
    ``None``."""
    from optplan.setpoints.flyable import scene_violation

    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
    path = path[keep]
    if len(path) < 2:
        return None
    if scene.dimension == 2:            # the columns of a 2-D scene: its x-y, at its altitude
        path = np.column_stack([path[:, :2], np.full(len(path), scene.altitude)])
    found = scene_violation(path, scene)
    return None if found is None else found[1]


def _touchdown(scene: apf.Scene, p: np.ndarray) -> float:
    """The height (m) where a vertical descent from ``p`` meets the ground: the floor of the bounds, or the
    terrain (by bisection on its exact distance along the descent, to 1 mm)."""
    floor = float(scene.bounds_min[2])
    ground = scene.geometry.ground
    below = np.array([p[0], p[1], floor])
    if not ground or ground.segment_distance(p[None], below[None])[0] > 0:
        return floor
    lo, hi = floor, float(p[2])             # the descent to lo reaches the ground, to hi not
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        if ground.segment_distance(p[None], np.array([[p[0], p[1], mid]]))[0] > 0:
            hi = mid
        else:
            lo = mid
    return hi


def _check_landing(scene: apf.Scene, last: np.ndarray) -> EndCheck:
    """PX4's land at the last waypoint: straight down to the ground there; every obstacle but the ground kept at
    the clearance on the way (a box below the waypoint is landed into, and refused)."""
    what = "land at the last waypoint"
    if scene.dimension == 2:           # the columns stand on the ground: the x-y point keeps them all the way down
        return EndCheck("land", np.array([last, [last[0], last[1], 0.0]]), f"{what}: straight down at x-y "
                        f"{np.round(last[:2], 3).tolist()} m, clear of the scene's columns", {})
    z = _touchdown(scene, last)
    ground = np.array([last[0], last[1], z])
    others = [o for o in scene.obstacles if not type(o).ground]
    if others and np.linalg.norm(ground - last) > 1e-9:
        from apf.obstacles import ObstacleSet

        dist = float(ObstacleSet(others, 3).segment_distance(last[None], ground[None])[0])
        if dist < scene.clearance - apf.TOLERANCE_M:
            near = "goes into an obstacle" if dist < 0 else f"comes {dist:.3f} m from an obstacle"
            raise _end_error(what, f"descends from {np.round(last, 3).tolist()} m to the ground at z = {z:.3f} m and "
                             f"{near}, below the scene {scene.name!r}'s clearance {scene.clearance} m",
                             "re-plan the goal clear of what is below and beside it, or give --end none (the vehicle "
                             "holds at the last waypoint)")
    return EndCheck("land", np.array([last, ground]), f"{what}: straight down from z = {last[2]:.2f} m to the "
                    f"ground at z = {z:.2f} m, checked against the scene {scene.name!r}", {})


def _ceiling(scene: apf.Scene) -> tuple[float, str]:
    """The highest z (m) the scene describes, and a phrase saying where that is."""
    if scene.dimension == 2:
        return scene.altitude + 1e-3, (f"above the 2-D scene {scene.name!r}'s altitude {scene.altitude:g} m, the only "
                                       "height it describes")
    return float(scene.bounds_max[2]) + apf.TOLERANCE_M, (f"above the scene {scene.name!r}'s bounds (z up to "
                                                          f"{scene.bounds_max[2]:g} m)")


def _check_rtl(scene: apf.Scene, positions: np.ndarray, return_alt_m: float | None) -> EndCheck:
    """PX4's return to launch from the last waypoint (the module notes): the climb there to the return altitude,
    the straight way home at it, the descent at home to the take-off's altitude (below it the take-off, unjudged
    like the take-off itself)."""
    alt = RTL_RETURN_ALT_M if return_alt_m is None else float(return_alt_m)
    given = "" if return_alt_m is None else " as given with --rtl-alt"
    what = f"return to launch with RTL_RETURN_ALT = {alt:g} m{given}"
    last, home = positions[-1], positions[0]
    distance = float(np.hypot(*(last[:2] - home[:2])))
    z_top = rtl_return_altitude(distance, float(last[2]), alt)      # altitudes above home: ENU z (see the notes)
    path = np.array([last, [last[0], last[1], z_top], [home[0], home[1], z_top],
                     [home[0], home[1], min(z_top, float(home[2]))]])
    ceiling, where = _ceiling(scene)
    inside = path[:2].copy()
    inside[1, 2] = min(z_top, ceiling)
    broken = _where(scene, inside)
    if broken is not None:
        lo, hi = 0.0, 1.0                   # how far up the climb keeps the rule: to 1 mm
        while (hi - lo) * (inside[1, 2] - last[2]) > 1e-3:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _where(scene, inside[:1] + [[0.0, 0.0, 0.0], [0.0, 0.0, mid]] * (
                inside[1] - inside[0])) is None else (lo, mid)
        raise _end_error(what, f"climbs at the last waypoint {np.round(last, 3).tolist()} m to {z_top:.1f} m above "
                         f"home and breaks the scene's rule from z = {last[2] + lo * (inside[1, 2] - last[2]):.2f} m "
                         f"up: {broken}", "give --end land (lands at the last waypoint) or re-plan the goal clear of "
                         "what is above it")
    if z_top > ceiling:
        lowest = rtl_return_altitude(distance, float(last[2]), 0.0)
        if lowest <= ceiling:
            hint = (f"give --end land (lands at the last waypoint), or --rtl-alt M with M at most {ceiling:.1f} m "
                    "(and set RTL_RETURN_ALT to M on the vehicle: a mission cannot)")
        else:
            hint = (f"give --end land (lands at the last waypoint): {distance:.1f} m from home PX4 returns at least "
                    f"{lowest:.1f} m above it whatever RTL_RETURN_ALT (twice the distance within NAV_ACC_RAD = "
                    f"{NAV_ACC_RAD_M:g} m, at least {2 * NAV_ACC_RAD_M:g} m beyond it)")
        raise _end_error(what, f"climbs at the last waypoint to {z_top:.1f} m above home, {where}: that climb and "
                         "the way home at that altitude cannot be checked against the scene", hint)
    broken = _where(scene, path)
    if broken is not None:
        raise _end_error(what, f"climbs to {z_top:.1f} m above home at the last waypoint, flies straight home and "
                         f"descends, and on the way {broken}", "give --end land (lands at the last waypoint)")
    if distance < 0.05 and z_top - last[2] < 0.05:
        flown = "the last waypoint is home (within 5 cm): PX4 lands there"
    else:
        flown = (f"climbs at the last waypoint to {z_top:.2f} m above home, flies {distance:.1f} m straight home at "
                 "it and descends")
    return EndCheck("rtl", path, f"{what}: {flown}, checked against the scene {scene.name!r}", {"RTL_RETURN_ALT": alt})


def check_mission_end(positions: np.ndarray, scene: apf.Scene, options: MissionOptions | None = None) -> EndCheck:
    """Check what PX4 flies after the mission's last waypoint, as the legs are checked (the judge,
    :func:`optplan.setpoints.flyable.scene_violation`: bounds, ground, exact clearance).

    - ``"rtl"`` (return to launch): PX4 climbs vertically at the last waypoint to its return altitude
      (:func:`rtl_return_altitude`: ``RTL_RETURN_ALT``, 60 m above home by default, ``options.rtl_alt_m`` when
      given; a vehicle already higher keeps its altitude), flies straight home (the take-off point, the first
      position's x-y) at that altitude, and descends there. Altitudes above home are taken as the mission takes
      its waypoints' (ENU z: home at the ENU origin's height). A climb beyond what the scene describes (its
      bounds; a 2-D scene's altitude) cannot be checked and is refused, saying which of ``--end land`` and
      ``--rtl-alt`` would help. The descent at home is judged down to the take-off's altitude; below it the
      vehicle retraces the take-off, unjudged as the take-off is.
    - ``"land"``: PX4 descends vertically at the last waypoint to the ground below it (the floor of the bounds, or
      the terrain), keeping the clearance from every obstacle but the ground on the way (a 2-D scene's columns
      stand on the ground, so its x-y point keeps them).
    - ``"none"``: the vehicle holds at the last waypoint; nothing more is flown.

    Parameters
    ----------
    positions : numpy.ndarray
        The setpoints' positions, ENU, m, shape ``(n, 3)`` (the first one the take-off point, the last one the
        last waypoint).
    scene : apf.Scene
    options : MissionOptions, optional
        ``end`` and ``rtl_alt_m``; ``None``: the defaults (return to launch, ``RTL_RETURN_ALT`` 60 m).

    Raises
    ------
    MissionEndError
        The end breaks the scene's rule, or cannot be checked; the message says where and what to do.
    """
    options = _options(options)
    p = np.atleast_2d(np.asarray(positions, dtype=float))
    if options.end == "land":
        return _check_landing(scene, p[-1])
    if options.end == "rtl":
        return _check_rtl(scene, p, options.rtl_alt_m)
    return EndCheck("none", p[-1:], "none: the vehicle holds at the last waypoint", {})
