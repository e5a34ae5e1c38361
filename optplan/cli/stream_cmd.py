"""``optplan stream``: fly a trajectory in PX4 OFFBOARD mode by streaming its setpoints over MAVLink.

PX4 SITL's offboard MAVLink instance listens on UDP 14580 and sends to UDP 14540, where offboard programs listen.
The default ``--connect udpin:0.0.0.0:14540`` listens there and answers whoever sends; ``udpout:127.0.0.1:14580``
sends to PX4's port instead. Before streaming, the command waits for the autopilot's HEARTBEAT
(``--wait-heartbeat``) and fails naming the connection when none comes. The first setpoint is streamed for
``--preroll`` s, then OFFBOARD is requested and the setpoint held until its COMMAND_ACK (``--ack-timeout``); only
once OFFBOARD is accepted, and only with ``--arm``, the arm command follows, awaited the same way; the trajectory
starts ``--start-delay`` s after the last ACK. A refusal or a missing ACK holds the setpoint for ``--hold`` s,
then stops with an error (exit status 1; bad input is 2). With ``--wait-heartbeat 0`` and no autopilot heard by
then, the commands are sent open loop on the fixed schedule, with a warning.

Pre-flight, before any setpoint: the vehicle's LOCAL_POSITION_NED and EXTENDED_SYS_STATE are read (up to
``--position-timeout``); the stream is refused (exit 1, no OFFBOARD request, no arm) with no position, with a
vehicle not airborne, or farther than ``--max-start-distance`` from the first setpoint. ``--takeoff`` flies a
smooth ramp from the vehicle's position to the first setpoint instead, after the COMMAND_ACKs.

Refused at once (exit 2, the option and the value named) before anything is loaded: a setting outside its range
(:data:`~optplan.setpoints.stream_settings.SETTING_BOUNDS`, printed in ``--help``), a ``--connect`` that is not
``udpin|udpout|tcp|tcpin:HOST:PORT`` or a serial device path (pymavlink's log replays and executables are never
opened), ``--baud`` other than a serial baud rate or without a serial device. Then, with the setpoints: more held
setpoints than :data:`~optplan.setpoints.stream_settings.MAX_HELD_SETPOINTS`, a baud rate too slow for the setpoint
rate, a missing serial device or one that is not a character device, and a survey folder's ``photos.csv`` whose
rows are not photos of this flight (or a survey folder without it, unless ``--camera-command none``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path
from typing import TYPE_CHECKING

from optplan.cli.export_cmd import add_trajectory_arguments, check_options, checked_setpoints
from optplan.errors import InputError
from optplan.px4.parameters import TRIGGER_INTERFACES
from optplan.setpoints.stream_settings import (  # plain dataclasses: no pymavlink
    DEFAULT_BAUD,
    GIMBAL_PITCH_DEG,
    SERIAL_BAUDS,
    SETTING_BOUNDS,
    StreamSettings,
    check_held,
)

if TYPE_CHECKING:
    from apf._types import FloatArray
    from optplan.setpoints import CameraPlan, PreflightCheck, Setpoints, StreamEvent, StreamReport
    from optplan.setpoints.link import ConnectionSpec  # the module loads pymavlink

__all__ = ["register", "DEFAULT_CONNECT", "SETTING_OPTIONS"]

DEFAULT_CONNECT = "udpin:0.0.0.0:14540"
"""Listen where PX4 SITL's offboard MAVLink instance sends (it listens on 14580 and sends to 14540)."""

_DEFAULTS = {f.name: f.default for f in dataclasses.fields(StreamSettings)}
"""The one place of the stream's defaults: :class:`~optplan.setpoints.stream_settings.StreamSettings`."""

