"""``optplan fly TRAJ_OR_OUTDIR --scene SCENE``: fly a trajectory in RotorPy and report the flight."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fly", help="fly a trajectory in the RotorPy simulator (the sim extra) and check it")
    p.add_argument("trajectory", metavar="TRAJ_OR_OUTDIR",
                   help="a trajectory.json, or an `optplan plan` output folder holding one")
    p.add_argument("--scene", required=True, metavar="SCENE", help="scene file (YAML/JSON) or RotorPy world (JSON)")
    p.add_argument("--start", metavar="X,Y[,Z]", help="start position (RotorPy worlds only)")
    p.add_argument("--goal", metavar="X,Y[,Z]", help="goal position (RotorPy worlds only)")
    p.add_argument("--clearance", type=float, help="override the scene's clearance, metres")
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="vehicle profile: px4-default, intel-aero or a YAML file "
                        "(default: the scene's, else px4-default)")
    p.add_argument("--tracking-bound", type=float, default=None, metavar="M",
                   help="stated tracking-error bound, metres (default 0.10): clearance is judged at clearance - bound")
    p.add_argument("--aero", action="store_true", help="let RotorPy compute drag (SE3Control does not compensate it)")
    p.add_argument("--plot", metavar="PNG", help="draw planned vs flown path and the tracking error")
    p.add_argument("--json", action="store_true", help="print the flight summary as JSON")
    p.set_defaults(func=_fly)


def _trajectory_file(arg: str) -> Path:
    from optplan.errors import InputError

    path = Path(arg)
    if path.is_dir():
        path = path / "trajectory.json"
        if not path.is_file():
            raise InputError("command line", "TRAJ_OR_OUTDIR", arg,
                             "the folder holds no trajectory.json (was `optplan plan` run with minimum snap?)")
    elif not path.is_file():
        raise InputError("command line", "TRAJ_OR_OUTDIR", arg, "no such file or folder")
    return path


def _setpoint_yaw(arg: str):
    """``(t, yaw)`` of an output folder's setpoints.csv (the heading PX4 is sent), or None for a bare file."""
    setpoints = Path(arg) / "setpoints.csv"
    if not setpoints.is_file():
        return None
    from optplan.setpoints import read_setpoints_csv

    sp = read_setpoints_csv(setpoints)
    return sp.t, sp.yaw


def _fly(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from apf import load_scene
    from optplan.cli.common import parse_vector
    from optplan.fly import FlightSettings, FlightStatus, fly, plot_flight
    from optplan.trajectory import Trajectory

    trajectory = Trajectory.load(_trajectory_file(args.trajectory))
    start = parse_vector(args.start, "--start") if args.start else None
    goal = parse_vector(args.goal, "--goal") if args.goal else None
    scene = load_scene(args.scene, start=start, goal=goal, clearance=args.clearance)
    settings = FlightSettings(aero=args.aero)
    if args.tracking_bound is not None:
        settings = replace(settings, tracking_bound_m=args.tracking_bound)
    result = fly(trajectory, scene, args.vehicle, settings, yaw_samples=_setpoint_yaw(args.trajectory))
    if result.status is FlightStatus.NOT_INSTALLED:
        print(f"optplan fly: error: {result.reason}", file=sys.stderr)
        return 2
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    if args.plot:
        out = plot_flight(result, scene, args.plot)
        print(f"optplan fly: wrote {out}", file=sys.stderr)
    print(f"optplan fly: {'ok' if result.success else 'FAILED'}: {result.reason}; RotorPy: {result.exit}; "
          f"tracking error mean {result.tracking_error_mean_m:.3f} m, max {result.tracking_error_max_m:.3f} m "
          f"(bound {result.tracking_bound_m} m); clearance as flown {result.min_clearance_m:.3f} m "
          f"(required {scene.clearance} m, judged at {result.collision_margin_m:.3f} m); "
          f"peak speed {result.peak_speed_mps:.2f} m/s, tilt {result.peak_tilt_deg:.1f} deg, "
          f"thrust {result.peak_thrust:.2f}", file=sys.stderr)
    return 0 if result.success else 1
