"""Setpoints for PX4 over MAVLink: ``SET_POSITION_TARGET_LOCAL_NED`` messages, ``.tlog`` files and a live
offboard stream.

The messages carry position, velocity, acceleration, yaw and yaw rate in ``MAV_FRAME_LOCAL_NED`` (converted from
optplan's ENU by :mod:`optplan.setpoints.frames`, the only place that knows both frames). The type_mask bits
1..256, 1024 and 2048 each say "ignore this field"; bit 512 is not an ignore bit but ``FORCE_SET`` ("the
acceleration fields are a force"). We use every field and mean acceleration, so no bit is set:
``TYPE_MASK = 0`` (position + velocity + acceleration + yaw + yaw rate, force bit 512 clear).

Messages are packed as MAVLink 2 with pymavlink's ``common`` dialect.
"""

from __future__ import annotations

import logging
import math
import os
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
from optplan.setpoints.errors import StreamError
from optplan.setpoints.frames import enu_to_ned, yaw_enu_to_ned
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.sampling import Setpoints

__all__ = ["TYPE_MASK", "FRAME", "write_tlog", "read_tlog", "StreamSettings", "StreamEvent", "StreamReport",
           "plan_stream", "stream_setpoints"]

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
    """How setpoints are streamed to PX4 (see :func:`stream_setpoints` for the sequence)."""

    preroll_s: float = 1.5
    """Time the first setpoint is streamed before OFFBOARD is requested, s; PX4 wants more than 1 s."""
    start_delay_s: float = 1.0
    """Time the first setpoint is still held after the mode (and arm) commands before the trajectory starts, s."""
    hold_s: float = 3.0
    """Time the last setpoint is held after the end of the trajectory, s."""
    heartbeat_hz: float = 1.0
    """Rate of the sender's HEARTBEAT, Hz."""
    arm: bool = False
    """Send ``MAV_CMD_COMPONENT_ARM_DISARM`` (arm) right after the OFFBOARD request."""
    target_system: int = 1
    """MAVLink system id of the autopilot."""
    target_component: int = 1
    """MAVLink component id of the autopilot."""
    source_system: int = 255
    """MAVLink system id of this sender (255: a ground station)."""
    source_component: int = mavlink2.MAV_COMP_ID_MISSIONPLANNER
    """MAVLink component id of this sender."""

    def __post_init__(self):
        src = "stream settings"
        if not (math.isfinite(self.preroll_s) and self.preroll_s > 1.0):
            raise InputError(src, "preroll_s", self.preroll_s, "PX4 needs more than 1 s of setpoints before OFFBOARD")
        for key in ("start_delay_s", "hold_s"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(src, key, value, "must be a finite time >= 0 s")
        if not (math.isfinite(self.heartbeat_hz) and self.heartbeat_hz > 0):
            raise InputError(src, "heartbeat_hz", self.heartbeat_hz, "must be a finite rate > 0 Hz (e.g. 1)")
        for key in ("target_system", "target_component", "source_system", "source_component"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 255:
                raise InputError(src, key, value, "must be a MAVLink id 0..255")


@dataclass(frozen=True)
class StreamEvent:
    """One message of the stream, due ``time_s`` after the stream starts."""

    time_s: float
    """Due time from the start of the stream, s."""
    kind: str
    """``"heartbeat"``, ``"setpoint"``, ``"set_mode"`` or ``"arm"``."""
    message: Any
    """The pymavlink message (packed when sent)."""


@dataclass(frozen=True)
class StreamReport:
    """What :func:`stream_setpoints` did."""

    messages_sent: int
    """All messages sent."""
    setpoints_sent: int
    """SET_POSITION_TARGET_LOCAL_NED messages sent."""
    heartbeats_sent: int
    """HEARTBEAT messages sent."""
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


def plan_stream(setpoints: Setpoints, settings: StreamSettings = StreamSettings()) -> list[StreamEvent]:  # noqa: B008
    """Every message of the stream with its due time, in the order it is sent.

    The sequence, from ``T0 = preroll_s + start_delay_s``:

    1. HEARTBEAT (MAV_TYPE_GCS) at ``heartbeat_hz`` from 0 to the end;
    2. the first setpoint held (zero velocity, acceleration and yaw rate) at the setpoint rate from 0 to ``T0``;
    3. at ``preroll_s``: ``MAV_CMD_DO_SET_MODE`` (176; param1 = 1, custom mode enabled; param2 = 6, OFFBOARD),
       then, only with ``settings.arm``, ``MAV_CMD_COMPONENT_ARM_DISARM`` (400; param1 = 1);
    4. sample ``k`` of the setpoints at ``T0 + t_k``;
    5. the last setpoint held (zero velocity, acceleration and yaw rate) at the setpoint rate for ``hold_s``.
    """
    if setpoints.rate_hz <= 2.0 or (len(setpoints) > 1 and float(np.max(np.diff(setpoints.t))) >= 0.5):
        raise InputError("stream", "rate_hz", setpoints.rate_hz, "PX4 offboard needs setpoints faster than 2 Hz")
    mav = mavlink2.MAVLink(_Collector(), srcSystem=settings.source_system, srcComponent=settings.source_component)
    target = (settings.target_system, settings.target_component)
    dt = 1.0 / setpoints.rate_hz
    t0 = settings.preroll_s + settings.start_delay_s
    p, v, a, yaw, yaw_rate = _ned_arrays(setpoints)
    zero = np.zeros(3)
    events: list[tuple[float, int, StreamEvent]] = []

    def add(when: float, order: int, kind: str, msg) -> None:
        events.append((when, order, StreamEvent(when, kind, msg)))

    def setpoint(when: float, k: int, hold: bool) -> None:
        msg = _setpoint(mav, round(when * 1000.0), target, p[k], zero if hold else v[k], zero if hold else a[k],
                        yaw[k], 0.0 if hold else yaw_rate[k])
        add(when, 1, "setpoint", msg)

    for i in range(int(math.ceil(t0 / dt - 1e-9))):
        setpoint(i * dt, 0, hold=True)
    for k, t in enumerate(setpoints.t):
        setpoint(t0 + t, k, hold=False)
    end = t0 + setpoints.duration
    for i in range(1, int(math.floor(settings.hold_s / dt + 1e-9)) + 1):
        setpoint(end + i * dt, len(setpoints) - 1, hold=True)
    end += settings.hold_s
    add(settings.preroll_s, 2, "set_mode", mav.command_long_encode(
        target[0], target[1], mavlink2.MAV_CMD_DO_SET_MODE, 0, float(mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
        float(PX4_CUSTOM_MAIN_MODE_OFFBOARD), 0, 0, 0, 0, 0))
    if settings.arm:
        add(settings.preroll_s, 3, "arm", mav.command_long_encode(
            target[0], target[1], mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    for i in range(int(math.floor(end * settings.heartbeat_hz + 1e-9)) + 1):
        add(i / settings.heartbeat_hz, 0, "heartbeat", mav.heartbeat_encode(
            mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, mavlink2.MAV_STATE_ACTIVE))
    events.sort(key=lambda e: (e[0], e[1]))
    return [e[2] for e in events]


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


def stream_setpoints(setpoints: Setpoints, connection: Any,
                     settings: StreamSettings = StreamSettings(),  # noqa: B008
                     vehicle: Any = None, *, clock: Callable[[], float] = time.monotonic,
                     sleep: Callable[[float], None] = time.sleep) -> StreamReport:
    """Stream the setpoints to PX4 in real time (the sequence of :func:`plan_stream`).

    Limits are checked first (nothing is sent when one fails). Each message is sent at its due time on the
    monotonic ``clock``. Ctrl-C (KeyboardInterrupt) stops the stream cleanly: nothing more is sent, the
    connection is closed if it was opened here, and the report says ``interrupted``; PX4 then falls back after
    COM_OF_LOSS_T. The vehicle is never disarmed by the stream: it holds the last setpoint until PX4 leaves
    OFFBOARD.

    Parameters
    ----------
    setpoints : Setpoints
    connection : str or file-like
        A pymavlink connection string (e.g. ``"udpout:127.0.0.1:14540"``) or an object with ``write(bytes)``.
    settings : StreamSettings
    vehicle
        Limits to check (see :func:`check_setpoints`).
    clock, sleep
        Monotonic clock (s) and sleep function, replaceable for tests.

    Raises
    ------
    SetpointLimitError, InputError, StreamError
    """
    check_setpoints(setpoints, vehicle)
    events = plan_stream(setpoints, settings)
    # pack everything up front (sequence numbers in send order) so that sending is one socket write each
    sink = _Collector()
    packer = mavlink2.MAVLink(sink, srcSystem=settings.source_system, srcComponent=settings.source_component)
    for ev in events:
        packer.send(ev.message)
    packets = sink.chunks
    conn, owned = _open(connection, settings)
    sent: list[tuple[float, str]] = []
    lateness = 0.0
    interrupted = False
    log.info("streaming %d messages over %.2f s (%d setpoints at %g Hz)", len(events), events[-1].time_s,
             len(setpoints), setpoints.rate_hz)
    try:
        start = clock()
        for ev, packet in zip(events, packets, strict=True):
            due = start + ev.time_s
            while (now := clock()) < due:
                sleep(min(due - now, 0.05))
            try:
                conn.write(packet)
            except OSError as e:
                raise StreamError(f"sending {ev.kind} failed: {e}") from e
            sent_at = clock()
            lateness = max(lateness, sent_at - due)
            sent.append((sent_at, ev.kind))
            if ev.kind in ("set_mode", "arm"):
                log.info("sent %s at %.3f s", ev.kind, ev.time_s)
    except KeyboardInterrupt:
        interrupted = True
        log.warning("stream interrupted after %d of %d messages", len(sent), len(events))
    finally:
        if owned:
            conn.close()
    sp_times = [s for s, kind in sent if kind == "setpoint"]
    rate = (len(sp_times) - 1) / (sp_times[-1] - sp_times[0]) if len(sp_times) > 1 else 0.0
    return StreamReport(messages_sent=len(sent), setpoints_sent=len(sp_times),
                        heartbeats_sent=sum(kind == "heartbeat" for _, kind in sent),
                        commands_sent=tuple(kind for _, kind in sent if kind in ("set_mode", "arm")),
                        duration_s=(sent[-1][0] - sent[0][0]) if sent else 0.0, setpoint_rate_hz=rate,
                        max_lateness_s=lateness, interrupted=interrupted)
