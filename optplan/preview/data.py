"""What a preview shows, gathered once from a plan or a survey (in memory, or read back from its folder), so that
the page is drawn from one type whichever way it was reached."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from optplan.errors import InputError

if TYPE_CHECKING:
    from apf.scene import Scene
    from optplan.photogrammetry.camera import Camera
    from optplan.photogrammetry.result import SurveyResult
    from optplan.pipeline import PlanResult
    from optplan.setpoints.sampling import Setpoints
    from optplan.vehicle import VehicleProfile

__all__ = ["Preview", "Track", "SurveyLayer", "preview_of_plan", "preview_of_survey", "preview_of_folder",
           "MAX_TRACK_SAMPLES"]

MAX_TRACK_SAMPLES = 3000
"""Most trajectory samples the page carries (the time slider's stops; a long survey is decimated evenly)."""


@dataclass(frozen=True)
class Track:
    """The flown trajectory's samples: times (s), ENU positions and velocities (m, m/s) and headings (rad, ENU)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    yaw: np.ndarray

    @classmethod
    def of(cls, flights: Sequence[Setpoints]) -> Track:
        """The setpoints of one flight, or of several flown one after the other (the times run on), decimated
        evenly to at most :data:`MAX_TRACK_SAMPLES`."""
        t, p, v, y, offset = [], [], [], [], 0.0
        for sp in flights:
            t.append(sp.t + offset)
            p.append(sp.position)
            v.append(sp.velocity)
            y.append(sp.yaw)
            offset += float(sp.t[-1])
        n = sum(len(a) for a in t)
        keep = np.unique(np.linspace(0, n - 1, min(n, MAX_TRACK_SAMPLES)).round().astype(int))
        return cls(*(np.concatenate(a)[keep] for a in (t, p, v, y)))


@dataclass(frozen=True)
class SurveyLayer:
    """A survey's target, its coverage and its photos.

    Attributes
    ----------
    points : (m, 3) target points, ENU, m; ``views`` the unoccluded views counted at each, ``gsd_cm`` the finest
        ground sampling distance on the rock there (cm/px, ``nan`` unseen), ``covered`` whether it counts covered.
    min_views, gsd_cm_required : the survey's rule: views a point needs, and the GSD asked for.
    photo_t, photo_position, photo_yaw, photo_pitch_deg : each photo's time (s), camera position, heading (rad,
        ENU) and gimbal pitch (degrees).
    corners : (k, 4, 3) each photo's frame corners on the target's mean plane (``nan`` where a ray misses it).
    refused_at : where a refused survey was blocked, or ``None``.
    """

    points: np.ndarray
    views: np.ndarray
    gsd_cm: np.ndarray
    covered: np.ndarray
    min_views: int
    gsd_cm_required: float
    photo_t: np.ndarray
    photo_position: np.ndarray
    photo_yaw: np.ndarray
    photo_pitch_deg: np.ndarray
    corners: np.ndarray
    refused_at: np.ndarray | None = None

    def lanes(self) -> list[tuple[float, np.ndarray]]:
        """The photo stations joined into lanes, ``(pitch, (q, 3))`` each: a lane ends where the gimbal's pitch or
        the camera's heading changes, or the next station is more than three spacings away."""
        P = self.photo_position
        out: list[tuple[float, np.ndarray]] = []
        if len(P) == 0:
            return out
        step = np.linalg.norm(np.diff(P, axis=0), axis=1)
        spacing = float(np.median(step)) if len(step) else 0.0
        turn = np.abs(np.angle(np.exp(1j * np.diff(self.photo_yaw)))) > 1e-3
        breaks = np.flatnonzero((np.diff(self.photo_pitch_deg) != 0) | turn | (step > 3 * spacing)) + 1
        for run in np.split(np.arange(len(P)), breaks):
            out.append((float(self.photo_pitch_deg[run[0]]), P[run]))
        return out


@dataclass(frozen=True)
class Preview:
    """Everything the page draws."""

    title: str
    success: bool
    status: str
    reason: str
    scene: Scene
    vehicle: VehicleProfile
    paths: dict[str, np.ndarray]
    """The planner's and the smoother's polylines, ENU (lifted for a 2-D scene)."""
    track: Track | None
    survey: SurveyLayer | None = None
    facts: dict[str, str] = field(default_factory=dict)
    """Lines of the page's header: a name and what it says."""


