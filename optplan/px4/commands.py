"""The MAVLink mission commands and frames optplan writes and replays, with the ones PX4's mission upload accepts.

Numbers from MAVLink's ``common.xml``; what PX4 does with each is in ``docs/px4-mission.md`` (with the source
lines it rests on) and in :mod:`optplan.px4.replay`.
"""

from __future__ import annotations

__all__ = ["MAV_CMD", "ACCEPTED", "NAV_COMMANDS", "FRAMES", "name_of",
           "NAV_WAYPOINT", "NAV_RETURN_TO_LAUNCH", "NAV_LAND", "NAV_TAKEOFF", "DO_CHANGE_SPEED", "DO_DIGICAM_CONTROL",
           "DO_MOUNT_CONTROL", "DO_SET_CAM_TRIGG_DIST", "DO_GIMBAL_MANAGER_PITCHYAW", "DO_GIMBAL_MANAGER_CONFIGURE",
           "IMAGE_START_CAPTURE", "CONDITION_YAW", "GIMBAL_PITCH_LOCK", "GIMBAL_YAW_LOCK", "FRAME_GLOBAL",
           "FRAME_MISSION", "FRAME_GLOBAL_RELATIVE_ALT"]

NAV_WAYPOINT = 16
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
CONDITION_YAW = 115
DO_CHANGE_SPEED = 178
DO_DIGICAM_CONTROL = 203
DO_MOUNT_CONTROL = 205
DO_SET_CAM_TRIGG_DIST = 206
DO_GIMBAL_MANAGER_PITCHYAW = 1000
DO_GIMBAL_MANAGER_CONFIGURE = 1001
IMAGE_START_CAPTURE = 2000

MAV_CMD = {
    NAV_WAYPOINT: "NAV_WAYPOINT", NAV_RETURN_TO_LAUNCH: "NAV_RETURN_TO_LAUNCH", NAV_LAND: "NAV_LAND",
    NAV_TAKEOFF: "NAV_TAKEOFF", CONDITION_YAW: "CONDITION_YAW", DO_CHANGE_SPEED: "DO_CHANGE_SPEED",
    DO_DIGICAM_CONTROL: "DO_DIGICAM_CONTROL", DO_MOUNT_CONTROL: "DO_MOUNT_CONTROL",
    DO_SET_CAM_TRIGG_DIST: "DO_SET_CAM_TRIGG_DIST", DO_GIMBAL_MANAGER_PITCHYAW: "DO_GIMBAL_MANAGER_PITCHYAW",
    DO_GIMBAL_MANAGER_CONFIGURE: "DO_GIMBAL_MANAGER_CONFIGURE", IMAGE_START_CAPTURE: "IMAGE_START_CAPTURE"}
"""Names of the commands, by number."""

NAV_COMMANDS = frozenset({NAV_WAYPOINT, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF})
"""The commands that move the vehicle (the rest act where the vehicle is when they are reached)."""

ACCEPTED = frozenset({NAV_WAYPOINT, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED, DO_DIGICAM_CONTROL,
                      DO_MOUNT_CONTROL, DO_SET_CAM_TRIGG_DIST, DO_GIMBAL_MANAGER_PITCHYAW,
                      DO_GIMBAL_MANAGER_CONFIGURE, IMAGE_START_CAPTURE})
"""Commands of this table that PX4's mission upload accepts (``MAV_CMD_CONDITION_YAW`` is refused: the whole upload
fails)."""

GIMBAL_PITCH_LOCK = 8
"""``GIMBAL_MANAGER_FLAGS_PITCH_LOCK`` (param 5 of ``DO_GIMBAL_MANAGER_PITCHYAW``): the pitch is from the horizon."""
GIMBAL_YAW_LOCK = 16
"""``GIMBAL_MANAGER_FLAGS_YAW_LOCK``: the yaw (param 2) is from north; without it, from the vehicle's heading."""

FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAMES = {FRAME_GLOBAL: "GLOBAL (above mean sea level)", FRAME_MISSION: "MISSION",
          FRAME_GLOBAL_RELATIVE_ALT: "GLOBAL_RELATIVE_ALT (above home)"}
"""The frames of the items written here."""


def name_of(command: int) -> str:
    """``MAV_CMD_<NAME> (number)``, or the number alone for a command this table does not know."""
    return f"MAV_CMD_{MAV_CMD[command]} ({command})" if command in MAV_CMD else f"MAV_CMD {command}"
