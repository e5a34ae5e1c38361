"""A mission replayed as PX4's mission logic flies it: where the vehicle goes, where the camera fires, where the
gimbal points.

Problem: a pilot uploads ``mission.plan`` and flies it in Mission mode; PX4's navigator, not optplan's setpoints,
then decides what happens. This replay follows PX4 (release 1.15-1.16 and main of 2026-03; the source lines in
``docs/px4-mission.md``) in what decides the photos:

- **Upload**: a command outside :data:`~optplan.px4.commands.ACCEPTED`, a DO item outside frame 2, a position item
  outside frames 0 and 3 or a take-off after the first position item makes PX4 refuse the whole mission.
- **Home** is where the vehicle is armed (``arm_at``); an item in frame 3 is that many metres above home, one in
  frame 0 above mean sea level (the ellipsoidal height less the geoid height, which the vehicle's GNSS reports).
- **Take-off** climbs vertically where the vehicle stands to the item's altitude, then flies to the item's latitude
  and longitude (``MIS_TAKEOFF_ALT`` is not used by missions). **Waypoints** are flown in straight legs at the speed
  of the last ``DO_CHANGE_SPEED`` (``MPC_XY_CRUISE`` before it, and after one whose param 2 is not positive); a
  waypoint is reached within its acceptance radius (param 2, else ``NAV_ACC_RAD``) horizontally and
  ``NAV_MC_ALT_RAD`` vertically, and the next leg starts from there. The heading is the waypoint's yaw (param 4), or
  towards the waypoint when it is NaN (``MPC_YAW_MODE`` 0).
- **The DO items** after a waypoint run where it was reached. The camera trigger driver runs only with
  ``TRIG_MODE`` > 0 and fires the camera its ``TRIG_INTERFACE`` drives: ``DO_DIGICAM_CONTROL`` with param 5 = 1
  (and ``IMAGE_START_CAPTURE`` of one image, which the navigator turns into it) takes one photo;
  ``DO_SET_CAM_TRIGG_DIST`` fires whenever the vehicle is param-1 metres from the last photo, measured as a straight
  horizontal distance (as PX4 measures it), and once at once with param 3 = 1; a photo closer in time than the
  camera's trigger interval to the one before is lost. The gimbal manager runs with ``MNT_MODE_IN`` >= 0;
  ``DO_GIMBAL_MANAGER_PITCHYAW`` is obeyed only after ``DO_GIMBAL_MANAGER_CONFIGURE`` gave the mission control
  (param 1 = param 2 = -2: "itself"), else denied; its pitch is from the horizon with
  ``GIMBAL_MANAGER_FLAGS_PITCH_LOCK`` (8) in param 5, else from the vehicle's body (which tilts as it accelerates:
  said in the events); its yaw (param 2, degrees, positive to the right) is from the vehicle's heading without
  ``GIMBAL_MANAGER_FLAGS_YAW_LOCK`` (16) in param 5 (the gimbal turns with the vehicle: the camera's heading is the
  vehicle's less it, in ENU), from north with it; NaN holds the yaw it had (a yaw rate is not replayed);
  ``DO_MOUNT_CONTROL`` takes control itself (its param 3 the yaw from the vehicle). Until then the gimbal stays at
  pitch 0, yaw 0 from the vehicle.
- **The end**: ``NAV_LAND`` flies to the item's latitude and longitude at the vehicle's altitude and descends;
  ``NAV_RETURN_TO_LAUNCH`` climbs to ``RTL_RETURN_ALT`` above home, returns and descends (the end is checked against
  the scene when the mission is written, :func:`optplan.setpoints.mission.check_mission_end`).

What it does not model: the vehicle's dynamics (the trajectory generator rounds corners within the acceptance
radius), wind, and the GNSS's error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from optplan.errors import InputError
from optplan.px4 import commands as cmd
from optplan.px4.parameters import PX4_DEFAULTS, TRIGGER_INTERFACES
from optplan.px4.plan_file import MissionItem, PlanFile
from optplan.setpoints.frames import yaw_ned_to_enu
from optplan.setpoints.mission import Home

__all__ = ["ReplaySettings", "Replay", "replay_mission", "planned_home", "MPC_XY_CRUISE_MPS", "NAV_ACC_RAD_M"]

MPC_XY_CRUISE_MPS = 5.0
"""PX4's default horizontal speed in missions, m/s."""
NAV_ACC_RAD_M = 10.0
"""PX4's default acceptance radius, m (for a waypoint whose param 2 is not positive)."""
TAKEOFF_SPEED_MPS = 1.5
"""PX4's ``MPC_TKO_SPEED`` default, m/s (the replay's climbs)."""
LAND_SPEED_MPS = 0.7
"""PX4's ``MPC_LAND_SPEED`` default, m/s (the replay's descents)."""
_STEP_M = 0.05
"""Spacing of the points along a leg at which a distance trigger is tested, m."""


