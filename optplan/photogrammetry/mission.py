"""The survey's ``mission.plan`` as PX4 flies it, and its replay's verdict.

The items (``docs/px4-mission.md`` gives the PX4 source each rests on): the take-off; at the first waypoint gimbal
control taken by the mission (``MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE``, -2/-2: "itself": without it PX4's gimbal manager
denies every pitch) and the transit speed (``MAV_CMD_DO_CHANGE_SPEED``); per lane, at the start of its straight run, the
lane speed and the lane's gimbal attitude (``MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW``: the pass's pitch from the horizon,
flags ``GIMBAL_MANAGER_FLAGS_PITCH_LOCK``; the lane's yaw (:attr:`~optplan.photogrammetry.lanes.Lane.gimbal_yaw_deg`,
convergent views) from the vehicle's heading, ``YAW_LOCK`` clear); a waypoint at every photo station followed by one
photo (``MAV_CMD_DO_DIGICAM_CONTROL``, param 5 = 1), so that a lane that bends or climbs is photographed where it was
planned (PX4's distance trigger measures straight horizontal distance from the last photo and fires early on a bending
lane); at the end of the run the transit speed again; the landing at the take-off point. Every waypoint holds the
heading facing the face (param 4, which PX4 holds within ``MIS_YAW_ERR``).

:func:`plan_mission` builds it, reads it back as QGroundControl would, replays it as PX4 flies it
(:func:`optplan.px4.replay.replay_mission`) with the parameters it needs set (:func:`mission_parameters`), armed on
the ground at the take-off point, and computes the coverage of the photos the replay takes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import apf
from optplan.errors import InputError
from optplan.photogrammetry.coverage import Coverage, compute_coverage
from optplan.photogrammetry.lanes import LanePlan
from optplan.photogrammetry.photos import Photos, read_photo_rows
from optplan.photogrammetry.spec import SurveySpec
from optplan.photogrammetry.target import Target
from optplan.px4 import commands as cmd
from optplan.px4.parameters import PX4_DEFAULTS, Parameter, mission_parameters
from optplan.px4.plan_file import load_plan
from optplan.px4.replay import Replay, ReplaySettings, planned_home, replay_mission
from optplan.setpoints.mission import Actions, Home, MissionOptions, qgc_plan
from optplan.setpoints.sampling import Setpoints

__all__ = ["SurveyMission", "plan_mission", "mission_actions", "SURVEY_END", "FolderReplay", "replay_folder"]

SURVEY_END: MissionOptions = MissionOptions(end="land")
"""A survey's mission lands where it took off: PX4's return to launch would climb to ``RTL_RETURN_ALT`` first and
return to wherever the vehicle was armed."""
GIMBAL_CONTROL = [-2, -2, -1, -1, 0, 0, 0]
"""``DO_GIMBAL_MANAGER_CONFIGURE``: primary control to the sender (the mission itself), secondary unchanged."""
PHOTO = [0, 0, 0, 0, 1, 0, 0]
"""``DO_DIGICAM_CONTROL``: one photo (param 5, "shoot", 1)."""
HEADING_TOLERANCE_DEG = 0.5
"""Most difference between a replayed photo's camera heading and the planned one, degrees (the heading of a waypoint
is written to a hundredth of a degree, and PX4 holds it within ``MIS_YAW_ERR``)."""


@dataclass(frozen=True)
class SurveyMission:
    """The mission, what the vehicle must be set to, and what its replay took."""

    document: dict[str, Any]
    """The ``.plan`` document."""
    parameters: tuple[Parameter, ...]
    replay: Replay
    coverage: Coverage
    """Coverage of the replay's photos."""
    offsets_m: np.ndarray
    """``(k,)`` per planned photo, the distance to the replay's photo of the same rank, m (``inf`` where missing)."""
    pitch_errors_deg: np.ndarray
    """``(k,)`` per planned photo, the replay's gimbal pitch less the planned one, degrees."""
    heading_errors_deg: np.ndarray
    """``(k,)`` per planned photo, the replay's camera heading less the planned one, degrees (in -180..180; 180
    where missing)."""
    datum: str

    def summary(self) -> dict[str, Any]:
        return {"datum": self.datum, "frame": self.document["mission"]["items"][0]["frame"],
                "items": len(self.document["mission"]["items"]),
                "vehicle_parameters": {p.name: p.value for p in self.parameters},
                "replay": {**_replay_summary(self.replay, self.coverage, self.offsets_m, self.pitch_errors_deg,
                                             self.heading_errors_deg),
                           "armed_at": "the ground at the take-off point, with the parameters above set"}}


