"""``optplan stream``: fly a trajectory in PX4 OFFBOARD mode by streaming its setpoints over MAVLink.

PX4 SITL's offboard MAVLink instance listens on UDP 14580 and sends to UDP 14540, where offboard programs listen.
The default ``--connect udpin:0.0.0.0:14540`` listens there and answers whoever sends; ``udpout:127.0.0.1:14580``
sends to PX4's port instead. Before streaming, the command waits for the autopilot's HEARTBEAT
(``--wait-heartbeat``) and fails naming the connection when none comes; the COMMAND_ACKs of the OFFBOARD and arm
commands are read while the setpoints keep flowing, and a refusal holds the last setpoint, then stops with an
error.
"""

from __future__ import annotations

import argparse

from optplan.cli.export_cmd import add_trajectory_arguments, setpoints_from_args
from optplan.setpoints import StreamSettings, check_setpoints, plan_stream, stream_setpoints

__all__ = ["register", "DEFAULT_CONNECT"]

DEFAULT_CONNECT = "udpin:0.0.0.0:14540"
"""Listen where PX4 SITL's offboard MAVLink instance sends (it listens on 14580 and sends to 14540)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("stream", help="stream setpoints to PX4 (OFFBOARD) over MAVLink",
                       description="Wait for the autopilot's HEARTBEAT, then send a heartbeat (1 Hz) and the "
                       "setpoints at their rate; after more than a second of setpoints ask for OFFBOARD "
                       "(MAV_CMD_DO_SET_MODE, custom main mode 6), arm only with --arm, read the COMMAND_ACKs while "
                       "streaming (a refusal holds the last setpoint, then stops with an error), hold the last "
                       "setpoint at the end. Ctrl-C stops the stream. PX4 SITL's offboard MAVLink instance listens "
                       "on UDP 14580 and sends to UDP 14540, where offboard programs listen: the default "
                       f"{DEFAULT_CONNECT} listens there; udpout:127.0.0.1:14580 sends to PX4's port instead.")
    add_trajectory_arguments(p)
    p.add_argument("--connect", default=DEFAULT_CONNECT, metavar="URL",
                   help=f"pymavlink connection string (default {DEFAULT_CONNECT}: listen where PX4 SITL's offboard "
                   "instance sends; it listens on 14580, so udpout:127.0.0.1:14580 also reaches it)")
    p.add_argument("--arm", action="store_true", help="arm the vehicle after the OFFBOARD request")
    p.add_argument("--dry-run", action="store_true", help="print every message with its time; send nothing, wait "
                   "for no heartbeat")
    p.add_argument("--wait-heartbeat", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the autopilot's HEARTBEAT before streaming; error when none comes "
                   "(default 10; 0: do not wait)")
    p.add_argument("--preroll", type=float, default=1.5, metavar="S",
                   help="seconds of setpoints before the OFFBOARD request (> 1, default 1.5)")
    p.add_argument("--start-delay", type=float, default=1.0, metavar="S",
                   help="seconds the first setpoint is held after the request (default 1)")
    p.add_argument("--hold", type=float, default=3.0, metavar="S",
                   help="seconds the last setpoint is held (default 3)")
    p.add_argument("--target-system", type=int, default=1, metavar="ID", help="autopilot system id (default 1)")
    p.add_argument("--target-component", type=int, default=1, metavar="ID", help="autopilot component id (default 1)")
    p.set_defaults(func=_stream)


def _stream(args: argparse.Namespace) -> int:
    setpoints = setpoints_from_args(args)
    settings = StreamSettings(preroll_s=args.preroll, start_delay_s=args.start_delay, hold_s=args.hold,
                              arm=args.arm, wait_heartbeat_s=0.0 if args.dry_run else args.wait_heartbeat,
                              target_system=args.target_system, target_component=args.target_component)
    if args.dry_run:
        check_setpoints(setpoints)
        events = plan_stream(setpoints, settings)
        for ev in events:
            print(f"{ev.time_s:9.3f} s  {ev.kind:9s} {ev.message}")
        print(f"dry run: {len(events)} messages over {events[-1].time_s:.2f} s to {args.connect} (nothing sent)")
        return 0
    wait = f"after the autopilot's heartbeat (waiting up to {args.wait_heartbeat:g} s)" if args.wait_heartbeat > 0 \
        else "without waiting for the autopilot's heartbeat"
    print(f"streaming {len(setpoints)} setpoints at {setpoints.rate_hz:g} Hz on {args.connect} {wait}"
          f"{' (will arm)' if args.arm else ''}; Ctrl-C stops")
    report = stream_setpoints(setpoints, args.connect, settings)
    autopilot = (f"autopilot {report.autopilot[0]}/{report.autopilot[1]} after {report.heartbeat_wait_s:.2f} s, "
                 if report.autopilot else "")
    acks = ", ".join(f"{cmd} {outcome}" for cmd, outcome in report.acks) or "none"
    print(f"{'interrupted' if report.interrupted else 'done'}: {autopilot}{report.messages_sent} messages "
          f"({report.setpoints_sent} setpoints, {report.heartbeats_sent} heartbeats, commands "
          f"{', '.join(report.commands_sent) or 'none'}; acks {acks}) in {report.duration_s:.2f} s, setpoints at "
          f"{report.setpoint_rate_hz:.2f} Hz, worst lateness {report.max_lateness_s * 1000:.1f} ms")
    return 130 if report.interrupted else 0
