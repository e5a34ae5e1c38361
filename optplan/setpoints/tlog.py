"""Setpoints as MAVLink ``SET_POSITION_TARGET_LOCAL_NED`` messages: the ``.tlog`` writer and reader, and the
message helpers the live stream (:mod:`optplan.setpoints.offboard`) shares with it.

The messages carry position, velocity, acceleration, yaw and yaw rate in ``MAV_FRAME_LOCAL_NED`` (converted from
optplan's ENU by :mod:`optplan.setpoints.frames`, the only place that knows both frames). The type_mask bits
1..256, 1024 and 2048 each say "ignore this field"; bit 512 is not an ignore bit but ``FORCE_SET`` ("the
acceleration fields are a force"). We use every field and mean acceleration, so no bit is set:
``TYPE_MASK = 0`` (position + velocity + acceleration + yaw + yaw rate, force bit 512 clear).

Messages are packed as MAVLink 2 with pymavlink's ``common`` dialect (imported with this module: the package
loads it only when a MAVLink name is used).
"""

from __future__ import annotations

import os
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from optplan._io import atomic_write
from optplan.errors import InputError
from optplan.setpoints.frames import enu_to_ned, yaw_enu_to_ned
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.sampling import Setpoints
from optplan.setpoints.stream_settings import MavlinkIds

__all__ = ["TYPE_MASK", "FRAME", "PX4_CUSTOM_MAIN_MODE_OFFBOARD", "write_tlog", "read_tlog", "PacketSink",
           "NedTrack", "encode_setpoint", "gcs_heartbeat", "set_mode_offboard", "arm_command", "enum_name"]

TYPE_MASK = 0
"""type_mask of every setpoint: no field ignored, force bit (512) clear, i.e. position + velocity + acceleration
+ yaw + yaw rate."""
FRAME = mavlink2.MAV_FRAME_LOCAL_NED
"""coordinate_frame of every setpoint: ``MAV_FRAME_LOCAL_NED`` (1)."""
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
"""PX4 custom main mode of OFFBOARD (param2 of ``MAV_CMD_DO_SET_MODE``)."""

_ZERO = np.zeros(3)

_Vector = np.ndarray | Sequence[float]
SetpointState = tuple[_Vector, _Vector, _Vector, float, float]
"""``(p, v, a, yaw, yaw_rate)`` of one setpoint (NED, PX4's yaw): :meth:`NedTrack.state`, :func:`encode_setpoint`."""


class PacketSink:
    """A file-like sink for :class:`pymavlink` packing (``MAVLink.send`` writes the packed bytes here)."""

    def __init__(self) -> None:
        self.chunks: list[bytes] = []

    def write(self, buf: bytes) -> None:
        self.chunks.append(bytes(buf))


def packer(sink: Any, ids: MavlinkIds) -> Any:
    """A MAVLink 2 packer that writes to ``sink`` as the sender of ``ids``."""
    return mavlink2.MAVLink(sink, srcSystem=ids.source_system, srcComponent=ids.source_component)


