"""Setpoints streamed live to PX4 in OFFBOARD mode over MAVLink: the plan of the stream (:func:`plan_stream`) and
the stream itself (:func:`stream_setpoints`).

Reaching PX4: PX4 SITL's offboard MAVLink instance listens on UDP 14580 and sends to UDP 14540, where offboard
programs (MAVSDK, MAVROS, this stream) listen. :func:`stream_setpoints` therefore listens with
``udpin:0.0.0.0:14540`` by default in the CLI and answers whoever sends (``udpout:127.0.0.1:14580`` reaches the
same instance by sending first). It waits for the autopilot's HEARTBEAT before streaming, so a wrong port fails
instead of "succeeding" into the void. A Pixhawk on USB or a telemetry radio is a serial device (``/dev/ttyACM0``,
``/dev/ttyUSB0``), opened with pyserial at :attr:`StreamSettings.baud`; connection strings are checked by
:func:`~optplan.setpoints.link.parse_connection` (nothing else pymavlink would open: no log replay, no program).

The handshake is closed loop: the first setpoint is streamed for ``preroll_s``, OFFBOARD is requested, and the
first setpoint is held (at the setpoint rate, heartbeats going on) until PX4's COMMAND_ACK; arming is requested
only once OFFBOARD is accepted and awaited the same way, and the trajectory's timeline starts ``start_delay_s``
after the last accepted command. A refusal or a missing ACK (``ack_timeout_s``) holds the setpoint for
``hold_s``, then stops with :class:`~optplan.setpoints.errors.CommandDeniedError` or
:class:`~optplan.setpoints.errors.CommandTimeoutError`. A connection that cannot be read keeps the open-loop
schedule of :func:`plan_stream` (arm right after OFFBOARD, trajectory at a fixed time) and says so.

Pre-flight (:mod:`optplan.setpoints.preflight`): before any setpoint the stream reads LOCAL_POSITION_NED and
EXTENDED_SYS_STATE and refuses a vehicle with no position, not airborne, or farther than ``max_start_distance_m``
from the first setpoint; ``takeoff`` flies a smooth ramp to the first setpoint instead
(:func:`~optplan.setpoints.preflight.takeoff_ramp`), after the COMMAND_ACKs.

The messages are those of :mod:`optplan.setpoints.tlog`; the state machine that sends and reads them is
:class:`optplan.setpoints.link.Link`; the settings are :class:`~optplan.setpoints.stream_settings.StreamSettings`.
"""

from __future__ import annotations

import errno
import logging
import math
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from optplan.errors import InputError
from optplan.px4.parameters import Parameter
from optplan.setpoints.errors import CommandDeniedError, CommandTimeoutError
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.link import (
    ACK_NONE,
    Clock,
    Link,
    StreamReport,
    check_serial_rate,
    open_serial,
    parse_connection,
)
from optplan.setpoints.preflight import PreflightError, run_preflight
from optplan.setpoints.records import PreflightCheck, StreamEvent
from optplan.setpoints.sampling import Setpoints
from optplan.setpoints.stream_settings import GIMBAL_PITCH_DEG, StreamSettings, check_held
from optplan.setpoints.tlog import (
    NedTrack,
    PacketSink,
    SetpointState,
    arm_command,
    camera_shot,
    encode_setpoint,
    enum_name,
    gcs_heartbeat,
    gimbal_control,
    gimbal_pitch,
    packer,
    set_mode_offboard,
)

__all__ = ["CameraPlan", "StreamEvent", "StreamHooks", "plan_stream", "stream_setpoints", "CAMERA_COMMANDS"]

