"""Settings of the MAVLink output: the ids every message carries (:class:`MavlinkIds`) and how the live stream runs
(:class:`StreamSettings`), the one place of their defaults (the ``optplan stream`` options take theirs from here).

Plain dataclasses: importing this module loads no pymavlink.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import TypeGuard

from optplan.errors import InputError

__all__ = ["MAV_COMP_ID_MISSIONPLANNER", "MavlinkIds", "StreamSettings", "SETTING_BOUNDS", "SERIAL_BAUDS",
           "DEFAULT_BAUD", "GIMBAL_PITCH_DEG", "MAX_HELD_SETPOINTS", "check_setting", "check_baud", "check_held"]

MAV_COMP_ID_MISSIONPLANNER = 190
"""MAVLink component id of a mission planner (ground station), the default sender component (pymavlink's
``MAV_COMP_ID_MISSIONPLANNER``, written out here so that the settings load without pymavlink)."""

_IDS = ("target_system", "target_component", "source_system", "source_component")


def _check_ids(source: str, settings: object) -> None:
    for key in _IDS:
        value = getattr(settings, key)
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 255:
            raise InputError(source, key, value, "must be a MAVLink id 0..255")


@dataclass(frozen=True)
class MavlinkIds:
    """The MAVLink ids of the autopilot addressed and of the sender (a ground station by default)."""

    target_system: int = 1
    """MAVLink system id of the autopilot (0: any autopilot)."""
    target_component: int = 1
    """MAVLink component id of the autopilot."""
    source_system: int = 255
    """MAVLink system id of this sender (255: a ground station)."""
    source_component: int = MAV_COMP_ID_MISSIONPLANNER
    """MAVLink component id of this sender."""

    def __post_init__(self) -> None:
        _check_ids("MAVLink ids", self)

    @property
    def target(self) -> tuple[int, int]:
        """``(target_system, target_component)``."""
        return self.target_system, self.target_component


@dataclass(frozen=True)
class Bound:
    """The range a numeric setting must lie in: ``low < v`` (``low_open``) or ``low <= v``, and ``v <= high``."""

    low: float
    high: float
    unit: str
    low_open: bool = False
    why: str = ""
    """What the range rests on, said when a value is refused."""

    def admits(self, value: float) -> bool:
        return (self.low < value if self.low_open else self.low <= value) and value <= self.high

    def text(self) -> str:
        """The range as written in the help and the messages, e.g. ``(1, 60] s``."""
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}] {self.unit}"


SETTING_BOUNDS = {
    "preroll_s": Bound(1.0, 60.0, "s", True, "PX4 needs more than 1 s of setpoints before OFFBOARD"),
    "start_delay_s": Bound(0.0, 60.0, "s"),
    "hold_s": Bound(0.0, 600.0, "s"),
    "wait_heartbeat_s": Bound(0.0, 600.0, "s", why="0: do not wait"),
    "ack_timeout_s": Bound(0.0, 60.0, "s", True, "PX4 answers a command within a second"),
    "heartbeat_hz": Bound(0.5, 10.0, "Hz", why="PX4 counts a ground station lost after a few silent seconds"),
    "max_start_distance_m": Bound(0.0, 100.0, "m", True),
    "position_timeout_s": Bound(0.0, 60.0, "s", True),
    "takeoff_speed_m_s": Bound(0.0, 5.0, "m/s", True, "a gentle takeoff ramp"),
}
"""The range of each numeric :class:`StreamSettings` field (checked at construction and on the command line). The
maxima keep the work a stream implies bounded: the held setpoints of the preroll, start delay and hold are planned
ahead (see :data:`MAX_HELD_SETPOINTS`), and no wait outlasts ten minutes."""

SERIAL_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1000000, 1500000, 2000000,
                3000000)
"""Baud rates a serial connection may use."""

DEFAULT_BAUD = 57600
"""A telemetry radio's (SiK) baud rate; a Pixhawk's USB port is usually given 115200 (USB CDC ignores it)."""

GIMBAL_PITCH_DEG = (-90.0, 30.0)
"""The gimbal pitches a survey may command, degrees (0 horizontal, negative down), as ``optplan survey`` allows
(its ``pitches_deg``)."""

MAX_HELD_SETPOINTS = 40_000
"""Most setpoints the preroll, the start delay and the hold may hold together, ``(preroll_s + start_delay_s +
hold_s) x rate``: every longest time at 50 Hz (36,000), 40 s at 1000 Hz; planned ahead at about 1 KB each."""


def _number(value: object) -> TypeGuard[float]:   # any real number but a bool (int, float, numpy's)
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_setting(name: str, value: object, source: str = "stream settings", key: str | None = None) -> None:
    """Refuse a value of the numeric :class:`StreamSettings` field ``name`` that is not a finite number within
    :data:`SETTING_BOUNDS` (:class:`~optplan.errors.InputError` naming ``source`` and ``key``, default the
    field's name)."""
    bound, key = SETTING_BOUNDS[name], key or name
    if not _number(value) or not bound.admits(value) or not math.isfinite(value):   # admits() first: 10**400
        kind = {"s": "time", "Hz": "rate", "m": "distance", "m/s": "speed"}[bound.unit]
        problem = f"must be a finite {kind} in {bound.text()}"
        raise InputError(source, key, value, problem + (f" ({bound.why})" if bound.why else ""))


def check_baud(value: object, source: str = "stream settings", key: str = "baud") -> None:
    """Refuse a baud rate not in :data:`SERIAL_BAUDS`."""
    if isinstance(value, bool) or not isinstance(value, int) or value not in SERIAL_BAUDS:
        raise InputError(source, key, value, f"expected a serial baud rate, one of {', '.join(map(str, SERIAL_BAUDS))}"
                         f" ({DEFAULT_BAUD} for a telemetry radio, 115200 usual for a Pixhawk's USB port)")


def check_held(settings: StreamSettings, rate_hz: float, source: str = "stream settings",
               key: str = "preroll_s + start_delay_s + hold_s") -> None:
    """Refuse settings that would hold more than :data:`MAX_HELD_SETPOINTS` setpoints at ``rate_hz``."""
    held_s = settings.preroll_s + settings.start_delay_s + settings.hold_s
    if held_s * rate_hz > MAX_HELD_SETPOINTS:
        raise InputError(source, key, held_s, f"{held_s * rate_hz:.0f} setpoints held at {rate_hz:g} Hz, more than "
                         f"{MAX_HELD_SETPOINTS}: hold shorter (at most {MAX_HELD_SETPOINTS / rate_hz:g} s in all at "
                         "this rate) or lower the rate")


@dataclass(frozen=True)
class StreamSettings:
    """How setpoints are streamed to PX4 (see :func:`~optplan.setpoints.offboard.stream_setpoints` for the
    sequence); validated at construction (:class:`~optplan.errors.InputError`): every number finite and within
    :data:`SETTING_BOUNDS`, the switches booleans, the baud rate one of :data:`SERIAL_BAUDS`, the ids 0..255.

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
    :class:`~optplan.setpoints.errors.CommandTimeoutError` (and no arm command after an unanswered OFFBOARD)."""
    wait_heartbeat_s: float = 10.0
    """Longest wait for the autopilot's HEARTBEAT before streaming, s;
    :class:`~optplan.setpoints.errors.StreamError` when none comes. 0: do not wait (a write-only sink, or a peer
    that is not an autopilot); then, unless the autopilot's HEARTBEAT arrives before the OFFBOARD request, the
    commands are sent open loop on the fixed schedule."""
    target_system: int = 1
    """MAVLink system id of the autopilot (0: any autopilot)."""
    target_component: int = 1
    """MAVLink component id of the autopilot."""
    source_system: int = 255
    """MAVLink system id of this sender (255: a ground station)."""
    source_component: int = MAV_COMP_ID_MISSIONPLANNER
    """MAVLink component id of this sender."""
    max_start_distance_m: float = 1.0
    """Pre-flight: the farthest the vehicle (LOCAL_POSITION_NED) may be from the first setpoint, m; farther: the
    stream is refused before OFFBOARD (unless ``takeoff``)."""
    position_timeout_s: float = 3.0
    """Pre-flight: longest wait for LOCAL_POSITION_NED (and EXTENDED_SYS_STATE) after the autopilot's HEARTBEAT,
    s; no position in time: refused ("no position, no offboard")."""
    takeoff: bool = False
    """Instead of refusing a vehicle on the ground or far from the first setpoint, fly a smooth ramp from its
    position to the first setpoint (climb first, then the horizontal move; see
    :func:`~optplan.setpoints.preflight.takeoff_ramp`) after the COMMAND_ACKs and before the trajectory. A
    disarmed vehicle on the ground needs ``arm`` as well."""
    takeoff_speed_m_s: float = 1.0
    """Peak speed of the takeoff ramp, m/s (its peak acceleration is this per second, 1 m/s² at 1 m/s)."""
    baud: int = DEFAULT_BAUD
    """Baud rate of a serial connection (``/dev/tty...``): 57600 for a telemetry radio (SiK), 115200 usual for a
    Pixhawk's USB port (USB CDC ignores it); one of :data:`SERIAL_BAUDS`. Unused on UDP and TCP."""

    def __post_init__(self) -> None:
        for key in SETTING_BOUNDS:
            check_setting(key, getattr(self, key))
        for key in ("arm", "takeoff"):
            if not isinstance(getattr(self, key), bool):
                raise InputError("stream settings", key, getattr(self, key), "must be True or False")
        check_baud(self.baud)
        _check_ids("stream settings", self)

    @property
    def ids(self) -> MavlinkIds:
        """The MAVLink ids of the autopilot and of this sender."""
        return MavlinkIds(self.target_system, self.target_component, self.source_system, self.source_component)