# -- from a result in memory ----------------------------------------------------------------------------------------
def preview_of_plan(result: PlanResult) -> Preview:
    """The preview of a plan as :func:`optplan.plan` returns it."""
    scene = result.scene
    paths = {f"planner ({result.planner.method})": scene.lift(result.planner.path)}
    if result.smoother is not None:
        paths[f"smoothed ({result.smoother.solver})"] = scene.lift(result.smoother.path)
    track = Track.of([result.setpoints]) if result.success and result.setpoints is not None else None
    return Preview(scene.name, result.success, result.status.value, result.reason, scene, result.vehicle, paths,
                   track, facts=_plan_facts(result.summary()))


def preview_of_survey(result: SurveyResult, summary: dict[str, Any] | None = None) -> Preview:
    """The preview of a survey as :func:`optplan.survey` returns it (every flight of a split one); ``summary`` its
    ``result.summary()`` when already made."""
    flights = result.flights or (result,)
    plans = [f.plan for f in flights if f.plan is not None]
    ok = result.success
    paths: dict[str, np.ndarray] = {}
    for k, p in enumerate(plans):
        tag = f" flight {k + 1}" if len(plans) > 1 else ""
        paths[f"planner ({p.planner.method}){tag}"] = p.scene.lift(p.planner.path)
    setpoints = [p.setpoints for p in plans if p.setpoints is not None]
    track = Track.of(setpoints) if ok and setpoints and len(setpoints) == len(plans) else None
    layer = None
    if result.target is not None:
        layer = _survey_layer(result.target, result.coverage, result.spec.min_views,
                              result.spec.gsd_m, result.spec.camera, _all_photos(result), result.refused_at)
    summary = result.summary() if summary is None else summary
    return Preview(f"{result.scene.name}: survey", ok, result.status.value, result.reason, result.scene,
                   plans[0].vehicle if plans else _vehicle(result.scene), paths, track, layer,
                   _survey_facts(summary))


def _vehicle(scene: Scene) -> VehicleProfile:
    from optplan.vehicle import load_vehicle

    return load_vehicle(scene.vehicle)


def _all_photos(result: SurveyResult) -> np.ndarray | None:
    """``t,x,y,z,yaw,pitch`` rows of the survey's photos, those kept by a resume first (the coverage counts both)."""
    sets = [p for p in (result.kept, result.photos) if p is not None and len(p)]
    if not sets:
        return None
    return np.vstack([np.column_stack([p.t, p.position, p.yaw, p.pitch_deg]) for p in sets])


def _survey_layer(target: Any, cov: Any, min_views: int, gsd_m: float, camera: Camera, photos: np.ndarray | None,
                  refused_at: np.ndarray | None) -> SurveyLayer:
    """The layer of a survey's target (``cov`` its coverage, or ``None``) and photos (``t,x,y,z,yaw,pitch`` rows)."""
    points = target.points
    n = len(points)
    if cov is not None:
        views, covered = np.asarray(cov.views, dtype=int), np.asarray(cov.covered, dtype=bool)
        gsd = 100.0 * np.asarray(cov.best_gsd_m, dtype=float)
    else:
        views, covered, gsd = np.zeros(n, dtype=int), np.zeros(n, dtype=bool), np.full(n, np.nan)
    rows = np.zeros((0, 6)) if photos is None else np.asarray(photos, dtype=float)
    t, C, yaw, pitch = rows[:, 0], rows[:, 1:4], rows[:, 4], rows[:, 5]
    return SurveyLayer(points, views, gsd, covered, int(min_views), 100.0 * gsd_m, t, C, yaw, pitch,
                       frame_corners(C, yaw, pitch, camera, target),
                       None if refused_at is None else np.asarray(refused_at, dtype=float).reshape(-1)[:3])