SETTING_OPTIONS = {
    # option: (StreamSettings field, metavar, help); the default and the type are the field's
    "--arm": ("arm", None, "arm the vehicle once PX4 has accepted OFFBOARD (never after a refused or unanswered "
              "OFFBOARD request)"),
    "--wait-heartbeat": ("wait_heartbeat_s", "S", "seconds to wait for the autopilot's HEARTBEAT before "
                         "streaming; error when none comes (default %(default)g; 0: do not wait)"),
    "--preroll": ("preroll_s", "S", "seconds of setpoints before the OFFBOARD request (PX4 wants more than 1; default "
                 "%(default)g)"),
    "--ack-timeout": ("ack_timeout_s", "S", "seconds to wait for each command's COMMAND_ACK, holding the first "
                      "setpoint; none: hold --hold seconds, then stop with an error (default %(default)g)"),
    "--start-delay": ("start_delay_s", "S", "seconds the first setpoint is still held after the last accepted "
                      "command (OFFBOARD, or arm) before the trajectory starts (default %(default)g)"),
    "--hold": ("hold_s", "S", "seconds the last setpoint is held (default %(default)g)"),
    "--max-start-distance": ("max_start_distance_m", "M", "farthest the vehicle may be from the first setpoint "
                             "before OFFBOARD, m (default %(default)g)"),
    "--position-timeout": ("position_timeout_s", "S", "seconds to wait for the vehicle's LOCAL_POSITION_NED (and "
                           "EXTENDED_SYS_STATE); none: refused (default %(default)g)"),
    "--takeoff": ("takeoff", None, "from the ground or away from the first setpoint: after the ACKs, climb to its "
                  "altitude, then move to it on a smooth ramp before the trajectory (a disarmed vehicle needs "
                  "--arm)"),
    "--takeoff-speed": ("takeoff_speed_m_s", "M/S", "peak speed of the --takeoff ramp, m/s (default %(default)g)"),
    "--target-system": ("target_system", "ID", "autopilot system id (default %(default)d)"),
    "--target-component": ("target_component", "ID", "autopilot component id (default %(default)d)"),
}
"""The options that set a :class:`~optplan.setpoints.stream_settings.StreamSettings` field (``--baud`` apart: it
is only for a serial device)."""

_OPTION_OF = {field: option for option, (field, _, _) in SETTING_OPTIONS.items()} | {"baud": "--baud"}


