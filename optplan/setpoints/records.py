"""The records of a stream: what is planned to be sent (:class:`StreamEvent`), what the autopilot said of itself
(:class:`VehicleState`), what the pre-flight check read and decided (:class:`PreflightCheck`) and what the stream did
(:class:`CommandRecord`, :class:`StreamReport`). Plain data that :mod:`~optplan.setpoints.link`,
:mod:`~optplan.setpoints.preflight` and :mod:`~optplan.setpoints.offboard` share, so none of them imports another
for its types.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from optplan.setpoints.tlog import enum_name

__all__ = ["ACK_ACCEPTED", "ACK_DENIED", "ACK_NONE", "ACK_UNREAD", "StreamEvent", "VehicleState", "PreflightCheck",
           "CommandRecord", "StreamReport", "landed_name"]

ACK_ACCEPTED, ACK_DENIED, ACK_NONE, ACK_UNREAD = "accepted", "denied", "no-ack", "unread"
"""Values of :attr:`StreamReport.acks`: COMMAND_ACK MAV_RESULT_ACCEPTED; any other final result (DENIED,
TEMPORARILY_REJECTED, UNSUPPORTED, FAILED, CANCELLED); no final COMMAND_ACK (within ``ack_timeout_s`` when it was
awaited, else before the stream ended); a write-only connection that cannot be read."""


@dataclass(frozen=True)
class StreamEvent:
    """One step of the stream, due ``time_s`` after the stream starts if every COMMAND_ACK came at once."""

    time_s: float
    """Due time from the start of the stream, s, not counting the COMMAND_ACK waits before it (``waits``)."""
    kind: str
    """``"heartbeat"``, ``"setpoint"``, ``"set_mode"``, ``"arm"``, ``"camera"``, ``"gimbal"`` or ``"wait_ack"`` (no
    message: hold the current setpoint until the COMMAND_ACK of ``command``, up to ``ack_timeout_s``)."""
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
    """Index of the takeoff ramp sample this setpoint carries (see
    :func:`~optplan.setpoints.preflight.takeoff_ramp`); ``None`` otherwise."""
    note: str = ""
    """What a ``"wait_ack"`` does, for a printed schedule."""


def landed_name(state: int | None) -> str:
    """``MAV_LANDED_STATE_*`` name of ``state``, or why it is unknown."""
    return "unknown (no EXTENDED_SYS_STATE)" if state is None else enum_name("MAV_LANDED_STATE", state)


def _xyz(v: Iterable[float]) -> str:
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
        return landed_name(self.landed_state)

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


@dataclass(frozen=True)
class StreamReport:
    """What :func:`~optplan.setpoints.offboard.stream_setpoints` did."""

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
    schedule of :func:`~optplan.setpoints.offboard.plan_stream`."""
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


@dataclass
class VehicleState:
    """The autopilot's last word on itself (``None``: not heard yet); positions are PX4's local NED, m."""

    position_ned: tuple[float, float, float] | None = None
    """Its last LOCAL_POSITION_NED."""
    landed_state: int | None = None
    """Its last EXTENDED_SYS_STATE ``landed_state``."""
    armed: bool | None = None
    """Its last HEARTBEAT's MAV_MODE_FLAG_SAFETY_ARMED."""
    home_ned: tuple[float, float, float] | None = None
    """Its last HOME_POSITION (x, y, z)."""

    @property
    def complete(self) -> bool:
        """Both the position and the landed state have come."""
        return self.position_ned is not None and self.landed_state is not None