def _replay_summary(replay: Replay, coverage: Coverage, offsets_m: np.ndarray, pitch_errors_deg: np.ndarray,
                    heading_errors_deg: np.ndarray) -> dict[str, Any]:
    """What a replay took against the plan: its photos, their coverage, the largest distance, pitch and heading
    error."""
    finite = offsets_m[np.isfinite(offsets_m)]
    return {**replay.summary(), "planned_photos": len(offsets_m), "coverage": coverage.fraction,
            "max_photo_offset_m": float(finite.max()) if len(finite) else math.nan,
            "max_pitch_error_deg": float(np.abs(pitch_errors_deg).max(initial=0.0)),
            "max_heading_error_deg": float(np.abs(heading_errors_deg).max(initial=0.0))}


def mission_actions(setpoints: Setpoints, photos: Photos, lanes: LanePlan) -> Actions:
    """``{setpoint index: [(command, params), ...]}`` of the survey's camera, gimbal and speed items (module
    docstring)."""
    n = len(setpoints.t)

    def at(t: float) -> int:
        return int(np.clip(round(t * setpoints.rate_hz), 0, n - 1))

    transit = round(_transit_speed(setpoints, photos), 2)
    actions: dict[int, list[tuple[int, list[float | None]]]] = {
        0: [(cmd.DO_GIMBAL_MANAGER_CONFIGURE, list(GIMBAL_CONTROL)),
            (cmd.DO_CHANGE_SPEED, [1, transit, -1, 0, 0, 0, 0])]}
    for k, lane in enumerate(lanes.lanes):
        begin, end = photos.lane_t[k]
        actions.setdefault(at(begin), []).extend([
            (cmd.DO_CHANGE_SPEED, [1, round(lanes.speed_mps, 3), -1, 0, 0, 0, 0]),
            (cmd.DO_GIMBAL_MANAGER_PITCHYAW, [lane.pitch_deg, lane.gimbal_yaw_deg, None, None, cmd.GIMBAL_PITCH_LOCK,
                                              0, 0])])
        for t in photos.t[photos.lane == k]:
            actions.setdefault(at(t), []).append((cmd.DO_DIGICAM_CONTROL, list(PHOTO)))
        last = max(at(end), at(float(photos.t[photos.lane == k][-1])) + 1)
        actions.setdefault(last, []).append((cmd.DO_CHANGE_SPEED, [1, transit, -1, 0, 0, 0, 0]))
    return actions


def _transit_speed(setpoints: Setpoints, photos: Photos) -> float:
    """The fastest horizontal speed of the setpoints outside the lanes' runs (what the transits were planned at),
    m/s, at least 0.5."""
    inside = np.zeros(len(setpoints.t), dtype=bool)
    for begin, end in photos.lane_t:
        inside |= (setpoints.t >= begin) & (setpoints.t <= end)
    speed = np.hypot(setpoints.velocity[~inside, 0], setpoints.velocity[~inside, 1])
    return max(float(speed.max(initial=0.0)), 0.5)