def _dest(option: str) -> str:
    return option[2:].replace("-", "_")


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("stream", help="stream setpoints to PX4 (OFFBOARD) over MAVLink",
                       description="Wait for the autopilot's HEARTBEAT, then send a heartbeat "
                       f"({_DEFAULTS['heartbeat_hz']:g} Hz) and the "
                       "first setpoint at the setpoint rate; after --preroll seconds ask for OFFBOARD "
                       "(MAV_CMD_DO_SET_MODE, custom main mode 6) and keep holding the first setpoint until its "
                       "COMMAND_ACK (up to --ack-timeout); only once OFFBOARD is accepted, and only with --arm, "
                       "arm (awaited the same way); the trajectory starts --start-delay seconds after the last "
                       "ACK, and the last setpoint is held for --hold at the end. A refusal or no ACK holds the "
                       "setpoint for --hold, then stops with an error (exit status 1; bad input 2); the stream never "
                       "disarms. Ctrl-C stops the stream. PX4 SITL's offboard MAVLink instance listens "
                       "on UDP 14580 and sends to UDP 14540, where offboard programs listen: the default "
                       f"{DEFAULT_CONNECT} listens there; udpout:127.0.0.1:14580 sends to PX4's port instead. With "
                       "--wait-heartbeat 0 and no autopilot heard before the OFFBOARD request, the commands go out "
                       "open loop on a fixed schedule (a warning says so). Pre-flight, before any setpoint, the "
                       "vehicle's LOCAL_POSITION_NED and EXTENDED_SYS_STATE are read: the stream is refused (exit "
                       "status 1, no OFFBOARD, no arm) without a position, with a vehicle not airborne, or farther "
                       "than --max-start-distance from the first setpoint; with --takeoff it climbs there first.")
    add_trajectory_arguments(p)
    p.add_argument("--connect", default=DEFAULT_CONNECT, metavar="URL",
                   help="udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or a serial device "
                   "(/dev/ttyACM0: a Pixhawk on USB; /dev/ttyUSB0: a telemetry radio; see --baud); default "
                   f"{DEFAULT_CONNECT}: listen where PX4 SITL's offboard instance sends; it listens on 14580, so "
                   "udpout:127.0.0.1:14580 also reaches it")
    p.add_argument("--dry-run", action="store_true", help="print the schedule and send nothing, wait for no "
                   "heartbeat: the commands and their COMMAND_ACK waits, the first and last setpoints and how many "
                   "messages go between them (times after a COMMAND_ACK wait come later by the wait)")
    p.add_argument("--all-messages", action="store_true", help="with --dry-run: print every message with its time, "
                   "each setpoint and heartbeat included (hundreds of lines)")
    p.add_argument("--baud", type=int, default=None, metavar="BAUD",
                   help=f"baud rate of a serial --connect (/dev/tty...): default {DEFAULT_BAUD}, a telemetry radio's; "
                   "115200 is usual for a Pixhawk's USB port (USB ignores it); one of "
                   f"{', '.join(map(str, SERIAL_BAUDS))}. The setpoint rate must fit: 50 Hz needs 57600")
    p.add_argument("--camera-command", choices=("digicam", "capture", "none"), default="digicam", type=str.lower,
                   help="for a survey folder (its photos.csv, checked: times within the setpoints and increasing, "
                   f"gimbal pitch in {GIMBAL_PITCH_DEG[0]:g}..{GIMBAL_PITCH_DEG[1]:g} degrees): how each photo is "
                   "taken at its time, with the gimbal pitched per pass: digicam (MAV_CMD_DO_DIGICAM_CONTROL to "
                   "PX4's camera trigger; default), capture (MAV_CMD_IMAGE_START_CAPTURE to a MAVLink camera) or none "
                   "(no camera commands: the only way to stream a survey folder without its photos.csv)")
    for option, (field, metavar, text) in SETTING_OPTIONS.items():
        default = _DEFAULTS[field]
        if isinstance(default, bool):   # a switch: off by default
            p.add_argument(option, dest=_dest(option), action="store_true", default=default, help=text)
        else:
            bound = SETTING_BOUNDS.get(field)
            p.add_argument(option, dest=_dest(option), type=type(default), default=default, metavar=metavar,
                           help=text + (f"; in {bound.text()}" if bound else "; 0..255"))
    p.set_defaults(func=_stream)


def _settings(args: argparse.Namespace) -> StreamSettings:
    """The stream settings the options give (no heartbeat wait in a dry run); a value out of its range is refused
    naming its option (:data:`~optplan.setpoints.stream_settings.SETTING_BOUNDS`)."""
    given = {field: getattr(args, _dest(option)) for option, (field, _, _) in SETTING_OPTIONS.items()}
    given["baud"] = DEFAULT_BAUD if getattr(args, "baud", None) is None else args.baud
    try:
        settings = StreamSettings(**given)
    except InputError as e:
        if e.key not in _OPTION_OF:
            raise
        raise InputError("command line", _OPTION_OF[e.key], e.value, e.problem) from None
    return dataclasses.replace(settings, wait_heartbeat_s=0.0) if args.dry_run else settings


