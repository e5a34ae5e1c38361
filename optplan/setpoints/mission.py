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
from optplan.errors import InputError
from optplan.setpoints.errors import MissionClearanceError
from optplan.setpoints.frames import yaw_enu_to_ned
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.sampling import Setpoints

__all__ = ["Home", "decimate", "LegCheck", "clear_decimation", "mission_waypoints", "write_qgc_plan", "write_wpl",
           "MissionOptions", "MissionEnd", "MISSION_ENDS", "MAV_CMD_NAV_TAKEOFF", "MAV_CMD_NAV_WAYPOINT",
           "MAV_CMD_NAV_RETURN_TO_LAUNCH", "MAV_CMD_NAV_LAND", "MAV_FRAME_GLOBAL_RELATIVE_ALT", "MAV_FRAME_MISSION",
           "HOME_ALT_RANGE_M"]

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

    def __post_init__(self):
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
    return end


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

    def __post_init__(self):
        _check_end(self.end)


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
    """
    options = _options(options)
    check_setpoints(setpoints, vehicle)
    home = Home.of(home)
    actions = dict(actions or {})
    idx, wps = mission_waypoints(setpoints, home, options.tolerance_m, scene, sorted(actions))
    at: dict[int, list] = {}     # an action before the first waypoint (in a take-off's climb) goes with it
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
    return atomic_write(path, lambda f: json.dump(doc, f, indent=2))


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
    rows = [(1, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0), home.lat, home.lon, home.alt),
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
