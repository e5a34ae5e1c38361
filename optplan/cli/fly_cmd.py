"""``optplan fly OUTDIR``: fly a plan's setpoints (RotorPy's model and controller) in its scene and report the
flight.

What is flown is what ``optplan stream`` would send: the folder's ``setpoints.csv`` (positions, velocity and
acceleration feed-forward, yaw and yaw rate), checked first as ``export`` and ``stream`` check it
(:func:`optplan.setpoints.check_flyable`); the folder's ``trajectory.json`` is not flown. A bare trajectory file is
sampled as ``optplan plan`` samples it by default.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from apf import Scene
    from optplan.fly import FlightSettings
    from optplan.setpoints import Setpoints
    from optplan.trajectory import Trajectory
    from optplan.vehicle import VehicleProfile

__all__ = ["register", "add_flight_arguments", "flight_settings"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("fly", help="fly a plan's setpoints in simulation (RotorPy's model and SE3Control; the sim "
                       "extra) and check it")
    p.add_argument("trajectory", metavar="OUTDIR_OR_TRAJ",
                   help="an `optplan plan` output folder (its setpoints.csv is flown as `optplan stream` sends it: "
                   "positions, velocities, accelerations, yaw and yaw rate, in its scene; not its trajectory.json), "
                   "or a trajectory.json (sampled at 50 Hz with the default yaw; needs --scene)")
    p.add_argument("--scene", metavar="SCENE", help="scene file (YAML/JSON) or RotorPy world (JSON); default: the "
                   "scene recorded in the folder's summary.json")
    p.add_argument("--start", metavar="X,Y[,Z]", help="start position (RotorPy worlds only)")
    p.add_argument("--goal", metavar="X,Y[,Z]", help="goal position (RotorPy worlds only)")
    p.add_argument("--clearance", type=float, help="override the scene's clearance, metres")
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="vehicle profile: px4-default, intel-aero or a YAML file "
                        "(default: the plan's, else the scene's, else px4-default)")
    add_flight_arguments(p)
    p.add_argument("--plot", metavar="PNG", help="draw planned vs flown path and the tracking error")
    p.add_argument("--json", action="store_true", help="print the flight summary as JSON")
    p.set_defaults(func=_fly)


def add_flight_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the simulated flight shared by ``plan --fly`` and ``fly``."""
    p.add_argument("--tracking-bound", type=float, default=None, metavar="M",
                   help="stated tracking-error bound of the simulated controller, metres (default 0.10): the "
                   "flight fails beyond it, and clearance is judged at clearance - bound")
    p.add_argument("--aero", action="store_true",
                   help="frame and rotor drag on (RotorPy's model; SE3Control does not compensate it)")
    p.add_argument("--sim", default=None, metavar="NAME",
                   help="the simulator: casadi (default: RotorPy's model and SE3Control in CasADi, hundreds of times "
                   "faster than real time) or rotorpy (RotorPy's own loop, about real time)")


def check_flight_options(args: argparse.Namespace) -> None:
    """Refuse :func:`add_flight_arguments`' options without ``--fly``, and ``--fly`` without RotorPy."""
    import importlib.util

    from optplan.errors import InputError

    if (args.tracking_bound is not None or args.aero or args.sim is not None) and not args.fly:
        raise InputError("command line", "--tracking-bound/--aero/--sim",
                         args.tracking_bound or args.aero or args.sim, "only used with --fly")
    if args.fly and importlib.util.find_spec("rotorpy") is None:
        raise InputError("command line", "--fly", True, "needs the RotorPy simulator: pip install 'optplan[sim]'")


def flight_settings(args: argparse.Namespace) -> FlightSettings:
    """:class:`optplan.fly.FlightSettings` from :func:`add_flight_arguments`' options."""
    from optplan.fly import FlightSettings

    given = {"tracking_bound_m": args.tracking_bound, "simulator": args.sim}
    return FlightSettings(aero=args.aero, **{k: v for k, v in given.items() if v is not None})


def _load(args: argparse.Namespace) -> tuple[Trajectory | None, Setpoints | None, Scene, VehicleProfile | str | None]:
    """(trajectory or None, setpoints or None, scene, vehicle) for the command's TRAJ and options: a folder gives
    its setpoints (checked), a trajectory file the trajectory."""
    from apf import load_scene
    from optplan.cli.common import parse_vector
    from optplan.errors import InputError
    from optplan.folder import open_plan_folder
    from optplan.setpoints import check_flyable
    from optplan.trajectory import Trajectory

    path = Path(args.trajectory)
    start = parse_vector(args.start, "--start") if args.start else None
    goal = parse_vector(args.goal, "--goal") if args.goal else None
    override = args.scene or start or goal or args.clearance is not None
    if path.is_dir():
        folder = open_plan_folder(path)
        if args.scene:
            scene = load_scene(args.scene, start=start, goal=goal, clearance=args.clearance)
        elif override:
            raise InputError("command line", "--start/--goal/--clearance", args.trajectory,
                             "the folder's scene is flown as planned; give --scene to fly another one")
        else:
            scene = folder.scene()
        setpoints = folder.setpoints(args.vehicle)
        check_flyable(setpoints, scene)     # what `plan` checked, again: the files may have been edited
        return None, setpoints, scene, setpoints.vehicle
    if not path.is_file():
        raise InputError("command line", "OUTDIR_OR_TRAJ", args.trajectory, "no such file or folder")
    if not args.scene:
        raise InputError("command line", "--scene", None, "a trajectory.json carries no scene: give --scene FILE "
                         "(an `optplan plan` output folder brings its own)")
    return (Trajectory.load(path), None, load_scene(args.scene, start=start, goal=goal, clearance=args.clearance),
            args.vehicle)


def _fly(args: argparse.Namespace) -> int:
    from optplan.cli.common import stdout_to_stderr
    from optplan.fly import FlightStatus, fly, plot_flight

    trajectory, setpoints, scene, vehicle = _load(args)
    with stdout_to_stderr():
        result = fly(trajectory, scene, vehicle, flight_settings(args), setpoints=setpoints)
    if result.status is FlightStatus.NOT_INSTALLED:
        print(f"optplan fly: error: {result.reason}", file=sys.stderr)
        return 2
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    if args.plot:
        out = plot_flight(result, scene, args.plot)
        print(f"optplan fly: wrote {out}", file=sys.stderr)
    print(f"optplan fly: {'ok' if result.success else 'FAILED'}: {result.reason}; {result.simulator}: {result.exit}; "
          f"tracking error mean {result.tracking_error_mean_m:.3f} m, max {result.tracking_error_max_m:.3f} m "
          f"(bound {result.tracking_bound_m} m); clearance as flown {result.min_clearance_m:.3f} m "
          f"(required {scene.clearance} m, judged at {result.collision_margin_m:.3f} m); "
          f"peak speed {result.peak_speed_mps:.2f} m/s, tilt {result.peak_tilt_deg:.1f} deg, "
          f"thrust {result.peak_thrust:.2f}", file=sys.stderr)
    return 0 if result.success else 1