@dataclass(frozen=True)
class ReplaySettings:
    """The vehicle the mission is replayed on.

    Attributes
    ----------
    parameters : mapping
        PX4 parameters set on the vehicle (the rest at :data:`~optplan.px4.parameters.PX4_DEFAULTS`).
    arm_at : (3,) array or None
        Where the vehicle is armed (home), ENU about the scene's origin, m; ``None``: the plan's
        ``plannedHomePosition``.
    camera_trigger : str
        How the camera on board is fired (``"cable"`` or ``"mavlink"``).
    min_trigger_interval_s : float
        The camera's shortest interval between photos, s.
    """

    parameters: Mapping[str, float] = field(default_factory=dict)
    arm_at: np.ndarray | None = None
    camera_trigger: str = "cable"
    min_trigger_interval_s: float = 0.0

    def __post_init__(self) -> None:
        unknown = sorted(set(self.parameters) - set(PX4_DEFAULTS))
        if unknown:
            raise InputError("replay", f"parameters.{unknown[0]}", self.parameters[unknown[0]],
                             f"not a parameter the replay reads ({', '.join(PX4_DEFAULTS)})")
        if self.camera_trigger not in TRIGGER_INTERFACES:
            raise InputError("replay", "camera_trigger", self.camera_trigger,
                             f"expected {' or '.join(TRIGGER_INTERFACES)}")

    def value(self, name: str) -> float:
        return float(self.parameters.get(name, PX4_DEFAULTS[name]))


@dataclass(frozen=True)
class Replay:
    """What the vehicle did."""

    path: np.ndarray
    """``(n, 3)`` the polyline flown, ENU, m (from the arming point)."""
    shots: np.ndarray
    """``(k, 3)`` where each photo was taken, ENU, m."""
    shot_t: np.ndarray
    """``(k,)`` when, s from the take-off."""
    shot_yaw: np.ndarray
    """``(k,)`` the camera's heading at each photo, rad (ENU): the vehicle's less the gimbal's yaw from it."""
    shot_pitch_deg: np.ndarray
    """``(k,)`` the gimbal's pitch at each photo, degrees."""
    events: tuple[str, ...]
    """What did not go as the mission says (a denied gimbal item, a trigger with the driver off, a lost photo)."""
    refused: str | None = None
    """Why PX4 would refuse the upload (nothing is flown then)."""

    def summary(self) -> dict[str, object]:
        return {"photos": len(self.shots), "refused": self.refused, "events": list(self.events[:20]),
                "events_total": len(self.events)}


