"""Setpoints for PX4 over MAVLink: ``SET_POSITION_TARGET_LOCAL_NED`` messages, ``.tlog`` files and a live
offboard stream.

The messages carry position, velocity, acceleration, yaw and yaw rate in ``MAV_FRAME_LOCAL_NED`` (converted from
optplan's ENU by :mod:`optplan.setpoints.frames`, the only place that knows both frames). The type_mask bits
1..256, 1024 and 2048 each say "ignore this field"; bit 512 is not an ignore bit but ``FORCE_SET`` ("the
acceleration fields are a force"). We use every field and mean acceleration, so no bit is set:
``TYPE_MASK = 0`` (position + velocity + acceleration + yaw + yaw rate, force bit 512 clear).

Messages are packed as MAVLink 2 with pymavlink's ``common`` dialect.

Reaching PX4: PX4 SITL's offboard MAVLink instance listens on UDP 14580 and sends to UDP 14540, where offboard
programs (MAVSDK, MAVROS, this stream) listen. :func:`stream_setpoints` therefore listens with
``udpin:0.0.0.0:14540`` by default in the CLI and answers whoever sends (``udpout:127.0.0.1:14580`` reaches the
same instance by sending first). It waits for the autopilot's HEARTBEAT before streaming, so a wrong port fails
instead of "succeeding" into the void.

The handshake is closed loop: the first setpoint is streamed for ``preroll_s``, OFFBOARD is requested, and the
first setpoint is held (at the setpoint rate, heartbeats going on) until PX4's COMMAND_ACK; arming is requested
only once OFFBOARD is accepted and awaited the same way, and the trajectory's timeline starts ``start_delay_s``
after the last accepted command. A refusal or a missing ACK (``ack_timeout_s``) holds the setpoint for
``hold_s``, then stops with :class:`~optplan.setpoints.errors.CommandDeniedError` or
:class:`~optplan.setpoints.errors.CommandTimeoutError`. A connection that cannot be read keeps the open-loop
schedule of :func:`plan_stream` (arm right after OFFBOARD, trajectory at a fixed time) and says so.

Pre-flight: before any setpoint the stream reads LOCAL_POSITION_NED and EXTENDED_SYS_STATE and refuses a vehicle
with no position, not airborne, or farther than ``max_start_distance_m`` from the first setpoint; ``takeoff``
flies a smooth ramp to the first setpoint instead (:func:`takeoff_ramp`), after the COMMAND_ACKs.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import socket
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from optplan._io import atomic_write
from optplan.errors import InputError
from optplan.setpoints.errors import CommandDeniedError, CommandTimeoutError, StreamError
from optplan.setpoints.frames import enu_to_ned, ned_to_enu, yaw_enu_to_ned
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.sampling import Setpoints

__all__ = ["TYPE_MASK", "FRAME", "write_tlog", "read_tlog", "StreamSettings", "StreamEvent", "StreamReport",
           "CommandRecord", "PreflightCheck", "PreflightError", "plan_stream", "stream_setpoints", "takeoff_ramp",
           "ACK_ACCEPTED", "ACK_DENIED", "ACK_NONE", "ACK_UNREAD"]

log = logging.getLogger(__name__)

TYPE_MASK = 0
"""type_mask of every setpoint: no field ignored, force bit (512) clear, i.e. position + velocity + acceleration
+ yaw + yaw rate."""
FRAME = mavlink2.MAV_FRAME_LOCAL_NED
"""coordinate_frame of every setpoint: ``MAV_FRAME_LOCAL_NED`` (1)."""
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
"""PX4 custom main mode of OFFBOARD (param2 of ``MAV_CMD_DO_SET_MODE``)."""


class _Collector:
    """A file-like sink for :class:`pymavlink` packing (``MAVLink.send`` writes the packed bytes here)."""

    def __init__(self):
        self.chunks: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.chunks.append(bytes(buf))


def _ned_arrays(sp: Setpoints) -> tuple[np.ndarray, ...]:
    """Position, velocity, acceleration (NED), yaw and yaw rate (PX4 convention) of every sample."""
    return (enu_to_ned(sp.position), enu_to_ned(sp.velocity), enu_to_ned(sp.acceleration), yaw_enu_to_ned(sp.yaw),
            -sp.yaw_rate)


def _setpoint(mav, time_boot_ms: int, target: tuple[int, int], p, v, a, yaw: float, yaw_rate: float):
    return mav.set_position_target_local_ned_encode(
        int(time_boot_ms) & 0xFFFFFFFF, target[0], target[1], FRAME, TYPE_MASK,
        float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]), float(v[2]),
        float(a[0]), float(a[1]), float(a[2]), float(yaw), float(yaw_rate))


def write_tlog(setpoints: Setpoints, path: str | Path, vehicle: Any = None, *, start_time_s: float | None = None,
               target_system: int = 1, target_component: int = 1, source_system: int = 255,
               source_component: int = mavlink2.MAV_COMP_ID_MISSIONPLANNER) -> Path:
    """Write the setpoints as a MAVLink telemetry log (``.tlog``).

    Each record is an 8-byte big-endian timestamp (microseconds since the Unix epoch: ``start_time_s + t``) followed
    by one packed MAVLink 2 ``SET_POSITION_TARGET_LOCAL_NED`` (frame :data:`FRAME`, type_mask :data:`TYPE_MASK`,
    ``time_boot_ms = t`` in ms), one per sample. Limits are checked first; the file is written atomically.

    Parameters
    ----------
    start_time_s : float, optional
        Wall-clock time of the first sample, s since the epoch; ``None``: now.
    target_system, target_component, source_system, source_component : int
        MAVLink ids of the autopilot addressed and of the sender (a ground station by default).
    """
    check_setpoints(setpoints, vehicle)
    t0 = time.time() if start_time_s is None else float(start_time_s)
    sink = _Collector()
    mav = mavlink2.MAVLink(sink, srcSystem=source_system, srcComponent=source_component)
    p, v, a, yaw, yaw_rate = _ned_arrays(setpoints)
    records = []
    for k, t in enumerate(setpoints.t):
        mav.send(_setpoint(mav, round(t * 1000.0), (target_system, target_component), p[k], v[k], a[k], yaw[k],
                           yaw_rate[k]))
        records.append(struct.pack(">Q", int(round((t0 + t) * 1e6))) + sink.chunks.pop())
    return atomic_write(path, lambda f: f.write(b"".join(records)), binary=True)


def read_tlog(path: str | Path, message_type: str = "SET_POSITION_TARGET_LOCAL_NED") -> list[tuple[float, Any]]:
    """Read a ``.tlog`` with pymavlink (``mavutil.mavlink_connection``).

    Returns
    -------
    list of (timestamp, message)
        Every message of ``message_type`` in file order, with its log timestamp in s since the epoch.
    """
    from pymavlink import mavutil

    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "<file>", str(path), "no such .tlog file")
    had_v2 = "MAVLINK20" in os.environ
    dialect = mavutil.current_dialect
    conn = mavutil.mavlink_connection(str(path))
    try:
        out = []
        while (msg := conn.recv_match(type=message_type, blocking=False)) is not None:
            out.append((float(msg._timestamp), msg))
    finally:
        conn.close()
        if not had_v2 and "MAVLINK20" in os.environ:
            # pymavlink switches its process-wide default to MAVLink 2 when it meets a v2 frame: undo that
            del os.environ["MAVLINK20"]
            mavutil.set_dialect(dialect)
    return out


# ---------------------------------------------------------------------------------------------------- live stream

@dataclass(frozen=True)
class StreamSettings:
    """How setpoints are streamed to PX4 (see :func:`stream_setpoints` for the sequence).

    On a connection that can be read, the trajectory starts only after PX4 has accepted OFFBOARD (and, with
    ``arm``, arming): the first setpoint is held while each COMMAND_ACK is awaited, for up to ``ack_timeout_s``.
    """

    preroll_s: float = 1.5
    """Time the first setpoint is streamed before OFFBOARD is requested, s; PX4 wants more than 1 s."""
    start_delay_s: float = 1.0
    """Time the first setpoint is still held after the last accepted command (OFFBOARD, or arm) before the
    trajectory starts, s."""
    hold_s: float = 3.0
    """Time the last setpoint is held after the end of the trajectory (or after a refused or unanswered
    command), s."""
    heartbeat_hz: float = 1.0
    """Rate of the sender's HEARTBEAT, Hz."""
    arm: bool = False
    """Send ``MAV_CMD_COMPONENT_ARM_DISARM`` (arm), only once PX4 has accepted OFFBOARD (open loop: right after
    the OFFBOARD request)."""
    ack_timeout_s: float = 3.0
    """Longest wait for the COMMAND_ACK of each command (from the moment it is sent), s, the first setpoint held
    meanwhile; MAV_RESULT_IN_PROGRESS does not extend it. No final ACK in time: hold ``hold_s``, then
    :class:`CommandTimeoutError` (and no arm command after an unanswered OFFBOARD)."""
    wait_heartbeat_s: float = 10.0
    """Longest wait for the autopilot's HEARTBEAT before streaming, s; :class:`StreamError` when none comes.
    0: do not wait (a write-only sink, or a peer that is not an autopilot); then, unless the autopilot's HEARTBEAT
    arrives before the OFFBOARD request, the commands are sent open loop on the fixed schedule."""
    target_system: int = 1
    """MAVLink system id of the autopilot (0: any autopilot)."""
    target_component: int = 1
    """MAVLink component id of the autopilot."""
    source_system: int = 255
    """MAVLink system id of this sender (255: a ground station)."""
    source_component: int = mavlink2.MAV_COMP_ID_MISSIONPLANNER
    """MAVLink component id of this sender."""
    max_start_distance_m: float = 1.0
    """Pre-flight: the farthest the vehicle (LOCAL_POSITION_NED) may be from the first setpoint, m; farther: the
    stream is refused before OFFBOARD (unless ``takeoff``)."""
    position_timeout_s: float = 3.0
    """Pre-flight: longest wait for LOCAL_POSITION_NED (and EXTENDED_SYS_STATE) after the autopilot's HEARTBEAT,
    s; no position in time: refused ("no position, no offboard")."""
    takeoff: bool = False
    """Instead of refusing a vehicle on the ground or far from the first setpoint, fly a smooth ramp from its
    position to the first setpoint (climb first, then the horizontal move; see :func:`takeoff_ramp`) after the
    COMMAND_ACKs and before the trajectory. A disarmed vehicle on the ground needs ``arm`` as well."""
    takeoff_speed_m_s: float = 1.0
    """Peak speed of the takeoff ramp, m/s (its peak acceleration is this per second, 1 m/s² at 1 m/s)."""

    def __post_init__(self):
        src = "stream settings"
        if not (math.isfinite(self.preroll_s) and self.preroll_s > 1.0):
            raise InputError(src, "preroll_s", self.preroll_s, "PX4 needs more than 1 s of setpoints before OFFBOARD")
        for key in ("start_delay_s", "hold_s", "wait_heartbeat_s"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(src, key, value, "must be a finite time >= 0 s")
        if not (math.isfinite(self.ack_timeout_s) and self.ack_timeout_s > 0):
            raise InputError(src, "ack_timeout_s", self.ack_timeout_s, "must be a finite time > 0 s (e.g. 3)")
        if not (math.isfinite(self.heartbeat_hz) and self.heartbeat_hz > 0):
            raise InputError(src, "heartbeat_hz", self.heartbeat_hz, "must be a finite rate > 0 Hz (e.g. 1)")
        if not (math.isfinite(self.max_start_distance_m) and self.max_start_distance_m > 0):
            raise InputError(src, "max_start_distance_m", self.max_start_distance_m,
                             "must be a finite distance > 0 m (e.g. 1)")
        if not (math.isfinite(self.position_timeout_s) and self.position_timeout_s > 0):
            raise InputError(src, "position_timeout_s", self.position_timeout_s, "must be a finite time > 0 s (e.g. 3)")
        if not (math.isfinite(self.takeoff_speed_m_s) and 0 < self.takeoff_speed_m_s <= 5):
            raise InputError(src, "takeoff_speed_m_s", self.takeoff_speed_m_s,
                             "must be a gentle speed in (0, 5] m/s (e.g. 1)")
        for key in ("target_system", "target_component", "source_system", "source_component"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 255:
                raise InputError(src, key, value, "must be a MAVLink id 0..255")


@dataclass(frozen=True)
class StreamEvent:
    """One step of the stream, due ``time_s`` after the stream starts if every COMMAND_ACK came at once."""

    time_s: float
    """Due time from the start of the stream, s, not counting the COMMAND_ACK waits before it (``waits``)."""
    kind: str
    """``"heartbeat"``, ``"setpoint"``, ``"set_mode"``, ``"arm"`` or ``"wait_ack"`` (no message: hold the current
    setpoint until the COMMAND_ACK of ``command``, up to ``ack_timeout_s``)."""
    message: Any
    """The pymavlink message (packed when sent); ``None`` for ``"wait_ack"``."""
    waits: int = 0
    """COMMAND_ACK waits before this event: live, it comes later by the time they took (0 for the heartbeats,
    which keep their own clock through the waits)."""
    command: str = ""
    """The command awaited (``"wait_ack"``) or sent (``"set_mode"``, ``"arm"``)."""
    sample: int | None = None
    """Index of the trajectory sample this setpoint carries; ``None`` for the held setpoints and other kinds."""
    ramp: int | None = None
    """Index of the takeoff ramp sample this setpoint carries (see :func:`takeoff_ramp`); ``None`` otherwise."""
    note: str = ""
    """What a ``"wait_ack"`` does, for a printed schedule."""


ACK_ACCEPTED, ACK_DENIED, ACK_NONE, ACK_UNREAD = "accepted", "denied", "no-ack", "unread"
"""Values of :attr:`StreamReport.acks`: COMMAND_ACK MAV_RESULT_ACCEPTED; any other final result (DENIED,
TEMPORARILY_REJECTED, UNSUPPORTED, FAILED, CANCELLED); no final COMMAND_ACK (within ``ack_timeout_s`` when it was
awaited, else before the stream ended); a write-only connection that cannot be read."""


@dataclass(frozen=True)
class CommandRecord:
    """When a command of the stream was sent and when its final COMMAND_ACK came."""

    command: str
    """``"set_mode"`` (OFFBOARD) or ``"arm"``."""
    sent_s: float
    """Time it was sent, s from the start of the stream (the first setpoint; monotonic clock)."""
    ack_s: float | None
    """Time its final COMMAND_ACK (not IN_PROGRESS) arrived, s from the start of the stream; ``None``: none came."""
    outcome: str
    """One of :data:`ACK_ACCEPTED`, :data:`ACK_DENIED`, :data:`ACK_NONE`, :data:`ACK_UNREAD`."""
    result: int | None = None
    """The ``MAV_RESULT`` of the final COMMAND_ACK."""

    @property
    def ack_delay_s(self) -> float | None:
        """Time from sending to the final COMMAND_ACK, s."""
        return None if self.ack_s is None else self.ack_s - self.sent_s


def _landed_name(state: int | None) -> str:
    if state is None:
        return "unknown (no EXTENDED_SYS_STATE)"
    entry = mavlink2.enums["MAV_LANDED_STATE"].get(int(state))
    return entry.name if entry is not None else f"MAV_LANDED_STATE {state}"


def _xyz(v) -> str:
    return "(" + ", ".join(f"{float(c):.2f}" for c in v) + ")"


@dataclass(frozen=True)
class PreflightCheck:
    """What the stream read from the autopilot before asking for OFFBOARD, and what it decided.

    Positions are PX4's local NED (x north, y east, z down, m, from the EKF origin, which must be the scene's
    ENU origin); ``ned_to_enu`` converts them.
    """

    checked: bool
    """False when the checks were skipped (open loop: nothing can be read, or no autopilot heard)."""
    first_setpoint_ned: tuple[float, float, float]
    """The first setpoint of the trajectory, NED, m."""
    position_ned: tuple[float, float, float] | None = None
    """The vehicle's last LOCAL_POSITION_NED, m; ``None``: none received."""
    distance_m: float | None = None
    """Distance from the vehicle to the first setpoint, m."""
    landed_state: int | None = None
    """EXTENDED_SYS_STATE ``landed_state`` (``MAV_LANDED_STATE_*``); ``None``: never received."""
    armed: bool | None = None
    """HEARTBEAT ``base_mode`` has MAV_MODE_FLAG_SAFETY_ARMED; ``None``: no autopilot heartbeat."""
    home_ned: tuple[float, float, float] | None = None
    """HOME_POSITION's local position (x, y, z), m; ``None``: none received."""
    refusal: str = ""
    """Why the stream was refused; empty: it may go on."""
    takeoff: bool = False
    """A takeoff ramp from the vehicle's position to the first setpoint is flown before the trajectory."""
    ramp_s: float = 0.0
    """Duration of the takeoff ramp, s."""
    notes: tuple[str, ...] = ()
    """What the decision rests on, e.g. that no EXTENDED_SYS_STATE came."""
    wait_s: float = 0.0
    """Time spent reading the vehicle's state, s."""

    @property
    def passed(self) -> bool:
        """True when the stream may go on (checked and not refused, or skipped in open loop)."""
        return not self.refusal

    @property
    def landed_state_name(self) -> str:
        """``MAV_LANDED_STATE_*`` name, or why it is unknown."""
        return _landed_name(self.landed_state)

    def summary(self) -> str:
        """One line: the vehicle's position, its distance to the first setpoint, landed state, armed, home."""
        if not self.checked:
            return "pre-flight checks skipped (open loop: the vehicle's state cannot be read)"
        if self.position_ned is None:
            where = "no LOCAL_POSITION_NED received"
        else:
            where = (f"vehicle at NED {_xyz(self.position_ned)} m, {self.distance_m:.2f} m from the first setpoint "
                     f"NED {_xyz(self.first_setpoint_ned)} m")
        armed = "" if self.armed is None else ("; armed" if self.armed else "; disarmed")
        home = "no HOME_POSITION received" if self.home_ned is None else f"home NED {_xyz(self.home_ned)} m"
        return f"{where}; landed state {self.landed_state_name}{armed}; {home}"


class PreflightError(StreamError):
    """The pre-flight check refused the stream before OFFBOARD was requested: no position, the vehicle not
    airborne, too far from the first setpoint, or ``--takeoff`` on a disarmed vehicle without ``--arm``.

    Nothing is commanded after it (no OFFBOARD request, no arm). ``exit_code`` 1.

    Attributes
    ----------
    check : PreflightCheck
        What was read and why it was refused.
    report : StreamReport
        What was sent up to the stop.
    """

    def __init__(self, check: PreflightCheck, report: StreamReport):
        self.check, self.report = check, report
        super().__init__(f"pre-flight check refused the stream, no OFFBOARD requested: {check.refusal} "
                         f"[{check.summary()}]")


def _judge(setpoints: Setpoints, settings: StreamSettings, position_ned, landed_state: int | None,
           armed: bool | None, home_ned, wait_s: float) -> PreflightCheck:
    """Decide from what was read whether the stream may request OFFBOARD (see :func:`stream_setpoints`)."""
    first = tuple(float(c) for c in enu_to_ned(setpoints.position[0]))
    base = dict(checked=True, first_setpoint_ned=first, landed_state=landed_state, armed=armed, home_ned=home_ned,
                wait_s=wait_s)
    if position_ned is None:
        return PreflightCheck(**base, refusal=(
            f"no LOCAL_POSITION_NED from the autopilot within {settings.position_timeout_s:g} s: no position, no "
            "offboard (does PX4 have a local position estimate, and does this link stream LOCAL_POSITION_NED?)"))
    position = tuple(float(c) for c in position_ned)
    distance = float(np.linalg.norm(np.subtract(position, first)))
    base.update(position_ned=position, distance_m=distance)
    notes = ()
    if landed_state is None:
        notes = ("no EXTENDED_SYS_STATE received: airborne judged from the position only",)
    in_air = landed_state == mavlink2.MAV_LANDED_STATE_IN_AIR
    max_d = settings.max_start_distance_m
    if settings.takeoff:
        if armed is False and not in_air and not settings.arm:
            return PreflightCheck(**base, notes=notes, refusal=(
                "--takeoff on a disarmed vehicle on the ground needs --arm (takeoff with arm=True)"))
        check = PreflightCheck(**base, notes=notes, takeoff=True)
        ramp = _ramp_from(check, setpoints, settings)
        return dataclasses.replace(check, ramp_s=0.0 if ramp is None else ramp.duration)
    if landed_state is not None and not in_air:
        return PreflightCheck(**base, notes=notes, refusal=(
            f"the vehicle is not airborne (landed state {_landed_name(landed_state)}, not MAV_LANDED_STATE_IN_AIR): "
            f"hover within {max_d:g} m of the first setpoint in position mode, or take off with --takeoff --arm"))
    if distance > max_d:
        return PreflightCheck(**base, notes=notes, refusal=(
            f"the vehicle is {distance:.2f} m from the first setpoint, more than {max_d:g} m: fly it there in "
            "position mode (is the EKF origin the scene's ENU origin?), raise --max-start-distance, or use --takeoff"))
    return PreflightCheck(**base, notes=notes)


_MIN_JERK = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
"""s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5: 0 to 1 with zero velocity and acceleration at both ends; peak
ds/dtau 1.875 (tau = 1/2), peak |d2s/dtau2| 10 / sqrt(3)."""


def takeoff_ramp(start_enu, setpoints: Setpoints, speed_m_s: float = 1.0) -> Setpoints | None:
    """A smooth move from ``start_enu`` (the vehicle's position, ENU, m) to the first setpoint: the climb (or
    descent) to its altitude first, then the horizontal move, each a minimum-jerk profile (rest to rest: zero
    velocity and acceleration at both ends) with matching velocity and acceleration feed-forward.

    Each leg of length ``d`` lasts ``max(1.875 d / v, sqrt(5.774 d / a))`` with ``v = speed_m_s`` its peak speed
    and ``a = speed_m_s`` per second its peak acceleration. Sampled at the setpoints' rate, the last sample exactly
    at the first setpoint; yaw is the first setpoint's, yaw rate 0.

    Returns
    -------
    Setpoints or None
        ``None`` when the vehicle is already within 1 cm of the first setpoint.
    """
    start = np.asarray(start_enu, dtype=float)
    goal = setpoints.position[0]
    corner = np.array([start[0], start[1], goal[2]])
    legs = [(a, b, float(np.linalg.norm(b - a))) for a, b in ((start, corner), (corner, goal))]
    legs = [(a, b, d, max(1.875 * d / speed_m_s, math.sqrt(10.0 / math.sqrt(3.0) * d / speed_m_s)))
            for a, b, d in legs if d >= 0.01]
    if not legs:
        return None
    duration = sum(leg[3] for leg in legs)
    t = np.arange(int(math.floor(duration * setpoints.rate_hz + 1e-9)) + 1, dtype=float) / setpoints.rate_hz
    if duration - t[-1] > 1e-9:
        t = np.append(t, duration)
    t[-1] = duration
    poly = np.polynomial.Polynomial(_MIN_JERK)
    pos = np.tile(start, (len(t), 1))
    vel, acc, jerk = (np.zeros((len(t), 3)) for _ in range(3))
    begin = 0.0
    for a, b, _, leg_t in legs:   # each leg adds s(tau) (b - a): 0 before it, 1 after it
        tau = np.clip((t - begin) / leg_t, 0.0, 1.0)
        pos += np.outer(poly(tau), b - a)
        vel += np.outer(poly.deriv(1)(tau) / leg_t, b - a)
        acc += np.outer(poly.deriv(2)(tau) / leg_t ** 2, b - a)
        jerk += np.outer(np.where((tau > 0) & (tau < 1), poly.deriv(3)(tau) / leg_t ** 3, 0.0), b - a)
        begin += leg_t
    pos[-1] = goal
    yaw = np.full(len(t), float(setpoints.yaw[0]))
    return Setpoints(t, pos, vel, acc, jerk, yaw, np.zeros(len(t)), setpoints.rate_hz, setpoints.vehicle)


@dataclass(frozen=True)
class StreamReport:
    """What :func:`stream_setpoints` did."""

    messages_sent: int
    """All messages sent."""
    setpoints_sent: int
    """SET_POSITION_TARGET_LOCAL_NED messages sent."""
    heartbeats_sent: int
    """HEARTBEAT messages sent (including those sent while waiting for the autopilot's)."""
    commands_sent: tuple[str, ...]
    """Commands sent in order (``"set_mode"``, ``"arm"``)."""
    duration_s: float
    """Time from the first to the last message, s (monotonic clock)."""
    setpoint_rate_hz: float
    """Measured setpoint rate: (setpoints - 1) / time from first to last setpoint, Hz."""
    max_lateness_s: float
    """Largest delay of a message behind its due time, s."""
    interrupted: bool
    """True when the stream was stopped by Ctrl-C (KeyboardInterrupt) before its end."""
    acks: tuple[tuple[str, str], ...] = ()
    """Per command sent, in order: ``(command, outcome)``, outcome one of ``"accepted"``, ``"denied"``,
    ``"no-ack"``, ``"unread"`` (see :data:`ACK_ACCEPTED`)."""
    heartbeat_wait_s: float = 0.0
    """Time spent waiting for the autopilot's first HEARTBEAT, s."""
    autopilot: tuple[int, int] | None = None
    """``(system, component)`` of the autopilot whose HEARTBEAT was received; ``None`` if none was heard."""
    autopilot_heartbeats: int = 0
    """HEARTBEATs received from the autopilot (during the wait and the stream)."""
    commands: tuple[CommandRecord, ...] = ()
    """Per command sent, in order: when it was sent and when its COMMAND_ACK came."""
    trajectory_start_s: float | None = None
    """Time the trajectory's timeline started (its first sample was due), s from the start of the stream;
    ``None``: it never started."""
    open_loop: bool = False
    """True when the commands were not awaited (a connection that cannot be read, or ``wait_heartbeat_s = 0``
    and no autopilot heard before the OFFBOARD request): arm right after OFFBOARD, trajectory on the fixed
    schedule of :func:`plan_stream`."""
    max_setpoint_gap_s: float = 0.0
    """Longest time between two consecutive setpoints sent, s (the period plus scheduling noise)."""
    preflight: PreflightCheck | None = None
    """What the pre-flight check read and decided; ``None`` when the stream stopped before it."""

    def ack(self, command: str) -> str | None:
        """Outcome of ``command`` (``"set_mode"`` or ``"arm"``), ``None`` if it was not sent."""
        return dict(self.acks).get(command)

    def command(self, command: str) -> CommandRecord | None:
        """The record of ``command``, ``None`` if it was not sent."""
        return next((c for c in self.commands if c.command == command), None)


_WHAT = {"set_mode": "OFFBOARD (MAV_CMD_DO_SET_MODE)", "arm": "arm (MAV_CMD_COMPONENT_ARM_DISARM)"}


def _trajectory_t0(settings: StreamSettings, ramp: Setpoints | None) -> float:
    """Plan time of the trajectory's first sample (COMMAND_ACK waits not counted)."""
    t0 = settings.preroll_s + settings.start_delay_s
    return t0 if ramp is None else t0 + ramp.duration + settings.start_delay_s


def plan_stream(setpoints: Setpoints, settings: StreamSettings = StreamSettings(),  # noqa: B008
                ramp: Setpoints | None = None) -> list[StreamEvent]:
    """Every step of the stream with its due time, in order; the trajectory starts only after the COMMAND_ACKs.

    Times are those of a PX4 that answers at once; each ``"wait_ack"`` step holds the current setpoint until the
    COMMAND_ACK comes (up to ``ack_timeout_s``), and every later step (``waits > 0``) comes that much later. The
    sequence, with ``T0 = preroll_s + start_delay_s``:

    1. HEARTBEAT (MAV_TYPE_GCS) at ``heartbeat_hz`` from 0 to the end;
    2. the first setpoint held (zero velocity, acceleration and yaw rate) at the setpoint rate from 0 to ``T0``;
    3. at ``preroll_s``: ``MAV_CMD_DO_SET_MODE`` (176; param1 = 1, custom mode enabled; param2 = 6, OFFBOARD),
       then ``"wait_ack"`` for it; only with ``settings.arm``, then ``MAV_CMD_COMPONENT_ARM_DISARM`` (400;
       param1 = 1) and ``"wait_ack"`` for it;
    4. ``start_delay_s`` of the first setpoint held, then sample ``k`` of the setpoints at ``T0 + t_k``;
    5. the last setpoint held (zero velocity, acceleration and yaw rate) at the setpoint rate for ``hold_s``.

    With a takeoff ``ramp`` (:func:`takeoff_ramp`, from the vehicle's position to the first setpoint), steps 2 and
    3 hold the ramp's start instead; its samples (``StreamEvent.ramp``) follow at ``T0 + t_k``, then the first
    setpoint is held ``start_delay_s`` more before the trajectory (at ``T0 + ramp duration + start_delay_s``).

    Without the ``"wait_ack"`` steps this is the open-loop schedule, used when the connection cannot be read
    (see :func:`stream_setpoints`). The wait for the autopilot's HEARTBEAT
    (:attr:`StreamSettings.wait_heartbeat_s`) and the pre-flight check come before time 0 and are not part of
    this plan.
    """
    if setpoints.rate_hz <= 2.0 or (len(setpoints) > 1 and float(np.max(np.diff(setpoints.t))) >= 0.5):
        raise InputError("stream", "rate_hz", setpoints.rate_hz, "PX4 offboard needs setpoints faster than 2 Hz")
    mav = mavlink2.MAVLink(_Collector(), srcSystem=settings.source_system, srcComponent=settings.source_component)
    target = (settings.target_system, settings.target_component)
    dt = 1.0 / setpoints.rate_hz
    t_hold = settings.preroll_s + settings.start_delay_s   # end of the first hold
    t0 = _trajectory_t0(settings, ramp)
    arrays = _ned_arrays(setpoints)
    zero = np.zeros(3)
    events: list[tuple[float, int, StreamEvent]] = []

    def add(when: float, order: int, kind: str, msg, **kw) -> None:
        events.append((when, order, StreamEvent(when, kind, msg, **kw)))

    def setpoint(when: float, k: int, hold: bool, order: int, source=arrays, **kw) -> None:
        p, v, a, yaw, yaw_rate = source
        msg = _setpoint(mav, round(when * 1000.0), target, p[k], zero if hold else v[k], zero if hold else a[k],
                        yaw[k], 0.0 if hold else yaw_rate[k])
        add(when, order, "setpoint", msg, **kw)

    # order at equal times: heartbeat, preroll setpoint, set_mode, its wait, arm, its wait, trajectory
    if ramp is None:
        held = arrays
    else:
        ramp_arrays = _ned_arrays(ramp)
        held = ramp_arrays
        for k, t in enumerate(ramp.t):
            setpoint(t_hold + t, k, hold=False, order=6, source=ramp_arrays, ramp=k)
        for i in range(1, int(math.ceil(settings.start_delay_s / dt - 1e-9))):
            setpoint(t_hold + ramp.duration + i * dt, 0, hold=True, order=6)
    for i in range(int(math.ceil(t_hold / dt - 1e-9))):
        setpoint(i * dt, 0, hold=True, order=1, source=held)
    for k, t in enumerate(setpoints.t):
        setpoint(t0 + t, k, hold=False, order=6, sample=k)
    end = t0 + setpoints.duration
    for i in range(1, int(math.floor(settings.hold_s / dt + 1e-9)) + 1):
        setpoint(end + i * dt, len(setpoints) - 1, hold=True, order=6)
    end += settings.hold_s
    note = (f"(waits for COMMAND_ACK, up to {settings.ack_timeout_s:g} s, holding the first setpoint; refused or "
            f"unanswered: hold {settings.hold_s:g} s, stop)")
    add(settings.preroll_s, 2, "set_mode", mav.command_long_encode(
        target[0], target[1], mavlink2.MAV_CMD_DO_SET_MODE, 0, float(mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
        float(PX4_CUSTOM_MAIN_MODE_OFFBOARD), 0, 0, 0, 0, 0), command="set_mode")
    add(settings.preroll_s, 3, "wait_ack", None, command="set_mode", note=note)
    if settings.arm:
        add(settings.preroll_s, 4, "arm", mav.command_long_encode(
            target[0], target[1], mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0), command="arm")
        add(settings.preroll_s, 5, "wait_ack", None, command="arm", note=note)
    for i in range(int(math.floor(end * settings.heartbeat_hz + 1e-9)) + 1):
        add(i / settings.heartbeat_hz, 0, "heartbeat", _gcs_heartbeat(mav))
    events.sort(key=lambda e: (e[0], e[1]))
    out, waits = [], 0
    for _, _, ev in events:
        out.append(dataclasses.replace(ev, waits=0 if ev.kind == "heartbeat" else waits))
        waits += ev.kind == "wait_ack"
    return out


def _gcs_heartbeat(mav):
    return mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                mavlink2.MAV_STATE_ACTIVE)


def _open(connection: Any, settings: StreamSettings) -> tuple[Any, bool]:
    if not isinstance(connection, str):
        if not callable(getattr(connection, "write", None)):
            raise InputError("stream", "connection", connection, "expected a connection string or an object with "
                             "write(bytes), e.g. a pymavlink mavutil connection")
        return connection, False
    from pymavlink import mavutil

    try:
        conn = mavutil.mavlink_connection(connection, source_system=settings.source_system,
                                          source_component=settings.source_component)
    except (OSError, ValueError) as e:
        raise StreamError(f"cannot open MAVLink connection {connection!r}: {e}") from e
    return conn, True


_V1_START, _V2_START = mavlink2.PROTOCOL_MARKER_V1, mavlink2.PROTOCOL_MARKER_V2
_COMMANDS = {"set_mode": mavlink2.MAV_CMD_DO_SET_MODE, "arm": mavlink2.MAV_CMD_COMPONENT_ARM_DISARM}


class _Link:
    """Sends packed messages on a connection and reads what the autopilot sends back.

    Incoming bytes (``connection.recv()``, non-blocking for pymavlink's UDP/TCP links) are cut into frames here
    and decoded by a private MAVLink 2 parser (it reads MAVLink 1 frames too), so pymavlink's process-wide
    defaults are left alone. A candidate frame that fails to decode (bad CRC, unknown message, bad flags) gives
    up only its start byte and the search for the next start resumes right after it, so a corrupted packet
    cannot swallow the frames behind it; on a UDP link each datagram is framed on its own (PX4 never splits a
    frame across datagrams), so a frame cut short in one datagram does not eat into the next.
    Setpoints go out on one grid of the setpoint period (``last_due + dt``), heartbeats on their own 1/``hz``
    grid, whatever the phase: preroll, COMMAND_ACK waits, trajectory or hold.
    """

    def __init__(self, conn: Any, name: str, settings: StreamSettings, clock: Callable[[], float],
                 sleep: Callable[[float], None], rate_hz: float):
        self.conn, self.name, self.settings, self.clock, self.sleep = conn, name, settings, clock, sleep
        self.dt = 1.0 / rate_hz
        self.can_read = callable(getattr(conn, "recv", None))
        self.sink = _Collector()
        self.packer = mavlink2.MAVLink(self.sink, srcSystem=settings.source_system,
                                       srcComponent=settings.source_component)
        self.parser = mavlink2.MAVLink(None)
        self.rx = bytearray()                        # bytes read and not framed yet (a frame cut across reads)
        self.datagrams = getattr(getattr(conn, "port", None), "type", None) == socket.SOCK_DGRAM
        self.sent: list[tuple[float, str]] = []
        self.lateness = 0.0
        self.last_setpoint: Any = None
        self.last_due = 0.0                          # due time of the last setpoint sent (monotonic)
        self.start: float | None = None              # monotonic time of the stream's start (time 0 of the plan)
        self.next_beat: float | None = None
        self.pending: dict[int, str] = {}          # command id -> kind, awaiting a final COMMAND_ACK
        self.outcomes: dict[str, str] = {}         # kind -> outcome, in the order sent
        self.records: dict[str, list] = {}         # kind -> [sent, ack, outcome, result] (monotonic times)
        self.denied: tuple[str, int] | None = None  # (kind, MAV_RESULT) of the first refusal
        self.timed_out: str | None = None           # the command whose COMMAND_ACK did not come in time
        self.open_loop = False
        self.trajectory_start: float | None = None  # monotonic
        self.autopilot: tuple[int, int] | None = None
        self.autopilot_heartbeats = 0
        self.others: set[tuple[int, int]] = set()   # other autopilots heard (wrong target_system?)
        self.last_beat: float | None = None          # when our last heartbeat went out before the stream (monotonic)
        self.position_ned: tuple[float, float, float] | None = None   # the autopilot's last LOCAL_POSITION_NED
        self.landed_state: int | None = None         # its last EXTENDED_SYS_STATE landed_state
        self.armed: bool | None = None               # its last HEARTBEAT's MAV_MODE_FLAG_SAFETY_ARMED
        self.home_ned: tuple[float, float, float] | None = None       # its last HOME_POSITION (x, y, z)
        self.late_check: Callable[[], PreflightCheck] | None = None   # pre-flight check still due at OFFBOARD
        self.preflight: PreflightCheck | None = None
        self.refused: PreflightCheck | None = None   # the pre-flight check that stopped the stream

    def send(self, kind: str, msg: Any, due: float | None = None) -> None:
        self.packer.send(msg)
        try:
            self.conn.write(self.sink.chunks.pop())
        except OSError as e:
            raise StreamError(f"sending {kind} on {self.name} failed: {e}") from e
        now = self.clock()
        if due is not None:
            self.lateness = max(self.lateness, now - due)
        self.sent.append((now, kind))
        if kind == "setpoint":
            self.last_setpoint = msg
        elif kind in _COMMANDS:
            log.info("sent %s", kind)
            self.outcomes[kind] = ACK_NONE if self.can_read else ACK_UNREAD
            self.records[kind] = [now, None, self.outcomes[kind], None]
            if self.can_read:
                self.pending[_COMMANDS[kind]] = kind

    def poll(self, limit: int = 256) -> None:
        """Read and handle everything waiting on the connection (returns at once when nothing is)."""
        if not self.can_read:
            return
        for _ in range(limit):
            try:
                data = self.conn.recv()
            except OSError as e:
                raise StreamError(f"reading from {self.name} failed: {e}") from e
            if not data:
                return
            self.rx += data
            for msg in self._frames():
                self._handle(msg)
            if self.datagrams:
                self.rx.clear()

    def _frames(self) -> list[Any]:
        """Cut the decodable frames out of ``rx``, resynchronising on the next start byte after a bad one.

        An incomplete frame at the end is kept for the next read, except on a datagram link, where it cannot
        complete (so its start byte is skipped like a bad frame's).
        """
        buf, out, i = self.rx, [], 0
        while True:
            starts = [k for k in (buf.find(_V1_START, i), buf.find(_V2_START, i)) if k >= 0]
            if not starts:
                del buf[:]
                return out
            i = min(starts)
            v2 = buf[i] == _V2_START
            if len(buf) - i < 3:
                if self.datagrams:
                    i += 1
                    continue
                del buf[:i]
                return out
            signed = v2 and buf[i + 2] & mavlink2.MAVLINK_IFLAG_SIGNED
            n = (mavlink2.HEADER_LEN_V2 if v2 else mavlink2.HEADER_LEN_V1) + buf[i + 1] + 2 + \
                (mavlink2.MAVLINK_SIGNATURE_BLOCK_LEN if signed else 0)
            if len(buf) - i < n and not self.datagrams:
                del buf[:i]
                return out
            msg = None
            if len(buf) - i >= n and not (v2 and buf[i + 2] & ~mavlink2.MAVLINK_IFLAG_SIGNED):
                try:
                    msg = self.parser.decode(bytearray(buf[i:i + n]))
                except mavlink2.MAVError:
                    msg = None
            if msg is None or isinstance(msg, mavlink2.MAVLink_unknown):
                i += 1  # not a frame after all: look for the next start right after this one
                continue
            out.append(msg)
            i += n

    def _is_autopilot(self, msg: Any) -> bool:
        return (msg.type != mavlink2.MAV_TYPE_GCS and msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID
                and self.settings.target_system in (0, msg.get_srcSystem()))

    def _from_autopilot(self, msg: Any) -> bool:
        return self.autopilot is not None and msg.get_srcSystem() == self.autopilot[0]

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if self._is_autopilot(msg):
                self.autopilot_heartbeats += 1
                if self.autopilot is None:
                    self.autopilot = (msg.get_srcSystem(), msg.get_srcComponent())
                    log.info("autopilot heartbeat: system %d component %d", *self.autopilot)
                if (msg.get_srcSystem(), msg.get_srcComponent()) == self.autopilot:
                    self.armed = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
            elif msg.type != mavlink2.MAV_TYPE_GCS and msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID:
                self.others.add((msg.get_srcSystem(), msg.get_srcComponent()))
        elif kind == "LOCAL_POSITION_NED" and self._from_autopilot(msg):
            self.position_ned = (float(msg.x), float(msg.y), float(msg.z))
        elif kind == "EXTENDED_SYS_STATE" and self._from_autopilot(msg):
            self.landed_state = int(msg.landed_state)
        elif kind == "HOME_POSITION" and self._from_autopilot(msg):
            self.home_ned = (float(msg.x), float(msg.y), float(msg.z))
        elif kind == "COMMAND_ACK" and msg.command in self.pending:
            if getattr(msg, "target_system", 0) not in (0, self.settings.source_system):
                return  # an answer to another ground station
            if self.settings.target_system not in (0, msg.get_srcSystem()):
                return
            if msg.result == mavlink2.MAV_RESULT_IN_PROGRESS:
                return  # not final; the timeout is not extended
            command = self.pending.pop(msg.command)
            accepted = msg.result == mavlink2.MAV_RESULT_ACCEPTED
            self.outcomes[command] = ACK_ACCEPTED if accepted else ACK_DENIED
            self.records[command][1:] = [self.clock(), self.outcomes[command], int(msg.result)]
            log.log(logging.INFO if accepted else logging.ERROR, "COMMAND_ACK for %s: %s", command,
                    _result_name(msg.result))
            if not accepted and self.denied is None:
                self.denied = (command, int(msg.result))

    def wait_autopilot(self, timeout_s: float) -> float:
        """Send GCS heartbeats and read until the autopilot's HEARTBEAT arrives; the time waited, s."""
        if not self.can_read:
            raise InputError("stream", "wait_heartbeat_s", timeout_s, "this connection cannot be read "
                             "(no recv()); use a pymavlink connection or wait_heartbeat_s = 0")
        start = self.clock()
        deadline, next_beat, period = start + timeout_s, start, 1.0 / self.settings.heartbeat_hz
        while True:
            now = self.clock()
            if now >= next_beat:  # a peer that answers senders (e.g. udpout) learns our address from this
                self.send("heartbeat", _gcs_heartbeat(self.packer))
                self.last_beat = now
                next_beat += period
            self.poll()
            if self.autopilot is not None:
                return self.clock() - start
            if now >= deadline:
                other = (f"; heard autopilot(s) {sorted(self.others)} (system, component): check "
                         "--target-system") if self.others else ""
                raise StreamError(
                    f"no HEARTBEAT from the autopilot (system {self.settings.target_system}) on {self.name} within "
                    f"{timeout_s:g} s{other}. Is PX4 running, and is this its offboard link? PX4 SITL's offboard "
                    "MAVLink instance listens on UDP 14580 and sends to UDP 14540: listen with "
                    "udpin:0.0.0.0:14540 (the default) or send with udpout:127.0.0.1:14580")
            self.sleep(max(0.0, min(0.01, deadline - now, next_beat - now)))

    def read_state(self, timeout_s: float) -> float:
        """Read (heartbeats going on at their rate) until LOCAL_POSITION_NED and EXTENDED_SYS_STATE have both
        arrived, at most ``timeout_s``; the time waited, s."""
        start = self.clock()
        period = 1.0 / self.settings.heartbeat_hz
        while True:
            self.poll()
            now = self.clock()
            if (self.position_ned is not None and self.landed_state is not None) or now >= start + timeout_s:
                return now - start
            if self.last_beat is None or now >= self.last_beat + period:
                self.send("heartbeat", _gcs_heartbeat(self.packer))
                self.last_beat = now
            self.sleep(max(0.0, min(0.01, start + timeout_s - now)))

    # -- pacing

    def _wait(self, due: float, stop: Callable[[], bool] | None = None) -> bool:
        """Read and send due heartbeats until ``due`` (monotonic); True when ``stop()`` came true first."""
        period = 1.0 / self.settings.heartbeat_hz
        while True:
            self.poll()
            if stop is not None and stop():
                return True
            now = self.clock()
            if self.next_beat is not None and now >= self.next_beat:
                self.send("heartbeat", _gcs_heartbeat(self.packer), self.next_beat)
                self.next_beat += period
                continue
            if now >= due:
                return False
            beat = self.next_beat - now if self.next_beat is not None else 0.01
            self.sleep(max(0.0, min(due - now, 0.01, beat)))

    def _send_setpoint(self, msg: Any, due: float, lateness_from: float | None = None) -> None:
        msg.time_boot_ms = int(round((due - self.start) * 1000.0)) & 0xFFFFFFFF
        self.send("setpoint", msg, due if lateness_from is None else max(due, lateness_from))
        self.last_due = due

    def _held(self) -> Any:
        last = self.last_setpoint
        return _setpoint(self.packer, 0, (self.settings.target_system, self.settings.target_component),
                         (last.x, last.y, last.z), np.zeros(3), np.zeros(3), last.yaw, 0.0)

    def hold(self, until: float, stop: Callable[[], bool] | None = None) -> tuple[bool, int]:
        """Hold the last setpoint at rest on the setpoint grid until ``until`` (monotonic) or ``stop()``.

        Returns (stopped, setpoints sent).
        """
        n = 0
        while (due := self.last_due + self.dt) <= until:
            if self._wait(due, stop):
                return True, n
            self._send_setpoint(self._held(), due)
            n += 1
        return self._wait(until, stop), n

    def await_ack(self, command: str) -> tuple[bool, int]:
        """Hold the current setpoint until the final COMMAND_ACK of ``command``, at most ``ack_timeout_s`` after
        it was sent (IN_PROGRESS does not extend that). Returns (answered, setpoints sent meanwhile)."""
        deadline = self.records[command][0] + self.settings.ack_timeout_s
        return self.hold(deadline, stop=lambda: self.outcomes[command] != ACK_NONE)

    def run(self, events: list[StreamEvent], t0: float) -> bool:
        """Send the plan from now, holding the current setpoint at each ``"wait_ack"`` (unless open loop) and
        shifting the rest of the plan by the wait; False when a refusal or a missing ACK stopped it."""
        self.start = self.clock()
        self.next_beat = self.start
        self.last_due = self.start - self.dt
        offset, resumed, decided = 0.0, None, False
        for ev in events:
            if ev.kind == "heartbeat":
                continue  # sent on their own grid by _wait, also during the ACK waits
            if ev.kind == "set_mode" and not decided:   # decided before the OFFBOARD request
                self._wait(self.start + offset + ev.time_s)   # reading until then: has the autopilot spoken?
                decided = True
                self.open_loop = not (self.can_read and self.autopilot is not None)
                if self.open_loop:
                    why = "cannot be read" if not self.can_read else "has not heard the autopilot (wait 0 s)"
                    log.warning("%s %s: OPEN LOOP, no COMMAND_ACK is awaited: OFFBOARD, then the trajectory on "
                                "a fixed schedule, whatever PX4 answers", self.name, why)
                    if self.settings.arm:   # arming needs PX4's acceptance of OFFBOARD, which cannot be known
                        log.error("%s: not arming in open loop: arm only where PX4's COMMAND_ACK can be read",
                                  self.name)
                elif self.late_check is not None:   # the autopilot spoke only after the stream started
                    check = self.late_check()
                    if not check.passed:
                        self.refused = check
                        return False
            if ev.kind == "wait_ack":
                if self.open_loop:
                    continue
                answered, n = self.await_ack(ev.command)
                offset += n * self.dt  # the rest of the plan comes later by the setpoints held meanwhile
                if not answered:
                    self.timed_out = ev.command
                    return False
                if self.denied:
                    return False
                resumed = self.records[ev.command][1]
                while self.start + offset + ev.time_s < resumed:  # the plan resumes no earlier than the ACK
                    due = self.last_due + self.dt
                    self._wait(due)
                    self._send_setpoint(self._held(), due)
                    offset += self.dt
                continue
            due = self.start + offset + ev.time_s
            if self._wait(due, stop=lambda: self.denied is not None):
                return False
            if ev.kind == "setpoint":
                self._send_setpoint(ev.message, due, resumed)
                if ev.sample == 0:
                    self.trajectory_start = due - (ev.time_s - t0)
            elif ev.kind == "arm" and self.open_loop:
                continue                # never armed without OFFBOARD accepted (see above)
            else:
                self.send(ev.kind, ev.message, due if resumed is None else max(due, resumed))
        self.poll()
        return self.denied is None

    def report(self, interrupted: bool, wait_s: float) -> StreamReport:
        sp_times = [s for s, kind in self.sent if kind == "setpoint"]
        rate = (len(sp_times) - 1) / (sp_times[-1] - sp_times[0]) if len(sp_times) > 1 else 0.0
        origin = self.start if self.start is not None else 0.0
        records = tuple(CommandRecord(kind, r[0] - origin, None if r[1] is None else r[1] - origin, r[2], r[3])
                        for kind, r in self.records.items())
        return StreamReport(
            messages_sent=len(self.sent), setpoints_sent=len(sp_times),
            heartbeats_sent=sum(kind == "heartbeat" for _, kind in self.sent),
            commands_sent=tuple(kind for _, kind in self.sent if kind in _COMMANDS),
            duration_s=(self.sent[-1][0] - self.sent[0][0]) if self.sent else 0.0, setpoint_rate_hz=rate,
            max_lateness_s=self.lateness, interrupted=interrupted, acks=tuple(self.outcomes.items()),
            heartbeat_wait_s=wait_s, autopilot=self.autopilot, autopilot_heartbeats=self.autopilot_heartbeats,
            commands=records, open_loop=self.open_loop,
            trajectory_start_s=None if self.trajectory_start is None else float(self.trajectory_start - origin),
            max_setpoint_gap_s=float(np.max(np.diff(sp_times))) if len(sp_times) > 1 else 0.0,
            preflight=self.preflight)


def _result_name(result: int) -> str:
    entry = mavlink2.enums["MAV_RESULT"].get(int(result))
    return entry.name if entry is not None else f"MAV_RESULT {result}"


def _preflight(setpoints: Setpoints, settings: StreamSettings, link: _Link, wait_s: float,
               on_preflight: Callable[[PreflightCheck], None] | None, scene: Any = None) -> Setpoints | None:
    """Read the vehicle's state and check it (or skip in open loop); the takeoff ramp to fly, if any (refused
    when ``scene`` is given and the ramp's horizontal move would not keep its clearance).

    Raises :class:`PreflightError` when refused; nothing has been commanded then."""
    def decided(check: PreflightCheck) -> PreflightCheck:
        link.preflight = check
        log.info("pre-flight: %s", check.summary())
        for note in check.notes:
            log.warning("pre-flight: %s", note)
        if check.refusal:
            log.error("pre-flight check refused the stream: %s", check.refusal)
        if on_preflight is not None:
            on_preflight(check)
        return check

    def judge(state_wait_s: float) -> PreflightCheck:
        return decided(_judge(setpoints, settings, link.position_ned, link.landed_state, link.armed, link.home_ned,
                              state_wait_s))

    link.poll()
    if link.can_read and link.autopilot is not None:
        check = judge(link.read_state(settings.position_timeout_s))
    else:
        why = "the connection cannot be read" if not link.can_read else "no autopilot heard (wait 0 s)"
        refusal = (f"--takeoff needs the vehicle's position, and {why}: wait for the autopilot (--wait-heartbeat)"
                   if settings.takeoff else "")
        if not refusal:
            log.warning("%s: %s: pre-flight checks SKIPPED (vehicle position, landed state); they are made at the "
                        "OFFBOARD request should the autopilot speak by then", link.name, why)
            if link.can_read:
                link.late_check = lambda: judge(0.0)
        first = tuple(float(c) for c in enu_to_ned(setpoints.position[0]))
        check = decided(PreflightCheck(checked=False, first_setpoint_ned=first, refusal=refusal,
                                       notes=(f"open loop: {why}",)))
    ramp = _ramp_from(check, setpoints, settings) if check.takeoff and not check.refusal else None
    if ramp is not None and scene is not None:
        refusal = _ramp_refusal(ramp, scene)
        if refusal:
            check = decided(dataclasses.replace(check, refusal=refusal))
    if check.refusal:
        raise PreflightError(check, link.report(False, wait_s))
    return ramp


def _ramp_refusal(ramp: Setpoints, scene: Any) -> str:
    """Why the takeoff ramp may not be flown in ``scene``, or ``""``: its horizontal move (after the climb, which
    is a take-off and not judged) must keep the scene's clearance and stay inside its bounds."""
    import apf
    import apf.judge

    level = ramp.position[np.abs(ramp.position[:, 2] - ramp.position[-1, 2]) < 1e-9][:, :scene.dimension]
    if not len(level):
        return ""
    verdict = apf.judge_path(scene, level)
    if verdict.ok:
        return ""
    if verdict.problem is apf.judge.Problem.CLEARANCE:
        return (f"the --takeoff ramp's horizontal move to the first setpoint comes {verdict.min_clearance_m:.2f} m "
                f"from an obstacle, below the clearance {scene.clearance:g} m: fly the vehicle near the start first")
    return (f"the --takeoff ramp's horizontal move {verdict.problem} ({verdict.detail}): bring the vehicle inside "
            "the scene's bounds first")


def _ramp_from(check: PreflightCheck, setpoints: Setpoints, settings: StreamSettings) -> Setpoints | None:
    return takeoff_ramp(ned_to_enu(np.asarray(check.position_ned)), setpoints, settings.takeoff_speed_m_s)


def stream_setpoints(setpoints: Setpoints, connection: Any,
                     settings: StreamSettings = StreamSettings(),  # noqa: B008
                     vehicle: Any = None, *, clock: Callable[[], float] = time.monotonic,
                     sleep: Callable[[float], None] = time.sleep,
                     on_preflight: Callable[[PreflightCheck], None] | None = None,
                     scene: Any = None) -> StreamReport:
    """Stream the setpoints to PX4 in real time (the steps of :func:`plan_stream`), starting the trajectory only
    once PX4 has accepted OFFBOARD (and arming).

    1. Limits are checked first (nothing is sent when one fails).
    2. Unless ``settings.wait_heartbeat_s`` is 0, a GCS HEARTBEAT is sent at ``heartbeat_hz`` until a HEARTBEAT
       from the autopilot (``target_system``; not a GCS) arrives; :class:`StreamError` naming the connection if
       none comes within ``wait_heartbeat_s``. This is what catches a wrong port: UDP sends succeed whether or
       not anyone listens.
    3. Pre-flight (:class:`PreflightCheck`, in the report): LOCAL_POSITION_NED and EXTENDED_SYS_STATE are read,
       up to ``position_timeout_s`` (HOME_POSITION and HEARTBEAT's armed flag are kept if they come). The stream
       is refused with :class:`PreflightError` before any setpoint (so no OFFBOARD request, no arm) when no
       position came, when ``landed_state`` is not MAV_LANDED_STATE_IN_AIR, or when the vehicle is farther than
       ``max_start_distance_m`` from the first setpoint (compared in NED). Without EXTENDED_SYS_STATE the position
       alone decides, and a note says so. With ``takeoff`` the vehicle may be on the ground or far: a
       :func:`takeoff_ramp` from its position is planned instead (refused only for a disarmed vehicle on the
       ground without ``arm``), and the preroll and ACK waits hold the ramp's start. In open loop (below) the
       checks are skipped with a warning, and made at the OFFBOARD request from what was read if the autopilot
       has spoken by then; ``takeoff`` is refused there.
    4. The first setpoint is streamed, held at rest, at the setpoint rate (HEARTBEATs at ``heartbeat_hz``) for
       ``preroll_s``; then ``MAV_CMD_DO_SET_MODE`` (OFFBOARD) is sent.
    5. The first setpoint is still held at the rate while its COMMAND_ACK is awaited, up to ``ack_timeout_s``
       (MAV_RESULT_IN_PROGRESS is not final and extends nothing). ACCEPTED: go on. Any other result: hold the
       last setpoint for ``hold_s``, then :class:`CommandDeniedError`. No final ACK in time: nothing more is
       commanded (no arm), the setpoint is held for ``hold_s``, then :class:`CommandTimeoutError` naming the
       connection.
    6. Only with ``settings.arm`` and only once OFFBOARD is accepted: ``MAV_CMD_COMPONENT_ARM_DISARM`` (arm),
       awaited the same way. The stream never sends a disarm.
    7. ``start_delay_s`` more of the held first setpoint (with ``takeoff``: the ramp, then ``start_delay_s`` of
       the first setpoint); then the trajectory's timeline starts: sample ``k`` is due ``t_k`` after that moment
       (monotonic ``clock``); then the last setpoint is held for ``hold_s``.

    The setpoints keep one grid of the setpoint period through every phase, so the rate holds during the waits.
    The report gives, per command, when it was sent and when its ACK came (:attr:`StreamReport.commands`), and
    when the trajectory started.

    Open loop: a connection that cannot be read (an object without ``recv()``), or ``wait_heartbeat_s = 0`` with
    no autopilot HEARTBEAT heard by the OFFBOARD request, cannot wait for ACKs. Then the fixed schedule of
    :func:`plan_stream` without its waits is kept (arm right after OFFBOARD, the trajectory at
    ``preroll_s + start_delay_s``), a warning is logged and the report says ``open_loop``; a refusal that can
    still be read stops the stream as in 4.

    Ctrl-C (KeyboardInterrupt) stops the stream cleanly: nothing more is sent, the connection is closed if it was
    opened here, and the report says ``interrupted``; PX4 then falls back after COM_OF_LOSS_T. The vehicle is
    never disarmed by the stream: it holds the last setpoint until PX4 leaves OFFBOARD.

    PX4 SITL's offboard MAVLink instance listens on UDP 14580 and sends to UDP 14540, where offboard programs
    listen: ``"udpin:0.0.0.0:14540"`` listens there and answers whoever sends (the CLI's default);
    ``"udpout:127.0.0.1:14580"`` sends to PX4's port instead. A ``udpin`` link knows no peer until something
    arrives, so with ``wait_heartbeat_s = 0`` it sends into the void until the autopilot has spoken.

    Parameters
    ----------
    setpoints : Setpoints
    connection : str or file-like
        A pymavlink connection string (e.g. ``"udpin:0.0.0.0:14540"``) or an object with ``write(bytes)`` (and
        ``recv()`` returning the bytes waiting, empty when none, for the heartbeat wait and the ACKs).
    settings : StreamSettings
    vehicle
        Limits to check (see :func:`check_setpoints`).
    clock, sleep
        Monotonic clock (s) and sleep function, replaceable for tests.
    on_preflight
        Called with the :class:`PreflightCheck` as soon as it is decided (passed, refused or skipped), e.g. to
        print it.
    scene : apf.Scene, optional
        The scene the setpoints were checked in: a ``takeoff`` ramp whose horizontal move would come closer to an
        obstacle than its clearance, or leave its bounds, is refused before OFFBOARD.

    Returns
    -------
    StreamReport

    Raises
    ------
    SetpointLimitError, InputError
        Before anything is sent.
    StreamError
        The connection failed, or no autopilot HEARTBEAT came within ``wait_heartbeat_s``.
    PreflightError
        The pre-flight check refused the stream (nothing commanded).
    CommandDeniedError
        PX4 refused OFFBOARD or arming (after the hold).
    CommandTimeoutError
        No final COMMAND_ACK for OFFBOARD or arming within ``ack_timeout_s`` (after the hold).
    """
    check_setpoints(setpoints, vehicle)
    plan_stream(setpoints, settings)   # refuses a rate PX4 cannot take before anything is sent
    conn, owned = _open(connection, settings)
    name = repr(connection) if isinstance(connection, str) else type(connection).__name__
    link = _Link(conn, name, settings, clock, sleep, setpoints.rate_hz)
    interrupted = False
    wait_s = 0.0
    try:
        if settings.wait_heartbeat_s > 0:
            wait_s = link.wait_autopilot(settings.wait_heartbeat_s)
        ramp = _preflight(setpoints, settings, link, wait_s, on_preflight, scene)
        events = plan_stream(setpoints, settings, ramp)
        log.info("streaming %d setpoints at %g Hz on %s; the trajectory starts %g s after the last accepted "
                 "command%s", len(setpoints), setpoints.rate_hz, name, _trajectory_t0(settings, ramp)
                 - settings.preroll_s, " (takeoff ramp first)" if ramp is not None else "")
        if not link.run(events, _trajectory_t0(settings, ramp)):
            if link.refused is not None:   # the late pre-flight check, logged when it was made
                raise PreflightError(link.refused, link.report(False, wait_s))
            if link.denied is not None:
                command, result = link.denied
                log.error("%s refused (%s): holding the last setpoint for %g s", command, _result_name(result),
                          settings.hold_s)
            else:
                command = link.timed_out
                log.error("no COMMAND_ACK for %s within %g s on %s: holding the last setpoint for %g s",
                          command, settings.ack_timeout_s, name, settings.hold_s)
            denied = link.denied
            link.hold(clock() + settings.hold_s + 1e-9)
            if denied is not None:
                raise CommandDeniedError(command, denied[1], _result_name(denied[1]), link.report(False, wait_s),
                                         settings.hold_s)
            raise CommandTimeoutError(command, name, settings.ack_timeout_s, link.report(False, wait_s),
                                      settings.hold_s)
    except KeyboardInterrupt:
        interrupted = True
        log.warning("stream interrupted after %d messages", len(link.sent))
    finally:
        if owned:
            conn.close()
    for command, outcome in link.outcomes.items():
        if outcome == ACK_NONE:
            log.warning("no COMMAND_ACK for %s from the autopilot on %s", command, name)
    return link.report(interrupted, wait_s)