CAMERA_COMMANDS = ("digicam", "capture")
"""How a photo is commanded: ``MAV_CMD_DO_DIGICAM_CONTROL`` to PX4's camera trigger driver, or
``MAV_CMD_IMAGE_START_CAPTURE`` to a MAVLink camera (see :func:`optplan.setpoints.tlog.camera_shot`)."""

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StreamHooks:
    """What :func:`stream_setpoints` calls besides the connection: its clock and sleep (replaceable for tests) and
    the caller's pre-flight callback."""

    clock: Callable[[], float] = time.monotonic
    """Monotonic clock, s."""
    sleep: Callable[[float], None] = time.sleep
    """Sleeps for the time it is given, s."""
    on_preflight: Callable[[PreflightCheck], None] | None = None
    """Called with the :class:`~optplan.setpoints.preflight.PreflightCheck` as soon as it is decided (passed,
    refused or skipped), e.g. to print it; ``None``: nothing is called."""


@dataclass(frozen=True)
class CameraPlan:
    """The photos of a survey on the setpoints' clock (``photos.csv`` of ``optplan survey``), sent with the stream.

    Each photo is one camera command at its time (``command``, one of :data:`CAMERA_COMMANDS`); the gimbal's
    pitch and yaw are commanded at the start of the trajectory and, where either changes, halfway between the two
    photos.
    """

    t: np.ndarray
    """Photo times, s, increasing."""
    pitch_deg: np.ndarray
    """Gimbal pitch of each photo, degrees, within
    :data:`~optplan.setpoints.stream_settings.GIMBAL_PITCH_DEG`."""
    command: str = "digicam"
    parameters: tuple[Parameter, ...] = ()
    """The PX4 parameters these commands need (the camera trigger driver's, the gimbal manager's): read back from
    the vehicle before anything is commanded, and the stream refused when they differ."""
    gimbal_yaw_deg: np.ndarray | None = None
    """Gimbal yaw of each photo from the vehicle's heading, degrees, positive to the right (convergent views), within
    -180..180; ``None``: 0 for every photo."""

    def __post_init__(self) -> None:
        try:
            t, pitch = np.asarray(self.t, dtype=float), np.asarray(self.pitch_deg, dtype=float)
        except (TypeError, ValueError):
            raise InputError("camera plan", "t, pitch_deg", (self.t, self.pitch_deg), "expected numbers") from None
        if t.ndim != 1 or t.shape != pitch.shape or not len(t) or not np.all(np.isfinite(t)) or np.any(
                np.diff(t) <= 0) or t[0] < 0:
            raise InputError("camera plan", "t", self.t, "expected increasing photo times >= 0 s, one pitch each")
        low, high = GIMBAL_PITCH_DEG
        if not np.all((low <= pitch) & (pitch <= high)):
            raise InputError("camera plan", "pitch_deg", self.pitch_deg, f"expected gimbal pitches in "
                             f"{low:g}..{high:g} degrees (0 horizontal, negative down)")
        if self.command not in CAMERA_COMMANDS:
            raise InputError("camera plan", "command", self.command, f"expected one of {', '.join(CAMERA_COMMANDS)}")
        yaw = np.zeros_like(t) if self.gimbal_yaw_deg is None else np.asarray(self.gimbal_yaw_deg, dtype=float)
        if yaw.shape != t.shape or not np.all(np.abs(yaw) <= 180):
            raise InputError("camera plan", "gimbal_yaw_deg", self.gimbal_yaw_deg, "expected one gimbal yaw per photo, "
                             "degrees in -180..180 from the vehicle's heading")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "pitch_deg", pitch)
        object.__setattr__(self, "gimbal_yaw_deg", yaw)

    def gimbal(self) -> list[tuple[float, float, float]]:
        """``(time, pitch, yaw)`` of each gimbal command (degrees; the yaw from the vehicle's heading)."""
        yaw = np.zeros_like(self.t) if self.gimbal_yaw_deg is None else self.gimbal_yaw_deg
        out = [(0.0, float(self.pitch_deg[0]), float(yaw[0]))]
        changes = (np.diff(self.pitch_deg) != 0) | (np.diff(yaw) != 0)
        for k in np.flatnonzero(changes) + 1:
            out.append((0.5 * float(self.t[k - 1] + self.t[k]), float(self.pitch_deg[k]), float(yaw[k])))
        return out