class _Vehicle:
    """The replay's state: where the vehicle is, its heading, speed, gimbal and camera."""

    def __init__(self, settings: ReplaySettings, home_enu: np.ndarray, cruise: float):
        self.s = settings
        self.home = home_enu.copy()
        self.p = home_enu.copy()
        self.path = [home_enu.copy()]
        self.t = 0.0
        self.yaw = math.nan
        self.speed = cruise
        self.pitch = 0.0
        self.gimbal_yaw = 0.0
        """The gimbal's yaw, rad, positive to the right: from the vehicle's heading, or from north when locked."""
        self.yaw_locked = False
        self.gimbal_running = settings.value("MNT_MODE_IN") >= 0
        self.gimbal_ours = False
        self.trigger_running = settings.value("TRIG_MODE") > 0
        interface = int(settings.value("TRIG_INTERFACE"))
        self.fires = self.trigger_running and interface in TRIGGER_INTERFACES[settings.camera_trigger]
        self.trigger_dist = 0.0
        self.last_shot: np.ndarray | None = None
        self.shots: list[tuple[np.ndarray, float, float, float]] = []
        self.events: list[str] = []

    def shoot(self, where: str) -> None:
        if not self.fires:
            self.events.append(f"{where}: no photo ({self.why_not()})")
            return
        gap = self.s.min_trigger_interval_s
        if self.shots and self.t - self.shots[-1][1] < gap - 1e-9:
            self.events.append(f"{where}: photo lost, {self.t - self.shots[-1][1]:.2f} s after the last one (the "
                               f"camera needs {gap:g} s)")
            self.last_shot = self.p.copy()          # the driver fired; the camera was not ready
            return
        self.shots.append((self.p.copy(), self.t, self.camera_yaw(), self.pitch))
        self.last_shot = self.p.copy()

    def camera_yaw(self) -> float:
        """The camera's heading, rad (ENU): the vehicle's less the gimbal's yaw, or north's less it when locked."""
        return (math.pi / 2 if self.yaw_locked else self.yaw) - self.gimbal_yaw

    def why_not(self) -> str:
        if not self.trigger_running:
            return "TRIG_MODE is 0: PX4's camera trigger driver does not run"
        return (f"TRIG_INTERFACE {int(self.s.value('TRIG_INTERFACE'))} does not drive a {self.s.camera_trigger} "
                "camera")

    def move(self, target: np.ndarray, speed: float) -> None:
        """Fly straight to ``target`` at ``speed`` (m/s), firing the distance trigger on the way."""
        leg = target - self.p
        length = float(np.linalg.norm(leg))
        if length < 1e-9:
            return
        start, t0, duration = self.p.copy(), self.t, length / max(speed, 1e-6)
        if self.trigger_dist > 0 and self.fires:
            n = max(math.ceil(length / _STEP_M), 1)
            for f in np.arange(1, n + 1) / n:
                self.p, self.t = start + f * leg, t0 + f * duration
                if self.last_shot is None or np.hypot(*(self.p[:2] - self.last_shot[:2])) >= self.trigger_dist:
                    self.shoot("distance trigger")
        self.p, self.t = target.copy(), t0 + duration
        self.path.append(self.p.copy())


def _reach(p: np.ndarray, target: np.ndarray, radius: float, alt_radius: float) -> np.ndarray:
    """The first point on the segment from ``p`` to ``target`` within ``radius`` of it horizontally and
    ``alt_radius`` vertically: along the segment both distances shrink linearly to 0, so it is at the fraction
    ``max(0, 1 - radius / horizontal, 1 - alt_radius / vertical)`` of the way."""
    d = target - p
    horizontal, vertical = float(np.hypot(d[0], d[1])), abs(float(d[2]))
    f = max(0.0, 1.0 - radius / horizontal if horizontal > 0 else 0.0,
            1.0 - alt_radius / vertical if vertical > 0 else 0.0)
    reached: np.ndarray = p + f * d
    return reached


def planned_home(plan: PlanFile, origin: Home) -> np.ndarray:
    """The plan's ``plannedHomePosition`` in ENU about ``origin`` (its altitude above mean sea level where the origin
    gives the geoid's height, else ellipsoidal)."""
    lat, lon, alt = plan.planned_home
    enu: np.ndarray = origin.enu(np.array([lat]), np.array([lon]), np.array([alt + (origin.geoid_height_m or 0.0)]))[0]
    return enu


