"""Settings of the MAVLink output: the ids every message carries (:class:`MavlinkIds`) and how the live stream runs
(:class:`StreamSettings`), the one place of their defaults (the ``optplan stream`` options take theirs from here).

Plain dataclasses: importing this module loads no pymavlink.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from optplan.errors import InputError

__all__ = ["MAV_COMP_ID_MISSIONPLANNER", "MavlinkIds", "StreamSettings"]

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

    def __post_init__(self):
        _check_ids("MAVLink ids", self)

    @property
    def target(self) -> tuple[int, int]:
        """``(target_system, target_component)``."""
        return self.target_system, self.target_component


# field: (what a finite value must satisfy, the message when it does not), checked in this order
_TIME = "must be a finite time >= 0 s"
_RULES = {
    "preroll_s": (lambda v: v > 1.0, "PX4 needs more than 1 s of setpoints before OFFBOARD"),
    "start_delay_s": (lambda v: v >= 0, _TIME),
    "hold_s": (lambda v: v >= 0, _TIME),
    "wait_heartbeat_s": (lambda v: v >= 0, _TIME),
    "ack_timeout_s": (lambda v: v > 0, "must be a finite time > 0 s (e.g. 3)"),
    "heartbeat_hz": (lambda v: v > 0, "must be a finite rate > 0 Hz (e.g. 1)"),
    "max_start_distance_m": (lambda v: v > 0, "must be a finite distance > 0 m (e.g. 1)"),
    "position_timeout_s": (lambda v: v > 0, "must be a finite time > 0 s (e.g. 3)"),
    "takeoff_speed_m_s": (lambda v: 0 < v <= 5, "must be a gentle speed in (0, 5] m/s (e.g. 1)"),
}


@dataclass(frozen=True)
class StreamSettings:
    """How setpoints are streamed to PX4 (see :func:`~optplan.setpoints.offboard.stream_setpoints` for the
    sequence); validated at construction (:class:`~optplan.errors.InputError`).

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

    def __post_init__(self):
        for key, (ok, problem) in _RULES.items():
            value = getattr(self, key)
            if not (math.isfinite(value) and ok(value)):
                raise InputError("stream settings", key, value, problem)
        _check_ids("stream settings", self)

    @property
    def ids(self) -> MavlinkIds:
        """The MAVLink ids of the autopilot and of this sender."""
        return MavlinkIds(self.target_system, self.target_component, self.source_system, self.source_component)