def _connection(args: argparse.Namespace, spec: ConnectionSpec, settings: StreamSettings, rate_hz: float) -> None:
    """The parsed ``--connect`` (:func:`~optplan.setpoints.link.parse_connection`) checked further: a serial device must
    exist and be one (a dry run only notes a device that is not plugged in now) and carry the setpoint rate at
    ``--baud``, given only with a serial device."""
    from optplan.setpoints.link import check_serial_device, check_serial_rate

    if getattr(args, "baud", None) is not None and not spec.serial:
        raise InputError("command line", "--baud", args.baud, f"only for a serial device, not {spec.scheme}: "
                         "leave it out, or --connect /dev/ttyACM0 (say)")
    if not spec.serial:
        return
    check_serial_rate(spec, rate_hz, settings.baud, "command line", "--baud")
    if args.dry_run and not os.path.lexists(spec.device):
        print(f"note: {spec.device} is not there now (plug the autopilot or radio in before streaming)")
    else:
        check_serial_device(spec, "command line", "--connect")


def _print_expectations(settings: StreamSettings, first: str, scene_name: str) -> None:
    """What the vehicle must be doing before the stream, given the settings; ``first``: the first setpoint, NED."""
    if settings.takeoff:
        expected = (f"on the ground{' and armed' if not settings.arm else ''} or in the air, anywhere: it climbs "
                    f"to the first setpoint (NED {first} m) at up to {settings.takeoff_speed_m_s:g} m/s after the "
                    "ACKs")
    else:
        expected = (f"airborne (MAV_LANDED_STATE_IN_AIR), hovering in position control within "
                    f"{settings.max_start_distance_m:g} m of the first setpoint (NED {first} m)")
    print(f"setpoints checked against the scene {scene_name!r} (limits, jumps, bounds, clearance)")
    print(f"vehicle must be {expected}; its EKF origin is the scene's ENU origin")


def _dry_run(setpoints: Setpoints, settings: StreamSettings, args: argparse.Namespace,
             camera: CameraPlan | None = None) -> int:
    from optplan.setpoints import plan_stream  # loads pymavlink

    print(f"pre-flight (not in a dry run): would read LOCAL_POSITION_NED and EXTENDED_SYS_STATE (up to "
          f"{settings.position_timeout_s:g} s) and refuse without a position"
          + ("" if settings.takeoff else f", not airborne, or more than {settings.max_start_distance_m:g} m from "
             "the first setpoint")
          + ("; then plan the takeoff ramp from the vehicle's position (flown after the ACKs, not listed below)"
             if settings.takeoff else ""))
    events = plan_stream(setpoints, settings, camera=camera)
    _print_schedule(events, every=args.all_messages)
    n = sum(ev.message is not None for ev in events)
    print(f"dry run: {n} messages over {events[-1].time_s:.2f} s plus the COMMAND_ACK waits to {args.connect} "
          "(nothing sent). The trajectory starts only after the COMMAND_ACKs: times marked '+ waits' come later "
          f"by the time PX4 takes to answer (each wait up to {settings.ack_timeout_s:g} s)")
    return 0


def _print_report(report: StreamReport) -> None:
    """One line of what the stream did (:class:`optplan.setpoints.StreamReport`), and the open-loop warning."""
    autopilot = (f"autopilot {report.autopilot[0]}/{report.autopilot[1]} after {report.heartbeat_wait_s:.2f} s, "
                 if report.autopilot else "")
    acks = ", ".join(f"{c.command} {c.outcome}" + (f" after {c.ack_delay_s:.3f} s" if c.ack_s is not None else "")
                     for c in report.commands) or "none"
    start = (f", trajectory started at {report.trajectory_start_s:.2f} s" if report.trajectory_start_s is not None
             else "")
    print(f"{'interrupted' if report.interrupted else 'done'}: {autopilot}{report.messages_sent} messages "
          f"({report.setpoints_sent} setpoints, {report.heartbeats_sent} heartbeats, commands "
          f"{', '.join(report.commands_sent) or 'none'}; acks {acks}{start}) in {report.duration_s:.2f} s, "
          f"setpoints at {report.setpoint_rate_hz:.2f} Hz (longest gap {report.max_setpoint_gap_s * 1000:.1f} ms), "
          f"worst lateness {report.max_lateness_s * 1000:.1f} ms")
    if report.open_loop:
        print("warning: OPEN LOOP: no autopilot heard before the OFFBOARD request, so no COMMAND_ACK was awaited; "
              "the commands and the trajectory followed the fixed schedule")