def frame_corners(C: np.ndarray, yaw: np.ndarray, pitch_deg: np.ndarray, camera: Camera, target: Any) -> np.ndarray:
    """Each photo's frame corners ``(k, 4, 3)`` projected along their rays onto the target's mean plane (``nan``
    where a corner's ray does not meet the plane in front of the camera)."""
    from optplan.photogrammetry.camera import camera_axes

    if len(C) == 0:
        return np.zeros((0, 4, 3))
    axis, right, up = camera_axes(yaw, pitch_deg)
    th, tv = camera.half_tangents
    signs = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], dtype=float)
    rays = axis[:, None] + signs[None, :, :1] * th * right[:, None] + signs[None, :, 1:] * tv * up[:, None]
    denom = rays @ target.n
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = ((target.centre - C) @ target.n)[:, None] / denom
    lam = np.where((np.abs(denom) > 1e-9) & (lam > 0), lam, np.nan)
    return np.asarray(C[:, None] + lam[..., None] * rays)


def _plan_facts(summary: dict[str, Any]) -> dict[str, str]:
    facts = {"planner": str(summary.get("planner", "?"))}
    path = summary.get("path") or {}
    if isinstance(path, dict) and "length_m" in path:
        facts["path"] = f"{path['length_m']:.2f} m, least clearance {path.get('min_clearance_m', float('nan')):.3f} m"
    sm = summary.get("smoothed") or {}
    if isinstance(sm, dict) and "length_m" in sm:
        facts["smoothed"] = f"{sm['length_m']:.2f} m, least clearance {sm.get('min_clearance_m', float('nan')):.3f} m"
    sp = summary.get("setpoints") or {}
    if isinstance(sp, dict) and "duration_s" in sp:
        facts["flight"] = f"{sp['duration_s']:.1f} s, {sp.get('count', '?')} setpoints at {sp.get('rate_hz', '?')} Hz"
    return facts


def _survey_facts(summary: dict[str, Any]) -> dict[str, str]:
    facts = _plan_facts(summary)
    s = summary.get("survey") or {}
    if not isinstance(s, dict):
        return facts
    if "photos" in s:
        facts["photos"] = f"{s['photos']}, GSD asked {s.get('gsd_cm', '?')} cm/px, worst on the rock " \
                          f"{s.get('worst_gsd_cm', float('nan')):.2f} cm/px"
    if "coverage" in s:
        facts["coverage"] = f"{s['coverage']:.3f} of the target (asked {s.get('coverage_required', '?')}), " \
                            f"{s.get('min_views', '?')} views a point"
    if s.get("flights"):
        facts["flights"] = f"{len(s['flights'])}"
    return facts


# -- from a folder --------------------------------------------------------------------------------------------------
def preview_of_folder(folder: str | Path) -> Preview:
    """The preview of an ``optplan plan`` or ``optplan survey`` output folder, failed ones included (read back and
    checked: the scene must be the one it was planned in).

    Raises
    ------
    InputError
        Not an output folder of ours, or one whose files do not read or whose scene changed.
    """
    from optplan.folder import FLIGHT_FOLDERS, PlanFolder, read_summary

    path = Path(folder)
    file = path / "summary.json"
    summary = read_summary(path, "`optplan plan` or `optplan survey`")
    if not isinstance(summary.get("status"), str):
        raise InputError(str(file), "status", None, "not an optplan summary: re-run `optplan plan` or `survey`")
    survey = summary.get("survey")
    flights = [path / f for f in FLIGHT_FOLDERS if (path / f / "summary.json").is_file()] \
        if isinstance(survey, dict) and survey.get("flights") else []
    if isinstance(survey, dict) and summary.get("success") is True:
        return _survey_from_folder(path, summary, flights)
    folders = [(f, json.loads((f / "summary.json").read_text())) for f in flights] or [(path, summary)]
    scene = _scene(*folders[0])
    paths = {}
    for k, (f, _) in enumerate(folders):
        tag = f" flight {k + 1}" if len(folders) > 1 else ""
        for name, label in (("path.csv", f"planner ({summary.get('planner', '?')})"), ("smoothed.csv", "smoothed")):
            if (f / name).is_file():
                paths[label + tag] = _read_xyz(f / name)
    success = summary.get("success") is True
    track = None
    if success:
        track = Track.of([PlanFolder(f, s).setpoints() for f, s in folders])
    vehicle = PlanFolder(folders[0][0], folders[0][1]).vehicle() if "reference" in summary else _vehicle(scene)
    layer = None
    if isinstance(survey, dict):
        layer = _refused_layer(scene, survey, path)
    title = f"{scene.name}: survey" if isinstance(survey, dict) else scene.name
    facts = _survey_facts(summary) if isinstance(survey, dict) else _plan_facts(summary)
    return Preview(title, success, summary["status"], str(summary.get("reason", "")), scene, vehicle, paths, track,
                   layer, facts)


