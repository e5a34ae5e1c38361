"""``optplan export``: write a plan's setpoints as CSV, JSON, a MAVLink .tlog, a QGroundControl .plan or
ArduPilot ``QGC WPL 110`` text.

What is written is what will be flown, so it is checked as ``optplan plan`` checks it
(:func:`optplan.setpoints.check_flyable`) against the scene: ``--scene FILE``, else the one an output folder's
``summary.json`` records. An output folder gives its own ``setpoints.csv`` (yaw included); ``--rate`` or ``--yaw``
re-sample its trajectory instead. A mission (``plan``, ``wpl``) is flown as straight legs between decimated
waypoints, so its legs are checked too (the decimation refined until they keep the clearance, see
:func:`optplan.setpoints.mission.clear_decimation`); it starts with a take-off and ends as ``--end`` says, and that
end is checked like the legs (:func:`optplan.setpoints.mission.check_mission_end`: PX4's return to launch climbs to
``RTL_RETURN_ALT``, 60 m above home unless ``--rtl-alt`` says what the vehicle is set to, then flies home; a landing
descends at the last waypoint). A view (``kml``, ``kmz``: Google Earth, :mod:`optplan.setpoints.kml`) draws the same
checked setpoints, and a survey folder's photos (its ``photos.csv``, checked against them) and target.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import apf
from optplan.cli.common import check_rate, parse_vector
from optplan.errors import InputError
from optplan.folder import open_plan_folder
from optplan.setpoints import Home, Setpoints, YawSettings, check_flyable, sample_setpoints
from optplan.setpoints.formats import FORMATS, Export, format_for
from optplan.setpoints.mission import (
    MISSION_ENDS,
    MissionOptions,
    check_mission_end,
    mission_waypoints,
)
from optplan.trajectory import Trajectory

__all__ = ["register", "add_trajectory_arguments", "setpoints_from_args", "checked_setpoints", "check_options",
           "traj_scene"]

_FLOAT_OPTIONS = ("rate", "fixed_yaw", "preroll", "start_delay", "hold", "wait_heartbeat", "ack_timeout",
                  "max_start_distance", "position_timeout", "takeoff_speed", "rtl_alt")
_VECTOR_OPTIONS = ("look_at", "home")


def add_trajectory_arguments(p: argparse.ArgumentParser) -> None:
    """TRAJ and the sampling options shared by ``export`` and ``stream``."""
    p.add_argument("trajectory", metavar="TRAJ", help="an `optplan plan` output folder (its setpoints.csv is sent, "
                   "yaw included), or a trajectory.json to sample")
    p.add_argument("--rate", type=float, default=None, metavar="HZ", help="re-sample the trajectory at this rate, "
                   "Hz (default: a folder's own setpoints; 50 for a trajectory.json)")
    p.add_argument("--yaw", choices=("velocity", "fixed", "look-at"), default=None, type=str.lower,
                   help="re-sample with this yaw mode (default: a folder's own setpoints; velocity for a "
                   "trajectory.json: the direction of travel ahead)")
    p.add_argument("--look-at", metavar="X,Y[,Z]", help="target for --yaw look-at, m ENU")
    p.add_argument("--fixed-yaw", type=float, default=None, metavar="DEG",
                   help="heading for --yaw fixed, degrees from east, counter-clockwise (default 0)")
    p.add_argument("--vehicle", metavar="NAME|FILE", help="vehicle profile whose limits are checked "
                   "(px4-default, intel-aero or a YAML file; default: the plan's, from the output folder's "
                   "summary.json, else px4-default)")
    p.add_argument("--scene", metavar="FILE", help="scene what is sent is checked against (its obstacles, "
                   "clearance and bounds; a mission's straight legs too); default: the scene of an `optplan plan` "
                   "output folder's summary.json; required for a trajectory.json")


def check_options(args: argparse.Namespace) -> None:
    """Refuse, before anything is loaded, a non-finite number in any option of ``export`` or ``stream`` (NaN and
    inf parse as floats), a rate <= 0, and ``--look-at`` or ``--fixed-yaw`` without their ``--yaw`` mode."""
    for key in _FLOAT_OPTIONS:
        value = getattr(args, key, None)
        if value is not None and not math.isfinite(value):
            raise InputError("command line", "--" + key.replace("_", "-"), value, "must be a finite number")
    if args.rate is not None:
        check_rate(args.rate)
    for key in _VECTOR_OPTIONS:
        text = getattr(args, key, None)
        option = "--" + key.replace("_", "-")
        if text and not all(math.isfinite(v) for v in parse_vector(text, option)):
            raise InputError("command line", option, text, "every number must be finite")
    if args.look_at and args.yaw != "look-at":
        raise InputError("command line", "--look-at", args.look_at, "only used with --yaw look-at")
    if args.yaw == "look-at" and not args.look_at:
        raise InputError("command line", "--yaw", args.yaw, "needs a target: --look-at X,Y[,Z]")
    if args.fixed_yaw is not None and args.yaw != "fixed":
        raise InputError("command line", "--fixed-yaw", args.fixed_yaw, "only used with --yaw fixed")


def _resampling(args: argparse.Namespace) -> bool:
    return args.rate is not None or args.yaw is not None


def setpoints_from_args(args: argparse.Namespace) -> Setpoints:
    """The setpoints TRAJ stands for (the options already checked, :func:`check_options`).

    An output folder gives its own ``setpoints.csv``, yaw included (what ``optplan plan`` made and checked), unless
    ``--rate`` or ``--yaw`` ask to re-sample its trajectory; a ``trajectory.json`` is sampled with the options.
    ``args.yaw`` and ``args.setpoints_source`` are set to what was used, for the messages.
    """
    path = Path(args.trajectory)
    if path.is_dir():
        folder = open_plan_folder(path)
        if not _resampling(args):
            args.yaw = folder.yaw.get("mode", "?")
            args.setpoints_source = f"{path / 'setpoints.csv'} as planned"
            return folder.setpoints(args.vehicle)
        trajectory, vehicle = folder.trajectory(), folder.vehicle(args.vehicle)
        args.setpoints_source = f"{path / 'trajectory.json'} re-sampled (not the folder's setpoints.csv)"
    elif path.is_file():
        trajectory, vehicle = Trajectory.load(path), args.vehicle
        args.setpoints_source = f"{path} sampled"
    else:
        raise InputError("command line", "TRAJ", args.trajectory, "no such file or folder")
    args.yaw = args.yaw or "velocity"
    target = parse_vector(args.look_at, "--look-at") if args.look_at else None
    yaw = YawSettings(mode=args.yaw, target=tuple(target) if target else None,
                      fixed_yaw_rad=math.radians(args.fixed_yaw or 0.0))
    return sample_setpoints(trajectory, args.rate or 50.0, yaw, vehicle=vehicle)


def checked_setpoints(args: argparse.Namespace) -> tuple[Setpoints, apf.Scene]:
    """The setpoints TRAJ stands for (:func:`setpoints_from_args`) and the scene they were checked in: the same
    check ``optplan plan`` makes (:func:`optplan.setpoints.check_flyable`: limits, jumps between samples, bounds,
    clearance), wherever the setpoints came from; the options are checked first (:func:`check_options`)."""
    check_options(args)
    scene = traj_scene(args)
    setpoints = setpoints_from_args(args)
    check_flyable(setpoints, scene)
    return setpoints, scene


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("export", help="write setpoints: csv, json, MAVLink tlog, QGroundControl plan, WPL, KML/KMZ",
                       description="Sample a trajectory into setpoints, check them against the vehicle limits and "
                       "write one file (completely or not at all).")
    add_trajectory_arguments(p)
    p.add_argument("--format", choices=FORMATS.names, type=FORMATS.canonical,
                   help="output format (default: from the --out suffix: .csv .json .tlog .plan .waypoints/.txt "
                   ".kml .kmz)")
    p.add_argument("--out", required=True, metavar="FILE", help="output file")
    p.add_argument("--home", metavar="LAT,LON,ALT", help="geodetic position of the ENU origin (WGS84: latitude, "
                   "longitude in degrees, altitude in m) for plan, wpl, kml and kmz; default: the scene's origin")
    p.add_argument("--end", choices=MISSION_ENDS, default="rtl", type=str.lower,
                   help="last mission item (plan, wpl): rtl returns "
                   "to launch (default), land lands at the last waypoint, none holds there; checked against the "
                   "scene like the legs (RTL's climb to its return altitude and the way home; the landing's descent)")
    p.add_argument("--rtl-alt", type=float, default=None, metavar="M",
                   help="with --end rtl: the vehicle's RTL_RETURN_ALT, m above home (0..150; default PX4's 60), "
                   "which the return is checked with; a mission cannot set it: set it on the vehicle")
    p.set_defaults(func=_export)


def traj_scene(args: argparse.Namespace) -> apf.Scene:
    """The scene what TRAJ stands for is checked against: ``--scene``, else the scene recorded in the
    ``summary.json`` of the output folder TRAJ (:meth:`optplan.folder.PlanFolder.scene`); an :class:`InputError`
    when there is neither."""
    if args.scene:
        return apf.load_scene(args.scene)
    folder = Path(args.trajectory)
    if not folder.is_dir():
        raise InputError("command line", "--scene", None, "what is sent is checked against the scene's obstacles, "
                         "clearance and bounds, and a trajectory file carries no scene: give --scene FILE")
    return open_plan_folder(folder).scene()


def _export(args: argparse.Namespace) -> int:
    check_options(args)         # before --home is read
    out = Path(args.out)
    fmt = format_for(out, args.format)
    try:
        home = Home.of(parse_vector(args.home, "--home")) if args.home else None
    except InputError as e:
        raise InputError("command line", "--home", args.home, e.problem) from e
    home_from = "--home"
    mission, view = FORMATS[fmt].mission, FORMATS[fmt].view
    if args.rtl_alt is not None and not (mission and args.end == "rtl"):
        missions = " or ".join(n for n, f in FORMATS.items() if f.mission)
        raise InputError("command line", "--rtl-alt", args.rtl_alt, f"only used with --end rtl and a mission "
                         f"(--format {missions})")
    options = MissionOptions(end=args.end, rtl_alt_m=args.rtl_alt) if mission else None
    setpoints, scene = checked_setpoints(args)
    if home is None:
        home_from = f"the origin of the scene {scene.source}"
    home = Home.for_scene(scene, home)
    if (mission or view) and home is None:
        raise InputError("command line", "--home", None, f"--format {fmt} needs the home position: give "
                         f"--home LAT,LON,ALT (e.g. --home 47.3977,8.5456,488) or an origin in {scene.source}")
    checked = f"; checked against the scene {scene.name!r}"
    if mission:
        assert home is not None and options is not None     # a mission has both (above)
        kept, _, datum, legs = mission_waypoints(setpoints, home, options.tolerance_m, scene, end=options.end)
        assert legs is not None                             # with a scene
        ending = check_mission_end(setpoints.position[kept], scene, options, datum.ground_z)
        closest = (f"closest {legs.min_clearance_m:.3f} m >= clearance {legs.required_m:.3f} m"
                   if scene.obstacles else "it has no obstacles")
        checked += (f"; its {len(legs.indices) - 1} straight legs too: {closest}, waypoints decimated to "
                    f"{legs.tolerance_m:g} m")
    survey = None
    if view and Path(args.trajectory).is_dir():
        from optplan.photogrammetry.view import folder_view

        survey = folder_view(args.trajectory, scene, setpoints, home)
        checked += "" if survey is None else f"; its {len(survey.photos)} photos (photos.csv) on them"
    out.parent.mkdir(parents=True, exist_ok=True)
    FORMATS[fmt].write(Export(setpoints, scene, home, options, survey=survey), out)
    if mission:
        assert home is not None         # a mission always has one (above)
        lat, lon, alt = datum.planned_home
        print(f"origin lat {home.lat:.7f}, lon {home.lon:.7f}, alt {home.alt:g} m (from {home_from}); planned home "
              f"(the take-off point) lat {lat:.7f}, lon {lon:.7f}, alt {alt:.2f} m; {datum.describe(home)}; the "
              f"mission ends with {ending.summary}")
        if Path(args.trajectory).is_dir() and (Path(args.trajectory) / "mission.plan").is_file():
            print(f"note: this mission flies the survey's path without its camera and gimbal items; the survey's own "
                  f"mission, replayed as PX4 flies it, is {Path(args.trajectory) / 'mission.plan'} (with "
                  "vehicle.params)")
        for name, value in ending.parameters.items():
            if args.rtl_alt is None:
                print(f"the end was checked with PX4's default {name} = {value:g}: make sure the vehicle has it (a "
                      "mission cannot set it), or give --rtl-alt M for the value it has")
            else:
                print(f"set {name} = {value:g} on the vehicle before flying: a mission cannot set it, and the end was "
                      "checked with it")
    print(f"wrote {out} ({fmt}: {len(setpoints)} setpoints over {setpoints.duration:.2f} s at "
          f"{setpoints.rate_hz:g} Hz, yaw {args.yaw}: {args.setpoints_source}; within the {setpoints.vehicle.name} "
          f"limits{checked})")
    return 0