def replay_mission(plan: PlanFile, origin: Home, settings: ReplaySettings | None = None) -> Replay:
    """Fly ``plan`` as PX4's mission logic does (module docstring), about the scene's ``origin``.

    Parameters
    ----------
    plan : PlanFile
        The mission read back (:func:`optplan.px4.plan_file.load_plan`).
    origin : Home
        The scene's origin (its geoid height converts frame-0 altitudes; without it they are taken as ellipsoidal).
    settings : ReplaySettings, optional
        The vehicle's parameters, the arming point and the camera.
    """
    settings = settings or ReplaySettings()
    geoid = origin.geoid_height_m or 0.0
    home = planned_home(plan, origin) if settings.arm_at is None else np.asarray(settings.arm_at, dtype=float)
    home_amsl = float(origin.geodetic(home[None])[2][0]) - geoid
    why = _upload_refusal(plan)
    if why is not None:
        return Replay(home[None], np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0), (why,), why)
    v = _Vehicle(settings, home, MPC_XY_CRUISE_MPS)

    def position(it: MissionItem) -> np.ndarray:
        """The item's position, ENU (its latitude and longitude where the vehicle is when they are NaN)."""
        lat, lon, alt = it.params[4], it.params[5], it.params[6]
        amsl = alt + home_amsl if it.frame == cmd.FRAME_GLOBAL_RELATIVE_ALT else alt
        if math.isnan(lat) or math.isnan(lon):
            here = origin.geodetic(v.p[None])
            lat, lon = float(here[0][0]), float(here[1][0])
        enu: np.ndarray = origin.enu(np.array([lat]), np.array([lon]), np.array([amsl + geoid]))[0]
        return enu

    for it in plan.items:
        _HANDLERS[it.command](v, it, position, f"item {it.index} ({cmd.name_of(it.command)})")
    shots = v.shots
    return Replay(np.array(v.path), np.array([s[0] for s in shots]).reshape(-1, 3), np.array([s[1] for s in shots]),
                  np.array([s[2] for s in shots]), np.array([s[3] for s in shots]), tuple(v.events))


def _upload_refusal(plan: PlanFile) -> str | None:
    """Why PX4's mission upload or its feasibility check refuses the mission, or ``None``: a command it does not
    accept, a DO item outside frame 2, a position item outside frames 0 and 3, a take-off that is not the first
    position item."""
    for it in plan.items:
        what = f"item {it.index}: {cmd.name_of(it.command)}"
        if it.command not in cmd.ACCEPTED:
            return f"{what} is refused by PX4's mission upload, and with it the whole mission"
        placed = it.command in cmd.NAV_COMMANDS and it.command != cmd.NAV_RETURN_TO_LAUNCH
        if placed and it.frame not in (cmd.FRAME_GLOBAL, cmd.FRAME_GLOBAL_RELATIVE_ALT):
            return f"{what} in frame {it.frame}: PX4 takes positions in frame 0 or 3 only, and refuses the mission"
        if not placed and it.frame != cmd.FRAME_MISSION:
            return f"{what} in frame {it.frame}: PX4 takes this command in frame 2 only, and refuses the mission"
    moves = [it for it in plan.items if it.command in cmd.NAV_COMMANDS]
    late = next((it for it in moves[1:] if it.command == cmd.NAV_TAKEOFF), None)
    if late is not None:
        return f"item {late.index}: a take-off that is not the first position item: PX4 refuses the mission"
    return None


Position = Callable[[MissionItem], np.ndarray]
"""An item's position, ENU."""