@dataclass(frozen=True)
class NedTrack:
    """Position, velocity, acceleration (NED, each ``(n, 3)``), yaw and yaw rate (PX4 convention) of every
    sample of a :class:`~optplan.setpoints.sampling.Setpoints`."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray

    @classmethod
    def of(cls, sp: Setpoints) -> NedTrack:
        return cls(enu_to_ned(sp.position), enu_to_ned(sp.velocity), enu_to_ned(sp.acceleration),
                   yaw_enu_to_ned(sp.yaw), -sp.yaw_rate)

    def state(self, k: int, hold: bool = False) -> SetpointState:
        """``(p, v, a, yaw, yaw_rate)`` of sample ``k``; ``hold``: at rest there (zero velocity, acceleration and
        yaw rate)."""
        if hold:
            return self.position[k], _ZERO, _ZERO, self.yaw[k], 0.0
        return self.position[k], self.velocity[k], self.acceleration[k], self.yaw[k], self.yaw_rate[k]


def encode_setpoint(mav: Any, time_boot_ms: int, target: tuple[int, int], state: SetpointState) -> Any:
    """``SET_POSITION_TARGET_LOCAL_NED`` to ``target`` (system, component) of ``state = (p, v, a, yaw,
    yaw_rate)`` (NED), frame :data:`FRAME`, type_mask :data:`TYPE_MASK`."""
    p, v, a, yaw, yaw_rate = state
    return mav.set_position_target_local_ned_encode(
        int(time_boot_ms) & 0xFFFFFFFF, target[0], target[1], FRAME, TYPE_MASK,
        float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]), float(v[2]),
        float(a[0]), float(a[1]), float(a[2]), float(yaw), float(yaw_rate))


MAV_COMP_ID_CAMERA = 100
"""The component id of a MAVLink camera (Camera Protocol v2)."""


def camera_shot(mav: Any, target: tuple[int, int], command: str, sequence: int) -> Any:
    """One photo: ``"digicam"``: ``MAV_CMD_DO_DIGICAM_CONTROL`` (203; param5 = 1, shoot) to the autopilot, whose
    camera trigger driver fires the camera on its outputs or a simple MAVLink camera (Camera Protocol v1);
    ``"capture"``: ``MAV_CMD_IMAGE_START_CAPTURE`` (2000; one image, param4 the 1-based sequence number) to the
    MAVLink camera component (:data:`MAV_COMP_ID_CAMERA`, Camera Protocol v2)."""
    if command == "digicam":
        return mav.command_long_encode(target[0], target[1], mavlink2.MAV_CMD_DO_DIGICAM_CONTROL, 0,
                                       0, 0, 0, 0, 1, 0, 0)
    return mav.command_long_encode(target[0], MAV_COMP_ID_CAMERA, mavlink2.MAV_CMD_IMAGE_START_CAPTURE, 0,
                                   0, 0, 1, float(sequence), 0, 0, 0)


def gimbal_pitch(mav: Any, target: tuple[int, int], pitch_deg: float, yaw_deg: float = 0.0) -> Any:
    """``MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW`` (1000) to the autopilot's gimbal manager: ``pitch_deg`` (negative
    down) from the horizon (flags ``GIMBAL_MANAGER_FLAGS_PITCH_LOCK``), ``yaw_deg`` (positive to the right) relative
    to the vehicle (``YAW_LOCK`` clear: the camera's heading is the vehicle's less it; 0 for the vehicle's own),
    rates unset (NaN). PX4 obeys it only from the sender in control (:func:`gimbal_control`)."""
    nan = float("nan")
    return mav.command_long_encode(target[0], target[1], mavlink2.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, 0,
                                   float(pitch_deg), float(yaw_deg), nan, nan, mavlink2.GIMBAL_MANAGER_FLAGS_PITCH_LOCK,
                                   0, 0)


def gimbal_control(mav: Any, target: tuple[int, int], ids: tuple[int, int]) -> Any:
    """``MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE`` (1001): primary control of the autopilot's gimbal manager to the
    system and component ``ids`` (the stream's own), secondary unchanged; without it PX4 denies every
    :func:`gimbal_pitch`."""
    return mav.command_long_encode(target[0], target[1], mavlink2.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, 0,
                                   float(ids[0]), float(ids[1]), -1, -1, 0, 0, 0)


def param_value(msg: Any) -> float:
    """A PARAM_VALUE's value: PX4 sends an integer parameter's bytes in the float field (MAVLink's byte-wise
    encoding), which are read back as the integer."""
    import struct

    if msg.param_type in (mavlink2.MAV_PARAM_TYPE_INT32, mavlink2.MAV_PARAM_TYPE_UINT32,
                          mavlink2.MAV_PARAM_TYPE_INT16, mavlink2.MAV_PARAM_TYPE_INT8, mavlink2.MAV_PARAM_TYPE_UINT8,
                          mavlink2.MAV_PARAM_TYPE_UINT16):
        return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
    return float(msg.param_value)


def gcs_heartbeat(mav: Any) -> Any:
    """The HEARTBEAT of a ground station (MAV_TYPE_GCS, no autopilot, active)."""
    return mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                mavlink2.MAV_STATE_ACTIVE)


def set_mode_offboard(mav: Any, target: tuple[int, int]) -> Any:
    """``MAV_CMD_DO_SET_MODE`` (176; param1 = 1, custom mode enabled; param2 = 6, PX4's OFFBOARD)."""
    return mav.command_long_encode(target[0], target[1], mavlink2.MAV_CMD_DO_SET_MODE, 0,
                                   float(mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                                   float(PX4_CUSTOM_MAIN_MODE_OFFBOARD), 0, 0, 0, 0, 0)


def arm_command(mav: Any, target: tuple[int, int]) -> Any:
    """``MAV_CMD_COMPONENT_ARM_DISARM`` (400; param1 = 1: arm)."""
    return mav.command_long_encode(target[0], target[1], mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0,
                                   0, 0, 0)


def enum_name(enum: str, value: int) -> str:
    """Name of ``value`` in the MAVLink enum ``enum`` (e.g. ``"MAV_RESULT"``), or ``"<enum> <value>"``."""
    entry = mavlink2.enums[enum].get(int(value))
    return entry.name if entry is not None else f"{enum} {value}"


def write_tlog(setpoints: Setpoints, path: str | Path, vehicle: Any = None, *, start_time_s: float | None = None,
               ids: MavlinkIds = MavlinkIds()) -> Path:  # noqa: B008 (frozen)
    """Write the setpoints as a MAVLink telemetry log (``.tlog``).

    Each record is an 8-byte big-endian timestamp (microseconds since the Unix epoch: ``start_time_s + t``) followed
    by one packed MAVLink 2 ``SET_POSITION_TARGET_LOCAL_NED`` (frame :data:`FRAME`, type_mask :data:`TYPE_MASK`,
    ``time_boot_ms = t`` in ms), one per sample. Limits are checked first; the file is written atomically.

    Parameters
    ----------
    setpoints : Setpoints
    path : str or Path
    vehicle
        Limits to check (see :func:`~optplan.setpoints.limits.check_setpoints`).
    start_time_s : float, optional
        Wall-clock time of the first sample, s since the epoch; ``None``: now.
    ids : MavlinkIds
        MAVLink ids of the autopilot addressed and of the sender (a ground station by default).

    Returns
    -------
    Path
        The file written.
    """
    check_setpoints(setpoints, vehicle)
    t0 = time.time() if start_time_s is None else float(start_time_s)
    sink = PacketSink()
    mav = packer(sink, ids)
    track = NedTrack.of(setpoints)
    records = []
    for k, t in enumerate(setpoints.t):
        mav.send(encode_setpoint(mav, round(t * 1000.0), ids.target, track.state(k)))
        records.append(struct.pack(">Q", int(round((t0 + t) * 1e6))) + sink.chunks.pop())
    return atomic_write(path, lambda f: f.write(b"".join(records)), binary=True)


def read_tlog(path: str | Path, message_type: str = "SET_POSITION_TARGET_LOCAL_NED") -> list[tuple[float, Any]]:
    """Read a ``.tlog`` with pymavlink (``mavutil.mavlink_connection``).

    Parameters
    ----------
    path : str or Path
    message_type : str
        The MAVLink message name to read.

    Returns
    -------
    list of (timestamp, message)
        Every message of ``message_type`` in file order, with its log timestamp in s since the epoch.

    Raises
    ------
    InputError
        No such file.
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