def _scene(folder: Path, summary: dict[str, Any]) -> Scene:
    """The scene of a folder: checked to be the plan's where it records its digests (``reference``); a refused
    survey records none, so its scene file is read as it is now."""
    from apf import load_scene
    from optplan.folder import PlanFolder

    if "reference" in summary:
        return PlanFolder(folder, summary).scene()
    recorded = summary.get("scene_file")
    where = Path(str(recorded))
    if not where.is_absolute() and not where.is_file():
        where = folder / where
    if not isinstance(recorded, str) or not where.is_file():
        raise InputError(str(folder / "summary.json"), "scene_file", recorded, "no such scene file (moved?)")
    try:
        return load_scene(where, start=summary["start"], goal=summary["goal"], clearance=summary["clearance_m"])
    except KeyError as e:
        raise InputError(str(folder / "summary.json"), str(e.args[0]), None, "missing: re-run the plan") from None


def _survey_from_folder(path: Path, summary: dict[str, Any], flights: list[Path]) -> Preview:
    """A successful survey's folder: its photos as planned, and their coverage computed again on its scene."""
    from optplan.folder import PlanFolder
    from optplan.photogrammetry.coverage import compute_coverage
    from optplan.rehearsal.run import open_survey_folder

    sf = open_survey_folder(path)
    site, rows = sf.site, sf.photos
    s = summary["survey"]
    min_views = int(s.get("min_views", 3))
    cov = compute_coverage(site.target, (rows[:, 1:4], rows[:, 4], rows[:, 5]), site.camera, site.gsd_m, site.scene,
                           min_views)
    layer = _survey_layer(site.target, cov, min_views, site.gsd_m, site.camera, rows, None)
    folders = flights or [path]
    plan_folders = [PlanFolder(f, json.loads((f / "summary.json").read_text())) for f in folders]
    paths = {}
    for k, f in enumerate(folders):
        if (f / "path.csv").is_file():
            tag = f" flight {k + 1}" if len(folders) > 1 else ""
            paths[f"planner ({summary.get('planner', '?')}){tag}"] = _read_xyz(f / "path.csv")
    track = Track.of([pf.setpoints() for pf in plan_folders])
    return Preview(f"{site.scene.name}: survey", True, summary["status"], str(summary.get("reason", "")), site.scene,
                   plan_folders[0].vehicle(), paths, track, layer, _survey_facts(summary))


def _refused_layer(scene: Scene, survey: dict[str, Any], path: Path) -> SurveyLayer | None:
    """The target of a survey that failed or was refused (no photos to show), and where it was blocked."""
    from optplan.photogrammetry.spec import survey_spec
    from optplan.photogrammetry.target import build_target

    if scene.survey is None:
        return None
    try:
        spec = survey_spec(scene.survey, scene.source)
        target = build_target(spec.target, scene, scene.source, coverage=spec.coverage)
    except InputError:
        return None
    at = survey.get("refused_at")
    enu = at.get("enu_m") if isinstance(at, dict) else None
    refused = np.asarray(enu, dtype=float) if isinstance(enu, list) and len(enu) == 3 else None
    return _survey_layer(target, None, spec.min_views, spec.gsd_m, spec.camera, None, refused)


def _read_xyz(file: Path) -> np.ndarray:
    """An ``x,y,z`` CSV of ours (``path.csv``, ``smoothed.csv``), checked to be finite numbers."""
    try:
        rows = np.loadtxt(file, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as e:
        raise InputError(str(file), "<file>", None, f"does not read as x,y,z rows ({e})") from None
    if rows.shape[1] != 3 or not np.isfinite(rows).all():
        raise InputError(str(file), "<rows>", rows.shape, "must be rows of three finite numbers x,y,z")
    return rows