def _takeoff(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    top = position(it)
    v.move(np.array([v.p[0], v.p[1], top[2]]), TAKEOFF_SPEED_MPS)
    v.move(top, v.speed)


def _waypoint(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    target = position(it)
    radius, yaw = it.params[1], it.params[3]
    v.yaw = (float(yaw_ned_to_enu(math.radians(yaw))) if math.isfinite(yaw)
             else math.atan2(target[1] - v.p[1], target[0] - v.p[0]))
    v.move(_reach(v.p, target, radius if radius > 0 else NAV_ACC_RAD_M, v.s.value("NAV_MC_ALT_RAD")), v.speed)


def _land(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    target = position(it)
    v.move(np.array([target[0], target[1], v.p[2]]), v.speed)
    v.move(np.array([target[0], target[1], v.home[2]]), LAND_SPEED_MPS)


def _rtl(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    z = max(v.p[2], v.home[2] + v.s.value("RTL_RETURN_ALT"))
    v.move(np.array([v.p[0], v.p[1], z]), TAKEOFF_SPEED_MPS)
    v.move(np.array([v.home[0], v.home[1], z]), v.speed)
    v.move(v.home.copy(), LAND_SPEED_MPS)


def _speed(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    v.speed = it.params[1] if it.params[1] > 0 else MPC_XY_CRUISE_MPS


def _gimbal_off(v: _Vehicle, where: str) -> bool:
    if not v.gimbal_running:
        v.events.append(f"{where}: MNT_MODE_IN is -1: PX4's gimbal manager does not run (pitch stays {v.pitch:g})")
    return not v.gimbal_running


def _configure(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    if not _gimbal_off(v, where) and round(it.params[0]) == -2 and round(it.params[1]) == -2:
        v.gimbal_ours = True


def _pitchyaw(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    if _gimbal_off(v, where):
        return
    if not v.gimbal_ours:
        v.events.append(f"{where}: denied: the mission has not taken gimbal control (no DO_GIMBAL_MANAGER_CONFIGURE "
                        f"before it); the gimbal stays at pitch {v.pitch:g}")
        return
    v.pitch, flags = it.params[0], it.params[4]
    if math.isfinite(it.params[1]):
        v.gimbal_yaw = math.radians(it.params[1])
    v.yaw_locked = math.isfinite(flags) and bool(int(flags) & cmd.GIMBAL_YAW_LOCK)
    if not math.isfinite(flags) or not int(flags) & cmd.GIMBAL_PITCH_LOCK:
        v.events.append(f"{where}: pitch {v.pitch:g} is from the vehicle's body, not the horizon (no "
                        "GIMBAL_MANAGER_FLAGS_PITCH_LOCK in param 5)")


def _mount(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    if not _gimbal_off(v, where):
        v.gimbal_ours, v.pitch, v.yaw_locked = True, it.params[0], False
        v.gimbal_yaw = math.radians(it.params[2]) if math.isfinite(it.params[2]) else 0.0


def _digicam(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    if round(it.params[4]) == 1:
        v.shoot(where)


def _trigger_distance(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    if not v.fires:
        v.events.append(f"{where}: no distance triggering ({v.why_not()})")
    v.trigger_dist = max(it.params[0], 0.0)
    if it.params[0] > 0 and round(it.params[2]) == 1:
        v.shoot(where)


def _capture(v: _Vehicle, it: MissionItem, position: Position, where: str) -> None:
    if round(it.params[2]) == 1:            # one image: the navigator makes it DO_DIGICAM_CONTROL
        v.shoot(where)
    else:
        v.events.append(f"{where}: a capture of {it.params[2]:g} images is sent to the camera and not replayed")


_HANDLERS: dict[int, Callable[[_Vehicle, MissionItem, Position, str], None]] = {
    cmd.NAV_TAKEOFF: _takeoff, cmd.NAV_WAYPOINT: _waypoint, cmd.NAV_LAND: _land, cmd.NAV_RETURN_TO_LAUNCH: _rtl,
    cmd.DO_CHANGE_SPEED: _speed, cmd.DO_GIMBAL_MANAGER_CONFIGURE: _configure, cmd.DO_GIMBAL_MANAGER_PITCHYAW: _pitchyaw,
    cmd.DO_MOUNT_CONTROL: _mount, cmd.DO_DIGICAM_CONTROL: _digicam, cmd.DO_SET_CAM_TRIGG_DIST: _trigger_distance,
    cmd.IMAGE_START_CAPTURE: _capture}
"""What each accepted command does (module docstring)."""