# ------------------------------------------------------------------------------------------------------- the plan

# order of the events at equal times: heartbeat, preroll setpoint, set_mode, its wait, arm, its wait, the rest
_HEARTBEAT, _PREROLL, _SET_MODE, _SET_MODE_WAIT, _ARM, _ARM_WAIT, _FLIGHT = range(7)


class _Schedule:
    """The events of a plan being built, each with its order among events of the same time."""

    def __init__(self, settings: StreamSettings, rate_hz: float):
        self.settings, self.dt = settings, 1.0 / rate_hz
        self.mav, self.target = packer(PacketSink(), settings.ids), settings.ids.target
        self.events: list[tuple[float, int, str, Any, dict[str, Any]]] = []   # made StreamEvents once ordered

    def add(self, when: float, order: int, kind: str, msg: Any, **kw: Any) -> None:
        self.events.append((when, order, kind, msg, kw))

    def setpoint(self, when: float, order: int, state: SetpointState, **kw: Any) -> None:
        """A setpoint of ``state`` (see :meth:`NedTrack.state`) due ``when``."""
        msg = encode_setpoint(self.mav, round(when * 1000.0), self.target, state)
        self.add(when, order, "setpoint", msg, **kw)

    def ramp(self, ramp: Setpoints, start: float, first: SetpointState) -> NedTrack:
        """The takeoff ramp from ``start``, then the first setpoint (``first``, at rest) held ``start_delay_s``;
        the ramp's track."""
        track = NedTrack.of(ramp)
        for k, t in enumerate(ramp.t):
            self.setpoint(start + t, _FLIGHT, track.state(k), ramp=k)
        for i in range(1, int(math.ceil(self.settings.start_delay_s / self.dt - 1e-9))):
            self.setpoint(start + ramp.duration + i * self.dt, _FLIGHT, first)
        return track

    def commands(self) -> None:
        """OFFBOARD at ``preroll_s`` and, with ``arm``, arming, each followed by the wait for its ACK."""
        settings, target = self.settings, self.settings.ids.target
        note = (f"(waits for COMMAND_ACK, up to {settings.ack_timeout_s:g} s, holding the first setpoint; refused "
                f"or unanswered: hold {settings.hold_s:g} s, stop)")
        self.add(settings.preroll_s, _SET_MODE, "set_mode", set_mode_offboard(self.mav, target), command="set_mode")
        self.add(settings.preroll_s, _SET_MODE_WAIT, "wait_ack", None, command="set_mode", note=note)
        if settings.arm:
            self.add(settings.preroll_s, _ARM, "arm", arm_command(self.mav, target), command="arm")
            self.add(settings.preroll_s, _ARM_WAIT, "wait_ack", None, command="arm", note=note)

    def heartbeats(self, end: float) -> None:
        """HEARTBEATs at ``heartbeat_hz`` from 0 to ``end``."""
        hz = self.settings.heartbeat_hz
        for i in range(int(math.floor(end * hz + 1e-9)) + 1):
            self.add(i / hz, _HEARTBEAT, "heartbeat", gcs_heartbeat(self.mav))

    def ordered(self) -> list[StreamEvent]:
        """The events in time order, each with the number of ACK waits before it."""
        out, waits = [], 0
        for when, _, kind, msg, kw in sorted(self.events, key=lambda e: (e[0], e[1])):
            out.append(StreamEvent(when, kind, msg, waits=0 if kind == "heartbeat" else waits, **kw))
            waits += kind == "wait_ack"
        return out


def _trajectory_t0(settings: StreamSettings, ramp: Setpoints | None) -> float:
    """Plan time of the trajectory's first sample (COMMAND_ACK waits not counted)."""
    t0 = settings.preroll_s + settings.start_delay_s
    return t0 if ramp is None else t0 + ramp.duration + settings.start_delay_s