def _against(flown: Replay, position: np.ndarray, pitch_deg: np.ndarray,
             yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per planned photo (``position``, ``pitch_deg``, the camera's heading ``yaw`` in rad), the distance to the
    replay's photo of the same rank (m, ``inf`` where the replay took fewer), its pitch and its camera's heading less
    the planned ones (degrees, 180 where missing)."""
    k = min(len(flown.shots), len(position))
    offsets, errors, headings = np.full(len(position), math.inf), np.full(len(position), 180.0), np.full(
        len(position), 180.0)
    offsets[:k] = np.linalg.norm(flown.shots[:k] - position[:k], axis=1)
    errors[:k] = flown.shot_pitch_deg[:k] - pitch_deg[:k]
    headings[:k] = (np.degrees(flown.shot_yaw[:k] - yaw[:k]) + 180.0) % 360.0 - 180.0
    return offsets, errors, headings


def plan_mission(scene: apf.Scene, home: Home, setpoints: Setpoints, photos: Photos, lanes: LanePlan,
                 spec: SurveySpec, target: Target) -> SurveyMission:
    """The survey's mission, read back, replayed as PX4 flies it and its photos' coverage computed (module
    docstring).

    Raises
    ------
    MissionClearanceError, MissionEndError
        A leg or the landing cannot keep the scene's rule (nothing is written).
    """
    camera = spec.camera
    doc = qgc_plan(setpoints, home, setpoints.vehicle, scene=scene, actions=mission_actions(setpoints, photos, lanes),
                   options=SURVEY_END)
    params = tuple(mission_parameters(camera.trigger, True))
    doc["optplan"]["vehicle_parameters"] = {p.name: p.value for p in params}
    settings = ReplaySettings({p.name: p.value for p in params if p.name in PX4_DEFAULTS},
                              camera_trigger=camera.trigger, min_trigger_interval_s=camera.min_trigger_interval_s)
    flown = replay_mission(load_plan(doc), home, settings)
    coverage = compute_coverage(target, (flown.shots, flown.shot_yaw, flown.shot_pitch_deg), camera, spec.gsd_m, scene,
                                spec.min_views)
    return SurveyMission(doc, params, flown, coverage, *_against(flown, photos.position, photos.pitch_deg,
                                                                 photos.yaw), doc["optplan"]["datum"])


@dataclass(frozen=True)
class FolderReplay:
    """A survey folder's ``mission.plan`` replayed (:func:`replay_folder`), beside the folder's ``photos.csv``."""

    replay: Replay
    coverage: Coverage
    planned_coverage: float
    """Coverage of the folder's own photos (``summary.json``)."""
    required: float | None
    """The coverage asked for; ``None`` for one flight of several (the survey's union is judged, not a part)."""
    offsets_m: np.ndarray
    """Per planned photo, the distance to the replay's photo of the same rank, m (``inf`` where missing)."""
    pitch_errors_deg: np.ndarray
    heading_errors_deg: np.ndarray
    """Per planned photo, the replay's camera heading less ``photos.csv``'s, degrees (180 where missing)."""

    def summary(self) -> dict[str, Any]:
        return {"ok": self.ok, **_replay_summary(self.replay, self.coverage, self.offsets_m, self.pitch_errors_deg,
                                                 self.heading_errors_deg),
                "planned_coverage": self.planned_coverage, "coverage_required": self.required}

    @property
    def ok(self) -> bool:
        """Every photo taken, within 1 m of its station, at its pass's pitch and its lane's camera heading (within
        :data:`HEADING_TOLERANCE_DEG`), and the coverage asked for."""
        return (self.replay.refused is None and len(self.replay.shots) == len(self.offsets_m)
                and bool(np.all(self.offsets_m <= 1.0)) and bool(np.all(np.abs(self.pitch_errors_deg) <= 0.01))
                and bool(np.all(np.abs(self.heading_errors_deg) <= HEADING_TOLERANCE_DEG))
                and (self.required is None or self.coverage.fraction >= self.required))


def replay_folder(folder: str | Path, parameters: Mapping[str, float] | None = None,
                  arm_offset_m: np.ndarray | None = None) -> FolderReplay:
    """Replay a survey folder's ``mission.plan`` as PX4 flies it (:func:`optplan.px4.replay.replay_mission`) with
    ``parameters`` set on the vehicle (default: the folder's ``vehicle.params``; ``{}`` for PX4's defaults), armed
    ``arm_offset_m`` (east, north, up, m) from the plan's home, the ground at the take-off point (default: there),
    and compute the coverage of the photos it takes (with those a resumed survey kept, ``kept.csv``).

    Raises
    ------
    InputError
        Not a successful survey folder, a file that does not read back, or an arming point outside the scene's
        bounds or below its ground.
    """
    from optplan.folder import open_plan_folder
    from optplan.photogrammetry.camera import Camera
    from optplan.photogrammetry.spec import survey_spec
    from optplan.photogrammetry.target import build_target
    from optplan.px4.parameters import read_params_file

    folder = Path(folder)
    opened = open_plan_folder(folder)
    summary = opened.summary
    if "survey" not in summary or not (folder / "mission.plan").is_file():
        raise InputError(str(folder), "mission.plan", None, "not a survey folder with a mission: run `optplan "
                         "survey SCENE --out DIR` on a scene with an origin")
    scene = opened.scene()
    plan = load_plan(folder / "mission.plan")
    recorded = plan.extra.get("origin") or {}
    try:
        home = Home.of_scene(scene) or Home(recorded["lat"], recorded["lon"], recorded["alt_ellipsoid_m"],
                                             recorded.get("geoid_height_m"))
    except (KeyError, TypeError, InputError):
        raise InputError(str(folder / "mission.plan"), "optplan.origin", recorded, "the scene has no origin and the "
                         "mission does not record the one it was written with: re-run `optplan survey`") from None
    s = summary["survey"]
    if not isinstance(s.get("camera_profile"), dict):
        raise InputError(str(folder / "summary.json"), "survey.camera_profile", None, "missing: the folder was "
                         f"written by an older optplan; re-run `optplan survey {scene.source} --out {folder}`")
    try:
        camera = Camera(**s["camera_profile"])
    except (TypeError, InputError) as e:
        raise InputError(str(folder / "summary.json"), "survey.camera_profile", s["camera_profile"], str(e)) from None
    spec = survey_spec(scene.survey, scene.source, gsd_cm=s["gsd_cm"], pitches_deg=s["pitches_deg"],
                       camera=camera)
    if parameters is None:
        parameters = read_params_file(folder / "vehicle.params")
    params = {k: v for k, v in parameters.items() if k in PX4_DEFAULTS}
    arm_at = None
    if arm_offset_m is not None:
        arm_at = planned_home(plan, home) + np.asarray(arm_offset_m, dtype=float)
        _check_arming(scene, arm_at)
    settings = ReplaySettings(params, arm_at, camera.trigger, camera.min_trigger_interval_s)
    flown = replay_mission(plan, home, settings)
    target = build_target(spec.target, scene, scene.source, coverage=spec.coverage)
    shots, yaw, pitch = flown.shots, flown.shot_yaw, flown.shot_pitch_deg
    if (folder / "kept.csv").is_file():         # a resumed survey: the photos taken before count too
        kept = read_photo_rows(folder / "kept.csv")
        shots, yaw, pitch = np.vstack([kept[:, 1:4], shots]), np.r_[kept[:, 4], yaw], np.r_[kept[:, 5], pitch]
    coverage = compute_coverage(target, (shots, yaw, pitch), camera, spec.gsd_m, scene, spec.min_views)
    photos = read_photo_rows(folder / "photos.csv")
    required = None if isinstance(s.get("flight"), dict) else float(s["coverage_required"])
    return FolderReplay(flown, coverage, float(s["coverage"]), required,
                        *_against(flown, photos[:, 1:4], photos[:, 5], photos[:, 4]))


def _check_arming(scene: apf.Scene, p: np.ndarray) -> None:
    """Refuse an arming point outside the scene's bounds (off its DEM) or inside its ground."""
    where = f"{np.round(p, 2).tolist()} m (ENU)"
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError("command line", "--arm", p.tolist(), "expected three finite numbers")
    if np.any(p[:2] < scene.bounds_min[:2]) or np.any(p[:2] > scene.bounds_max[:2]):
        raise InputError("command line", "--arm", where, f"outside the scene {scene.name!r}'s bounds, and so off "
                         "its ground (and DEM): the replay cannot know the ground there")
    if p[2] < scene.bounds_min[2] - 0.1 or float(scene.geometry.distance(p[None])[0]) < -0.1:
        raise InputError("command line", "--arm", where, "inside the ground or an obstacle (or below the scene's "
                         "floor): arm on the ground")
