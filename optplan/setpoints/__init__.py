"""Setpoints for a PX4 flight controller: sampling (ENU, with yaw), limit checks, and writers: CSV, JSON, MAVLink
``.tlog``, live offboard stream over MAVLink, QGroundControl ``.plan`` and ArduPilot ``QGC WPL 110`` missions.

>>> from optplan.setpoints import sample_setpoints, write_setpoints_csv

The names are imported from their submodules on first use (PEP 562): pymavlink and pymap3d only when a MAVLink
or mission name is.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from optplan._lazy import lazy_names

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
    from optplan.setpoints.frames import enu_to_ned, ned_to_enu, wrap_angle, yaw_enu_to_ned, yaw_ned_to_enu
    from optplan.setpoints.limits import check_setpoints
    from optplan.setpoints.mavlink import (
        CommandRecord,
        PreflightCheck,
        PreflightError,
        StreamEvent,
        StreamReport,
        StreamSettings,
        plan_stream,
        read_tlog,
        stream_setpoints,
        takeoff_ramp,
        write_tlog,
    )
    from optplan.setpoints.mission import Home, write_qgc_plan, write_wpl
    from optplan.setpoints.sampling import Setpoints, YawSettings, sample_setpoints
    from optplan.setpoints.writers import CSV_COLUMNS, read_setpoints_csv, write_setpoints_csv, write_setpoints_json

__all__ = [
    "Setpoints", "YawSettings", "sample_setpoints", "check_setpoints", "check_flyable",
    "enu_to_ned", "ned_to_enu", "yaw_enu_to_ned", "yaw_ned_to_enu", "wrap_angle",
    "CSV_COLUMNS", "write_setpoints_csv", "read_setpoints_csv", "write_setpoints_json",
    "write_tlog", "read_tlog", "StreamSettings", "StreamEvent", "StreamReport", "CommandRecord", "plan_stream",
    "stream_setpoints", "PreflightCheck", "PreflightError", "takeoff_ramp",
    "Home", "write_qgc_plan", "write_wpl",
    "SetpointLimitError", "UnsafeSetpointsError", "StreamError", "CommandDeniedError", "CommandTimeoutError",
    "MissionClearanceError",
]

_SUBMODULES = {
    "errors": ("CommandDeniedError", "CommandTimeoutError", "MissionClearanceError", "SetpointLimitError",
               "StreamError", "UnsafeSetpointsError"),
    "flyable": ("check_flyable",),
    "frames": ("enu_to_ned", "ned_to_enu", "wrap_angle", "yaw_enu_to_ned", "yaw_ned_to_enu"),
    "limits": ("check_setpoints",),
    "mavlink": ("CommandRecord", "PreflightCheck", "PreflightError", "StreamEvent", "StreamReport", "StreamSettings",
                "plan_stream", "read_tlog", "stream_setpoints", "takeoff_ramp", "write_tlog"),
    "mission": ("Home", "write_qgc_plan", "write_wpl"),
    "sampling": ("Setpoints", "YawSettings", "sample_setpoints"),
    "writers": ("CSV_COLUMNS", "read_setpoints_csv", "write_setpoints_csv", "write_setpoints_json"),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())
