"""``optplan export``: write a trajectory's setpoints as CSV, JSON, a MAVLink .tlog, a QGroundControl .plan or
ArduPilot ``QGC WPL 110`` text."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from optplan.cli.common import parse_vector
from optplan.errors import InputError
from optplan.setpoints import (
    Setpoints,
    YawSettings,
    sample_setpoints,
    write_qgc_plan,
    write_setpoints_csv,
    write_setpoints_json,
    write_tlog,
    write_wpl,
)
from optplan.trajectory import Trajectory

__all__ = ["register", "add_trajectory_arguments", "setpoints_from_args"]

FORMATS = ("csv", "json", "tlog", "plan", "wpl")
_SUFFIXES = {".csv": "csv", ".json": "json", ".tlog": "tlog", ".plan": "plan", ".waypoints": "wpl", ".txt": "wpl"}


def add_trajectory_arguments(p: argparse.ArgumentParser) -> None:
    """TRAJ and the sampling options shared by ``export`` and ``stream``."""
    p.add_argument("trajectory", metavar="TRAJ", help="a trajectory.json, or an `optplan plan` output folder")
    p.add_argument("--rate", type=float, default=50.0, metavar="HZ", help="setpoint rate, Hz (default 50)")
    p.add_argument("--yaw", choices=("velocity", "fixed", "look-at"), default="velocity",
                   help="yaw mode (default velocity: along the path, held while hovering)")
    p.add_argument("--look-at", metavar="X,Y[,Z]", help="target for --yaw look-at, m ENU")
    p.add_argument("--fixed-yaw", type=float, default=0.0, metavar="DEG",
                   help="heading for --yaw fixed, degrees from east, counter-clockwise (default 0)")
    p.add_argument("--vehicle", metavar="NAME|FILE", help="vehicle profile whose limits are checked "
                   "(px4-default, intel-aero or a YAML file; default: the plan's, from the output folder's "
                   "summary.json, else px4-default)")


def _trajectory(path_text: str) -> Trajectory:
    path = Path(path_text)
    if path.is_dir():
        path = path / "trajectory.json"
        if not path.is_file():
            raise InputError("command line", "TRAJ", path_text, "this folder holds no trajectory.json; run "
                             "`optplan plan SCENE --out DIR` first or give the file")
    return Trajectory.load(path)


def setpoints_from_args(args: argparse.Namespace) -> Setpoints:
    """Load TRAJ and sample it with the options of :func:`add_trajectory_arguments`."""
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise InputError("command line", "--rate", args.rate, "expected a rate > 0 Hz, e.g. 50")
    target = parse_vector(args.look_at, "--look-at") if args.look_at else None
    if target is not None and args.yaw != "look-at":
        raise InputError("command line", "--look-at", args.look_at, "only used with --yaw look-at")
    yaw = YawSettings(mode=args.yaw, target=tuple(target) if target else None,
                      fixed_yaw_rad=math.radians(args.fixed_yaw))
    return sample_setpoints(_trajectory(args.trajectory), args.rate, yaw, vehicle=_vehicle(args))


def _vehicle(args: argparse.Namespace) -> str | None:
    """``--vehicle``, else the vehicle an ``optplan plan`` output folder was planned for."""
    summary = Path(args.trajectory) / "summary.json"
    if args.vehicle or not summary.is_file():
        return args.vehicle
    import json

    from optplan.vehicle import BUILTIN_VEHICLES

    name = json.loads(summary.read_text()).get("vehicle")
    if name is None or name in BUILTIN_VEHICLES:
        return name
    raise InputError(str(summary), "vehicle", name, "was planned with a custom profile: give it with --vehicle FILE")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write setpoints: csv, json, MAVLink tlog, QGroundControl plan, WPL",
                       description="Sample a trajectory into setpoints, check them against the vehicle limits and "
                       "write one file (completely or not at all).")
    add_trajectory_arguments(p)
    p.add_argument("--format", choices=FORMATS, help="output format (default: from the --out suffix: .csv .json "
                   ".tlog .plan .waypoints/.txt)")
    p.add_argument("--out", required=True, metavar="FILE", help="output file")
    p.add_argument("--home", metavar="LAT,LON,ALT", help="geodetic position of the ENU origin (degrees, m); "
                   "required for plan and wpl")
    p.set_defaults(func=_export)


def _export(args: argparse.Namespace) -> int:
    out = Path(args.out)
    fmt = args.format or _SUFFIXES.get(out.suffix.lower())
    if fmt is None:
        raise InputError("command line", "--format", None, f"cannot tell the format from {out.name!r}; "
                         f"give --format {'|'.join(FORMATS)}")
    home = parse_vector(args.home, "--home") if args.home else None
    if fmt in ("plan", "wpl") and home is None:
        raise InputError("command line", "--home", None, f"--format {fmt} needs the home position, "
                         "e.g. --home 47.3977,8.5456,488")
    setpoints = setpoints_from_args(args)
    out.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "csv":
        write_setpoints_csv(setpoints, out)
    elif fmt == "json":
        write_setpoints_json(setpoints, out)
    elif fmt == "tlog":
        write_tlog(setpoints, out)
    elif fmt == "plan":
        write_qgc_plan(setpoints, out, home)
    else:
        write_wpl(setpoints, out, home)
    print(f"wrote {out} ({fmt}: {len(setpoints)} setpoints over {setpoints.duration:.2f} s at "
          f"{setpoints.rate_hz:g} Hz, yaw {args.yaw}, within the {setpoints.vehicle.name} limits)")
    return 0