def _check_rate(setpoints: Setpoints) -> None:
    if setpoints.rate_hz <= 2.0 or (len(setpoints) > 1 and float(np.max(np.diff(setpoints.t))) >= 0.5):
        raise InputError("stream", "rate_hz", setpoints.rate_hz, "PX4 offboard needs setpoints faster than 2 Hz")


def plan_stream(setpoints: Setpoints, settings: StreamSettings = StreamSettings(),  # noqa: B008 (frozen)
                ramp: Setpoints | None = None, camera: CameraPlan | None = None) -> list[StreamEvent]:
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
    5. the last setpoint held (zero velocity, acceleration and yaw rate) at the setpoint rate for ``hold_s``;
    6. with a ``camera`` plan, at ``T0 + t`` of each photo its camera command (``"camera"``) and at ``T0 + t`` of
       each gimbal change the gimbal command (``"gimbal"``; before the first, gimbal control taken for the stream's
       own ids, ``MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE``); none waits for an ACK.

    With a takeoff ``ramp`` (:func:`~optplan.setpoints.preflight.takeoff_ramp`, from the vehicle's position to the
    first setpoint), steps 2 and 3 hold the ramp's start instead; its samples (``StreamEvent.ramp``) follow at
    ``T0 + t_k``, then the first setpoint is held ``start_delay_s`` more before the trajectory (at
    ``T0 + ramp duration + start_delay_s``).

    Without the ``"wait_ack"`` steps this is the open-loop schedule, used when the connection cannot be read
    (see :func:`stream_setpoints`). The wait for the autopilot's HEARTBEAT
    (:attr:`StreamSettings.wait_heartbeat_s`) and the pre-flight check come before time 0 and are not part of
    this plan.

    Parameters
    ----------
    setpoints : Setpoints
        Faster than 2 Hz (:class:`~optplan.errors.InputError` otherwise).
    settings : StreamSettings
        Holding at most :data:`~optplan.setpoints.stream_settings.MAX_HELD_SETPOINTS` setpoints at the setpoints'
        rate in the preroll, the start delay and the hold (:class:`~optplan.errors.InputError` otherwise).
    ramp : Setpoints, optional
        The takeoff ramp flown before the trajectory.
    camera : CameraPlan, optional
        The photos to take (a survey's).

    Returns
    -------
    list of StreamEvent
    """
    _check_rate(setpoints)
    check_held(settings, setpoints.rate_hz)
    plan = _Schedule(settings, setpoints.rate_hz)
    t_hold = settings.preroll_s + settings.start_delay_s   # end of the first hold
    t0 = _trajectory_t0(settings, ramp)
    track = NedTrack.of(setpoints)
    held = track if ramp is None else plan.ramp(ramp, t_hold, track.state(0, hold=True))
    for i in range(int(math.ceil(t_hold / plan.dt - 1e-9))):
        plan.setpoint(i * plan.dt, _PREROLL, held.state(0, hold=True))
    for k, t in enumerate(setpoints.t):
        plan.setpoint(t0 + t, _FLIGHT, track.state(k), sample=k)
    end = t0 + setpoints.duration
    for i in range(1, int(math.floor(settings.hold_s / plan.dt + 1e-9)) + 1):
        plan.setpoint(end + i * plan.dt, _FLIGHT, track.state(len(setpoints) - 1, hold=True))
    plan.commands()
    if camera is not None:
        ids = settings.ids
        target = ids.target
        for i, (when, pitch, yaw) in enumerate(camera.gimbal()):
            if i == 0:          # control of PX4's gimbal manager first: it denies a pitch from anyone else
                plan.add(t0 + when, _FLIGHT, "gimbal", gimbal_control(plan.mav, target, (ids.source_system,
                                                                                          ids.source_component)))
            plan.add(t0 + when, _FLIGHT, "gimbal", gimbal_pitch(plan.mav, target, pitch, yaw))
        for k, when in enumerate(camera.t):
            plan.add(t0 + when, _FLIGHT, "camera", camera_shot(plan.mav, target, camera.command, k + 1))
    plan.heartbeats(end + settings.hold_s)
    return plan.ordered()


# ----------------------------------------------------------------------------------------------------- the stream

def _hooks(hooks: StreamHooks | None) -> StreamHooks:
    """The hooks given, or the defaults for ``None``."""
    if hooks is None:
        return StreamHooks()
    if not isinstance(hooks, StreamHooks):
        raise InputError("stream", "hooks", hooks, "expected StreamHooks (clock, sleep, on_preflight) or None")
    return hooks


def _open(connection: Any, settings: StreamSettings) -> tuple[Any, bool]:
    """The connection to write to, and whether it was opened here (and is to be closed here).

    A string is checked first (:func:`~optplan.setpoints.link.parse_connection`); a serial device is opened with
    pyserial at ``settings.baud``, a network connection with pymavlink after its host name is looked up.
    """
    if not isinstance(connection, str):
        if not callable(getattr(connection, "write", None)):
            raise InputError("stream", "connection", connection, "expected a connection string or an object with "
                             "write(bytes), e.g. a pymavlink mavutil connection")
        return connection, False
    spec = parse_connection(connection)
    if spec.serial:
        return open_serial(spec, settings.baud), True
    from pymavlink import mavutil

    try:
        socket.getaddrinfo(spec.host, spec.port, socket.AF_INET)
    except OSError as e:
        raise InputError("stream", "connection", connection, f"cannot look up the host {spec.host!r} ({e})") from None
    try:
        conn = mavutil.mavlink_connection(f"{spec.scheme}:{spec.host}:{spec.port}", retries=0,
                                          source_system=settings.source_system,
                                          source_component=settings.source_component)
    except OSError as e:
        hint = (": is another program (QGroundControl, MAVProxy) listening there?" if e.errno == errno.EADDRINUSE
                else "")
        raise InputError("stream", "connection", connection, f"cannot be opened ({e.strerror or e}){hint}") from None
    return conn, True


def _fly(setpoints: Setpoints, link: Link, on_preflight: Callable[[PreflightCheck], None] | None,
         scene: Any, camera: CameraPlan | None) -> None:
    """Wait for the autopilot, check the vehicle, run the plan; raise when it was stopped."""
    settings = link.settings
    if settings.wait_heartbeat_s > 0:
        link.wait_autopilot(settings.wait_heartbeat_s)
    ramp = run_preflight(setpoints, link, on_preflight, scene, camera.parameters if camera is not None else ())
    t0 = _trajectory_t0(settings, ramp)
    log.info("streaming %d setpoints at %g Hz on %s; the trajectory starts %g s after the last accepted "
             "command%s", len(setpoints), setpoints.rate_hz, link.name, t0 - settings.preroll_s,
             " (takeoff ramp first)" if ramp is not None else "")
    if not link.run(plan_stream(setpoints, settings, ramp, camera), t0):
        _stopped(link)


def _stopped(link: Link) -> None:
    """Raise why the plan stopped: the late pre-flight check (logged when it was made) at once; a refused or
    unanswered command after holding the last setpoint ``hold_s``."""
    if link.refused is not None:
        raise PreflightError(link.refused, link.report(False))
    settings, denied = link.settings, link.commands.denied
    if denied is not None:
        command = denied[0]
        log.error("%s refused (%s): holding the last setpoint for %g s", command, enum_name("MAV_RESULT", denied[1]),
                  settings.hold_s)
    else:
        assert link.commands.timed_out is not None   # neither refused nor denied: a command went unanswered
        command = link.commands.timed_out
        log.error("no COMMAND_ACK for %s within %g s on %s: holding the last setpoint for %g s", command,
                  settings.ack_timeout_s, link.name, settings.hold_s)
    link.hold(link.clock() + settings.hold_s + 1e-9)
    if denied is not None:
        raise CommandDeniedError(command, denied[1], enum_name("MAV_RESULT", denied[1]), link.report(False),
                                 settings.hold_s)
    raise CommandTimeoutError(command, link.name, settings.ack_timeout_s, link.report(False), settings.hold_s)


def stream_setpoints(setpoints: Setpoints, connection: Any,
                     settings: StreamSettings = StreamSettings(),  # noqa: B008 (frozen)
                     vehicle: Any = None, *, hooks: StreamHooks | None = None, scene: Any = None,
                     camera: CameraPlan | None = None) -> StreamReport:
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
       :func:`~optplan.setpoints.preflight.takeoff_ramp` from its position is planned instead (refused only for a
       disarmed vehicle on the ground without ``arm``), and the preroll and ACK waits hold the ramp's start. In
       open loop (below) the checks are skipped with a warning, and made at the OFFBOARD request from what was
       read if the autopilot has spoken by then; ``takeoff`` is refused there.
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
       (monotonic ``hooks.clock``); then the last setpoint is held for ``hold_s``.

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
        A connection string (:func:`~optplan.setpoints.link.parse_connection`: ``"udpin:0.0.0.0:14540"``,
        ``"udpout:HOST:PORT"``, ``"tcp:HOST:PORT"``, ``"tcpin:HOST:PORT"``, or a serial device such as
        ``"/dev/ttyACM0"`` opened at ``settings.baud``, whose rate must carry the setpoints) or an object with
        ``write(bytes)`` (and ``recv()`` returning the bytes waiting, empty when none, for the heartbeat wait and
        the ACKs).
    settings : StreamSettings
    vehicle
        Limits to check (see :func:`~optplan.setpoints.limits.check_setpoints`).
    hooks : StreamHooks, optional
        The monotonic clock (s) and sleep function, replaceable for tests, and ``on_preflight``, called with the
        :class:`PreflightCheck` as soon as it is decided (passed, refused or skipped), e.g. to print it.
        ``None``: ``time.monotonic``, ``time.sleep`` and no callback.
    scene : apf.Scene, optional
        The scene the setpoints were checked in: a ``takeoff`` ramp whose horizontal move would come closer to an
        obstacle than its clearance, or leave its bounds, is refused before OFFBOARD.
    camera : CameraPlan, optional
        The survey's photos: a camera command at each photo's time on the trajectory's timeline, gimbal pitch
        commands where the pass changes (:func:`plan_stream`, step 6).

    Returns
    -------
    StreamReport

    Raises
    ------
    SetpointLimitError, InputError
        Before anything is sent (a malformed connection string, a connection that cannot be opened, a serial
        device missing or too slow for the rate included).
    StreamError
        The connection failed, or no autopilot HEARTBEAT came within ``wait_heartbeat_s``.
    PreflightError
        The pre-flight check refused the stream (nothing commanded).
    CommandDeniedError
        PX4 refused OFFBOARD or arming (after the hold).
    CommandTimeoutError
        No final COMMAND_ACK for OFFBOARD or arming within ``ack_timeout_s`` (after the hold).
    """
    hooks = _hooks(hooks)
    check_setpoints(setpoints, vehicle)
    plan_stream(setpoints, settings)   # refuses a rate PX4 cannot take before anything is sent
    if isinstance(connection, str) and (spec := parse_connection(connection)).serial:
        check_serial_rate(spec, setpoints.rate_hz, settings.baud)
    conn, owned = _open(connection, settings)
    name = repr(connection) if isinstance(connection, str) else type(connection).__name__
    link = Link(conn, name, settings, setpoints.rate_hz, Clock(hooks.clock, hooks.sleep))
    interrupted = False
    try:
        _fly(setpoints, link, hooks.on_preflight, scene, camera)
    except KeyboardInterrupt:
        interrupted = True
        log.warning("stream interrupted after %d messages", len(link.sent))
    finally:
        if owned:
            conn.close()
    for command, outcome in link.commands.outcomes.items():
        if outcome == ACK_NONE:
            log.warning("no COMMAND_ACK for %s from the autopilot on %s", command, name)
    return link.report(interrupted)