def _survey_folder(path: Path) -> bool:
    """TRAJ is the folder of a survey (its ``summary.json`` has a ``survey`` key)."""
    if not path.is_dir():
        return False
    from optplan.folder import open_plan_folder

    return "survey" in open_plan_folder(path).summary


def _photo_rows(photos: Path, setpoints: Setpoints) -> tuple[list[float], list[float], list[float]]:
    """The times, pitches and gimbal yaws (0 where the file has no ``gimbal_yaw_deg``: an older optplan's) of
    ``photos.csv``, each row checked against the setpoints (:func:`optplan.photogrammetry.view.read_photos_csv`)."""
    from optplan.photogrammetry.view import read_photos_csv

    rows = read_photos_csv(photos, setpoints, columns=("t", "pitch", "gimbal_yaw_deg"))
    return rows[:, 0].tolist(), rows[:, 1].tolist(), rows[:, 2].tolist()


def _camera_plan(args: argparse.Namespace, setpoints: Setpoints) -> CameraPlan | None:
    """The photos of a survey folder (``photos.csv``) as a :class:`~optplan.setpoints.CameraPlan`, or ``None``.

    Every row is checked (file, row, column and value named): finite numbers, times within the setpoints' span and
    increasing, the gimbal pitch within :data:`GIMBAL_PITCH_DEG`, the position within 1 m of the setpoints at the
    photo's time. A survey folder without ``photos.csv`` is refused unless ``--camera-command none`` says to fly
    it without the camera.
    """
    import numpy as np

    from optplan.px4.parameters import mission_parameters
    from optplan.setpoints import CameraPlan

    folder = Path(args.trajectory)
    photos = folder / "photos.csv"
    if args.camera_command == "none":
        if _survey_folder(folder):
            print("survey: no camera commands (--camera-command none): no photo will be taken")
        return None
    if not folder.is_dir() or not (photos.exists() or _survey_folder(folder)):
        return None
    if not photos.exists():
        raise InputError(str(folder), "photos.csv", None, "missing in a survey folder (summary.json has a 'survey' "
                         "key): streamed, it would take no photo. Re-run `optplan survey`, or give --camera-command "
                         "none to fly it without the camera")
    t, pitch, yaw = _photo_rows(photos, setpoints)
    needs = tuple(mission_parameters(_trigger(folder) if args.camera_command == "digicam" else None, True))
    plan = CameraPlan(np.asarray(t, dtype=float), np.asarray(pitch, dtype=float), args.camera_command, needs,
                      np.asarray(yaw, dtype=float))
    print(f"survey: {len(t)} photos ({args.camera_command}) at their times on the trajectory, gimbal pitch "
          + ", ".join(f"{p:g} deg (yaw {y:+g} deg) at {w:.1f} s" for w, p, y in plan.gimbal()))
    print("survey: the vehicle must have " + ", ".join(f"{p.name} = {p.value:g}" for p in needs if p.compare)
          + " (read back before anything is commanded)")
    return plan


def _trigger(folder: Path) -> str:
    """How the survey folder's camera is fired (``summary.json``'s ``survey.camera_profile.trigger``; a folder of
    an older optplan: by cable)."""
    from optplan.folder import open_plan_folder

    summary = open_plan_folder(folder).summary
    trigger = (summary.get("survey", {}).get("camera_profile") or {}).get("trigger", "cable")
    if trigger not in TRIGGER_INTERFACES:
        raise InputError(str(folder / "summary.json"), "survey.camera_profile.trigger", trigger, "PX4 cannot fire "
                         "this camera (a DJI camera needs the DJI aircraft): give --camera-command none to fly "
                         "without it")
    return str(trigger)


