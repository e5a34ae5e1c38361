"""``optplan stream``: fly a trajectory in PX4 OFFBOARD mode by streaming its setpoints over MAVLink."""

from __future__ import annotations

import argparse

from optplan.cli.export_cmd import add_trajectory_arguments, setpoints_from_args
from optplan.setpoints import StreamSettings, check_setpoints, plan_stream, stream_setpoints

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("stream", help="stream setpoints to PX4 (OFFBOARD) over MAVLink",
                       description="Send a heartbeat (1 Hz) and the setpoints at their rate; after more than a "
                       "second of setpoints ask for OFFBOARD (MAV_CMD_DO_SET_MODE, custom main mode 6), arm only "
                       "with --arm, hold the last setpoint at the end. Ctrl-C stops the stream.")
    add_trajectory_arguments(p)
    p.add_argument("--connect", default="udpout:127.0.0.1:14540", metavar="URL",
                   help="pymavlink connection string (default udpout:127.0.0.1:14540, PX4 SITL's offboard port)")
    p.add_argument("--arm", action="store_true", help="arm the vehicle after the OFFBOARD request")
    p.add_argument("--dry-run", action="store_true", help="print every message with its time; send nothing")
    p.add_argument("--preroll", type=float, default=1.5, metavar="S",
                   help="seconds of setpoints before the OFFBOARD request (> 1, default 1.5)")
    p.add_argument("--start-delay", type=float, default=1.0, metavar="S",
                   help="seconds the first setpoint is held after the request (default 1)")
    p.add_argument("--hold", type=float, default=3.0, metavar="S", help="seconds the last setpoint is held (default 3)")
    p.add_argument("--target-system", type=int, default=1, metavar="ID", help="autopilot system id (default 1)")
    p.add_argument("--target-component", type=int, default=1, metavar="ID", help="autopilot component id (default 1)")
    p.set_defaults(func=_stream)


def _stream(args: argparse.Namespace) -> int:
    setpoints = setpoints_from_args(args)
    settings = StreamSettings(preroll_s=args.preroll, start_delay_s=args.start_delay, hold_s=args.hold,
                              arm=args.arm, target_system=args.target_system, target_component=args.target_component)
    if args.dry_run:
        check_setpoints(setpoints)
        events = plan_stream(setpoints, settings)
        for ev in events:
            print(f"{ev.time_s:9.3f} s  {ev.kind:9s} {ev.message}")
        print(f"dry run: {len(events)} messages over {events[-1].time_s:.2f} s to {args.connect} (nothing sent)")
        return 0
    print(f"streaming {len(setpoints)} setpoints at {setpoints.rate_hz:g} Hz to {args.connect}"
          f"{' (will arm)' if args.arm else ''}; Ctrl-C stops")
    report = stream_setpoints(setpoints, args.connect, settings)
    print(f"{'interrupted' if report.interrupted else 'done'}: {report.messages_sent} messages "
          f"({report.setpoints_sent} setpoints, {report.heartbeats_sent} heartbeats, commands "
          f"{', '.join(report.commands_sent) or 'none'}) in {report.duration_s:.2f} s, setpoints at "
          f"{report.setpoint_rate_hz:.2f} Hz, worst lateness {report.max_lateness_s * 1000:.1f} ms")
    return 130 if report.interrupted else 0
