"""Setpoints for a PX4 flight controller: sampling (ENU, with yaw), limit checks, and writers: CSV, JSON, MAVLink
``.tlog``, live offboard stream over MAVLink, QGroundControl ``.plan`` and ArduPilot ``QGC WPL 110`` missions.

>>> from optplan.setpoints import sample_setpoints, write_setpoints_csv

The names are imported from their submodules on first use (PEP 562): pymavlink and pymap3d only when a MAVLink
or mission name is (the stream's settings, :mod:`optplan.setpoints.stream_settings`, need neither).

MAVLink modules: :mod:`~optplan.setpoints.tlog` (the messages and the ``.tlog`` writer),
:mod:`~optplan.setpoints.stream_settings`, :mod:`~optplan.setpoints.records` (what a stream sends, reads and
did), :mod:`~optplan.setpoints.preflight` (the vehicle check and the takeoff ramp), :mod:`~optplan.setpoints.link`
(the offboard state machine) and :mod:`~optplan.setpoints.offboard` (the plan and the stream).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.plugins import lazy_names

if TYPE_CHECKING:
    from optplan.setpoints.errors import (
        CommandDeniedError,
        CommandTimeoutError,
        MissionClearanceError,
        SetpointLimitError,
        StreamError,
        UnsafeSetpointsError,
    )
    from optplan.setpoints.flyable import check_flyable
    from optplan.setpoints.formats import FORMATS, Export, Format
    from optplan.setpoints.frames import enu_to_ned, ned_to_enu, wrap_angle, yaw_enu_to_ned, yaw_ned_to_enu
    from optplan.setpoints.limits import check_setpoints
    from optplan.setpoints.mission import Home, MissionEndError, MissionOptions, write_qgc_plan, write_wpl
    from optplan.setpoints.offboard import CameraPlan, StreamHooks, plan_stream, stream_setpoints
    from optplan.setpoints.preflight import PreflightError, takeoff_ramp
    from optplan.setpoints.records import CommandRecord, PreflightCheck, StreamEvent, StreamReport
    from optplan.setpoints.sampling import Setpoints, YawSettings, sample_setpoints
    from optplan.setpoints.stream_settings import MavlinkIds, StreamSettings
    from optplan.setpoints.tlog import read_tlog, write_tlog
    from optplan.setpoints.writers import CSV_COLUMNS, read_setpoints_csv, write_setpoints_csv, write_setpoints_json

__all__ = [
    "Setpoints", "YawSettings", "sample_setpoints", "FORMATS", "Export", "Format", "check_setpoints", "check_flyable",
    "enu_to_ned", "ned_to_enu", "yaw_enu_to_ned", "yaw_ned_to_enu", "wrap_angle",
    "CSV_COLUMNS", "write_setpoints_csv", "read_setpoints_csv", "write_setpoints_json",
    "write_tlog", "read_tlog", "MavlinkIds", "StreamSettings", "StreamEvent", "StreamReport", "CommandRecord",
    "plan_stream", "stream_setpoints", "CameraPlan", "StreamHooks", "PreflightCheck", "PreflightError", "takeoff_ramp",
    "Home", "MissionOptions", "MissionEndError", "write_qgc_plan", "write_wpl",
    "SetpointLimitError", "UnsafeSetpointsError", "StreamError", "CommandDeniedError", "CommandTimeoutError",
    "MissionClearanceError",
]

_SUBMODULES = {
    "errors": ("CommandDeniedError", "CommandTimeoutError", "MissionClearanceError", "SetpointLimitError",
               "StreamError", "UnsafeSetpointsError"),
    "flyable": ("check_flyable",),
    "formats": ("FORMATS", "Export", "Format"),
    "frames": ("enu_to_ned", "ned_to_enu", "wrap_angle", "yaw_enu_to_ned", "yaw_ned_to_enu"),
    "limits": ("check_setpoints",),
    "mission": ("Home", "MissionEndError", "MissionOptions", "write_qgc_plan", "write_wpl"),
    "offboard": ("CameraPlan", "StreamHooks", "plan_stream", "stream_setpoints"),
    "preflight": ("PreflightError", "takeoff_ramp"),
    "records": ("CommandRecord", "PreflightCheck", "StreamEvent", "StreamReport"),
    "sampling": ("Setpoints", "YawSettings", "sample_setpoints"),
    "stream_settings": ("MavlinkIds", "StreamSettings"),
    "tlog": ("read_tlog", "write_tlog"),
    "writers": ("CSV_COLUMNS", "read_setpoints_csv", "write_setpoints_csv", "write_setpoints_json"),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())