def _stream(args: argparse.Namespace) -> int:
    from optplan.setpoints import enu_to_ned, stream_setpoints  # loads pymavlink
    from optplan.setpoints.link import parse_connection
    from optplan.setpoints.offboard import StreamHooks

    if args.all_messages and not args.dry_run:
        raise InputError("command line", "--all-messages", True, "only used with --dry-run")
    check_options(args)                            # every option checked first, at once: as export's, then
    settings = _settings(args)                     # the stream's
    spec = parse_connection(args.connect, "command line", "--connect")
    setpoints, scene = checked_setpoints(args)
    check_held(settings, setpoints.rate_hz, "command line", "--preroll + --start-delay + --hold")
    _connection(args, spec, settings, setpoints.rate_hz)
    camera = _camera_plan(args, setpoints)
    _print_expectations(settings, _xyz(enu_to_ned(setpoints.position[0])), scene.name)
    if args.dry_run:
        return _dry_run(setpoints, settings, args, camera)
    wait = (f"after the autopilot's heartbeat (waiting up to {settings.wait_heartbeat_s:g} s)"
            if settings.wait_heartbeat_s > 0 else "without waiting for the autopilot's heartbeat")
    print(f"streaming {len(setpoints)} setpoints at {setpoints.rate_hz:g} Hz on {args.connect} {wait}"
          f"{' (will arm once OFFBOARD is accepted)' if settings.arm else ''}; Ctrl-C stops")
    report = stream_setpoints(setpoints, args.connect, settings, hooks=StreamHooks(on_preflight=_print_preflight),
                              scene=scene, camera=camera)
    _print_report(report)
    return 130 if report.interrupted else 0


def _print_schedule(events: list[StreamEvent], every: bool) -> None:
    """Print a dry run's events, one a line. Unless ``every``, a run of routine setpoints and heartbeats is one
    line saying how many there are: the lines kept are the commands and their waits, the first heartbeat, the first
    and last setpoints, and the first setpoint of the takeoff ramp and of the trajectory."""
    setpoints = [k for k, ev in enumerate(events) if ev.kind == "setpoint"]
    heartbeats = [k for k, ev in enumerate(events) if ev.kind == "heartbeat"]
    marks = set(setpoints[:1] + setpoints[-1:] + heartbeats[:1])
    skipped: list[StreamEvent] = []

    def flush() -> None:
        if skipped:
            kinds = [ev.kind for ev in skipped]
            counts = " and ".join(f"{kinds.count(k)} {k}{'s' if kinds.count(k) != 1 else ''}"
                                  for k in ("setpoint", "heartbeat") if kinds.count(k))
            print(f"{'...':>11s}{'':8s}  {counts} from {skipped[0].time_s:.3f} s to {skipped[-1].time_s:.3f} s "
                  "(--all-messages lists them)")
            skipped.clear()

    for k, ev in enumerate(events):
        routine = ev.kind in ("setpoint", "heartbeat") and k not in marks and ev.sample != 0 and ev.ramp != 0
        if routine and not every:
            skipped.append(ev)
            continue
        flush()
        when = f"{ev.time_s:9.3f} s{' + waits' if ev.waits else '        '}"
        what = ev.note if ev.message is None else ev.message
        print(f"{when}  {ev.kind:9s} {what}")
    flush()


def _xyz(v: FloatArray) -> str:
    return ", ".join(f"{float(c):.2f}" for c in v)


def _print_preflight(check: PreflightCheck) -> None:
    """Print the pre-flight check (:class:`optplan.setpoints.PreflightCheck`) as soon as it is made."""
    ramp = f"; takeoff ramp of {check.ramp_s:.2f} s after the ACKs" if check.takeoff else ""
    verdict = f"; REFUSED: {check.refusal}" if check.refusal else ("" if not check.checked else "; ok")
    print(f"pre-flight: {check.summary()}{''.join(f'; {n}' for n in check.notes)}{ramp}{verdict}", flush=True)
