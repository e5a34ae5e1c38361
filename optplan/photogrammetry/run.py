"""The survey flight: lanes, transits, one trajectory, the photos on it, and the coverage they give.

Steps (each a small function; :func:`survey` drives them and turns a :class:`SurveyRefusal` into the result):

1. the request (:func:`optplan.photogrammetry.spec.survey_spec`) and the target (:func:`build_target`);
2. the lanes (:func:`plan_lanes`) at the lane speed: the blur limit, the trigger interval and the vehicle; with a
   battery (``max_flight_min`` less the reserve) too short for them all, split into the fewest flights that fit it
   (:mod:`optplan.photogrammetry.flights`), steps 3 to 6 then made for each flight (:func:`_flights`) and the
   coverage counted on the photos of them all;
3. the path in three pieces: from the start to the first lane; the lanes and the transits between them; back to
   the start. Each transit is a straight segment (or climbs out of a take-off, descends into a landing) where it
   keeps the clearance and the ground rule, else planned by the pipeline (planner and smoother, :func:`optplan.plan`
   without minimum snap);
4. one minimum-snap trajectory per piece, rest to rest: the transits out and home at the vehicle's limits, the lanes
   with every speed capped at the lane speed (capped alike on every axis: a vertical limit far above the horizontal
   one makes the polynomials overshoot at the turns); joined into one trajectory, checked densely as one (exact
   clearance, the limits); from there on the survey flight is a plan on the pipeline's stages
   (:class:`optplan.pipeline.PlanRun`): sampled into setpoints with the heading fixed facing the face and checked as
   ``optplan plan`` checks its own (:func:`optplan.pipeline.stage_sample`);
5. the photos: at each station, the time the trajectory passes closest to it (in flying order), the camera's
   position there taken from the trajectory itself; the motion blur (speed times shutter over the finest GSD of
   the photo's views) and the trigger interval are measured, and when either is broken the speed cap is lowered
   by what was missed and the lanes of step 4 are solved again (at most :data:`SPEED_ROUNDS` times);
6. the coverage of those photos (:func:`compute_coverage`); the mission (``mission.plan``,
   :func:`optplan.photogrammetry.mission.plan_mission`) replayed as PX4 flies it, the coverage of the photos the
   replay takes (below the request: ``MISSION_FAILED``); and with ``fly`` the flight in RotorPy
   (:func:`optplan.pipeline.stage_fly`) and the photos where the simulated vehicle actually was;
7. with ``rehearsal`` settings or a ``survey.rehearsal`` requirement, the rehearsal of the photos
   (:func:`optplan.rehearsal.rehearse_photos`: rendered, reconstructed by COLMAP, judged); below the requirement,
   ``REHEARSAL_SHORT``.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

import apf
from apf import Scene, load_scene
from apf._types import FloatArray
from optplan.errors import InputError
from optplan.minsnap import MinsnapResult, check_feasibility, minimum_snap
from optplan.photogrammetry.camera import MAX_BLUR_PX, shutter_hint
from optplan.photogrammetry.coverage import (
    MIN_TRIANGULATION_DEG,
    Coverage,
    Overlaps,
    Shots,
    compute_coverage,
    photo_overlaps,
)
from optplan.photogrammetry.flights import (
    PRIOR_SCALES,
    UnitTimes,
    duration,
    split,
    too_long_reason,
    unit_times,
    untaken,
)
from optplan.photogrammetry.georef import Gcp, suggest_gcps
from optplan.photogrammetry.lanes import MIN_SPEED_MPS, Lane, LanePlan, plan_lanes, serpentine
from optplan.photogrammetry.mission import SurveyMission, plan_mission
from optplan.photogrammetry.photos import Photos
from optplan.photogrammetry.result import RehearsalOutcome, SurveyResult
from optplan.photogrammetry.resume import Resume
from optplan.photogrammetry.spec import OVERRIDES, SurveySpec, survey_spec
from optplan.photogrammetry.status import SurveyRefusal, SurveyStatus
from optplan.photogrammetry.target import Target, build_target
from optplan.pipeline import (
    MinsnapAttempt,
    PlanResult,
    PlanRun,
    PlanSettings,
    PlanStatus,
    plan,
    scene_vehicle,
    stage_fly,
    stage_sample,
)
from optplan.planners import PlannerResult
from optplan.planners.result import PlannerStatus
from optplan.rehearsal.result import RehearsalSettings
from optplan.setpoints import (
    Setpoints,
    YawSettings,
)
from optplan.setpoints.errors import MissionClearanceError
from optplan.setpoints.mission import Home, MissionEndError
from optplan.trajectory import Trajectory
from optplan.vehicle import VehicleProfile

__all__ = ["survey", "SPEED_ROUNDS", "SPLIT_ROUNDS"]

log = logging.getLogger(__name__)

SPEED_ROUNDS = 3
"""Most trajectories tried with a lowered speed cap when the blur or the trigger interval is broken."""
SPLIT_ROUNDS = 5
"""Most splits into flights tried, each with the estimates scaled by what the last one's flights took longer."""
CLOSE_LANES_M = 2.0
"""Lanes or photos closer than this get the lanes' trajectory with chords of at most :data:`CLOSE_LANES_M` between
its waypoints (minimum snap's ``max_chord_m``, at least 4 m by default): over longer chords the polynomials bulge
between the turns by up to about 0.5 m (0.6 m over lanes 0.42 m apart), more than half the spacing of close lanes,
and photos would be taken off their lanes. Farther apart, the default keeps the trajectory's waypoints (and minimum
snap's time) fewer."""
_DT = 0.01


@dataclass
class _Draft:
    """What a survey has produced so far; a refusal keeps it (the result shows how far the survey got)."""

    scene: Scene
    spec: SurveySpec
    target: Target | None = None
    lanes: LanePlan | None = None
    plan: PlanResult | None = None
    run: PlanRun | None = None
    """The survey flight on the pipeline's stages (its setpoints sampled and checked, flown)."""
    photos: Photos | None = None
    coverage: Coverage | None = None
    flown_coverage: Coverage | None = None
    flown_positions: np.ndarray | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    refused_at: np.ndarray | None = None
    lanes_so_far: tuple[np.ndarray, ...] = ()
    home: Home | None = None
    mission: SurveyMission | None = None
    gcps: tuple[Gcp, ...] = ()
    flights: tuple[_Draft, ...] = ()
    """The flights of a survey split into several (empty: the survey is one flight, this draft)."""
    taken: Photos | None = None
    """The photos taken before a resume (kept: they count in the coverage, their stations are not flown again)."""
    first_photo: int = 1
    """The number of the survey's first photo (``photo_0001.jpg``...: after a resume, the next one's)."""
    piece_s: tuple[float, ...] = ()
    """The durations of the flight's trajectory pieces (out, the lanes, home), s."""
    transits: dict[bytes, MinsnapResult] = field(default_factory=dict)
    """Minimum snap along each transit path planned, by the path (shared by the flights: many start alike)."""
    rehearsal_settings: RehearsalSettings | None = None
    rehearsal: RehearsalOutcome | None = None
    overlaps: Overlaps | None = None
    """The forward and side overlap the survey's photos achieve (of them all, not of each flight's)."""

    @contextlib.contextmanager
    def timed(self, stage: str) -> Iterator[None]:
        """Add the block's wall time to ``timings[stage]``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.timings[stage] = self.timings.get(stage, 0.0) + time.perf_counter() - t0

    def result(self, status: SurveyStatus, reason: str) -> SurveyResult:
        flights, first = [], self.first_photo
        for k, f in enumerate(self.flights):
            n = len(self.flights)
            part = {"index": k + 1, "of": n, "survey_coverage": None if self.coverage is None else
                    self.coverage.fraction, "note": f"flight {k + 1} of the {n} this survey is flown in, in order: "
                    "its coverage is of its own photos; the survey's, of them all, is in the survey folder"}
            flights.append(replace(f, gcps=self.gcps, first_photo=first, extras={**f.extras, "flight": part})
                           .result(status, f"flight {k + 1} of {n}: {reason}"))
            first += len(f.photos) if f.photos is not None else 0
        return SurveyResult(self.scene, status, reason, self.spec, self.target, self.lanes, self.plan, self.photos,
                            self.coverage, self.flown_coverage, self.flown_positions, self.timings, self.extras,
                            self.refused_at, self.lanes_so_far, self.mission, self.gcps, self.home, tuple(flights),
                            self.first_photo, self.taken, self.rehearsal, self.overlaps)


def survey(scene: Scene | str | os.PathLike[str], settings: PlanSettings | None = None, *,
           vehicle: VehicleProfile | str | Mapping[str, Any] | os.PathLike[str] | None = None,
           spec: SurveySpec | None = None, home: Home | Sequence[float] | None = None,
           resume: Resume | None = None, rehearsal: RehearsalSettings | None = None,
           **overrides: Any) -> SurveyResult:
    """Plan (and with ``settings.flight`` fly) the survey of a scene's ``survey`` section: in one flight, or split
    into the fewest flights that each fit the battery (``max_flight_min`` less the reserve).

    Parameters
    ----------
    scene : Scene or path
        A scene with a ``survey`` section (``docs/survey.md``); its goal may be its start.
    settings : PlanSettings, optional
        The transits' planner and smoother, minimum snap's settings, the setpoint rate and ``flight``; the yaw is the
        survey's own (facing the face), so ``settings.yaw`` must be the default.
    vehicle : VehicleProfile, name, mapping or YAML path, optional
        Default: the scene's, else ``px4-default``.
    spec : SurveySpec, optional
        The request; default: the scene's ``survey`` section with ``overrides`` (``gsd_cm``, ``front``, ``side``,
        ``pitches_deg``, ``camera``, ``coverage``).
    home : Home or (lat, lon, alt[, geoid_height_m]), optional
        The geodetic position of the ENU origin for the mission; default the scene's ``origin`` (a scene with
        terrain must not be given another: its origin places the DEM). Without either there is no mission.
    resume : Resume, optional
        The photos taken before (:func:`optplan.photogrammetry.resume.read_resume`): kept, counted in the coverage,
        their stations not flown again; the photos are numbered on from ``resume.first_photo``.
    rehearsal : RehearsalSettings, optional
        Rehearse the photos (render, COLMAP, judge: :mod:`optplan.rehearsal`); default: only when the request
        asks for a rehearsal result (``survey.rehearsal``), then with the default settings.

    Returns
    -------
    SurveyResult
        Never raises for a survey that merely fails: the status says why and what would work. Bad input raises
        :class:`apf.SceneError` or :class:`optplan.InputError` (an argument of the wrong type, an unknown override,
        a scene without a survey section, a value out of range, a target no photo can see).
    """
    if not isinstance(scene, Scene | str | os.PathLike):
        raise InputError("survey()", "scene", type(scene).__name__, "expected an apf.Scene or a scene file's path")
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    unknown = sorted(set(overrides) - set(OVERRIDES))
    if unknown:
        raise InputError("survey()", unknown[0], overrides[unknown[0]], f"unknown setting (allowed: "
                         f"{', '.join(OVERRIDES)})")
    if spec is not None and not isinstance(spec, SurveySpec):
        raise InputError("survey()", "spec", type(spec).__name__, "expected a SurveySpec (optplan.photogrammetry."
                         "survey_spec) or None")
    if spec is not None and any(v is not None for v in overrides.values()):
        raise InputError("survey()", next(k for k, v in overrides.items() if v is not None), "given with spec",
                         "give either spec or overrides of the scene's survey section, not both")
    settings = _checked(PlanSettings() if settings is None else settings, resume, rehearsal)
    draft = _Draft(scene, spec or survey_spec(scene.survey, scene.source, **overrides),
                   home=Home.for_scene(scene, home))
    if resume is not None:
        draft.taken, draft.first_photo = resume.photos, resume.first_photo
    draft.rehearsal_settings = rehearsal
    vehicle = scene_vehicle(scene, vehicle)
    status, reason = SurveyStatus.OK, "ok"
    with draft.timed("total"):
        try:
            _steps(draft, settings, vehicle)
        except SurveyRefusal as e:          # the result carries it (the command line prints it once)
            log.info("survey: %s", e.reason)
            status, reason = e.status, e.reason
            draft.refused_at, draft.lanes_so_far = e.where, e.lanes
    return draft.result(status, reason)


def _checked(settings: PlanSettings, resume: Resume | None, rehearsal: RehearsalSettings | None) -> PlanSettings:
    """``settings``, refused unless they are a survey's (and ``resume``, ``rehearsal`` of their types)."""
    if not isinstance(settings, PlanSettings):
        raise InputError("survey()", "settings", type(settings).__name__, "expected PlanSettings or None")
    if settings.yaw != YawSettings():
        raise InputError("survey()", "settings.yaw", settings.yaw.mode, "the survey sets the yaw itself (the camera "
                         "faces the face): leave it at the default")
    if settings.minsnap is None:
        raise InputError("survey()", "settings.minsnap", None, "a survey needs minimum snap (photos are timed on "
                         "the trajectory)")
    if rehearsal is not None and not isinstance(rehearsal, RehearsalSettings):
        raise InputError("survey()", "rehearsal", type(rehearsal).__name__, "expected RehearsalSettings "
                         "(optplan.rehearsal) or None")
    if resume is not None and not isinstance(resume, Resume):
        raise InputError("survey()", "resume", type(resume).__name__, "expected a Resume (optplan.photogrammetry."
                         "read_resume) or None")
    return settings


def _steps(d: _Draft, settings: PlanSettings, vehicle: VehicleProfile) -> None:
    """Steps 1 to 6 of the module docstring; a :class:`SurveyRefusal` ends them."""
    with d.timed("lanes"):
        d.target = build_target(d.spec.target, d.scene, d.scene.source, coverage=d.spec.coverage)
        d.lanes = plan_lanes(d.target, d.spec, d.scene, vehicle.max_speed_xy)
    log.info("survey: %d lanes at %.1f m standoff, %.2f m/s", len(d.lanes.lanes), d.lanes.standoff_m,
             d.lanes.speed_mps)
    flights = _flights(d, settings, vehicle)
    if len(flights) == 1:           # the survey is its one flight
        one = flights[0]
        d.lanes, d.plan, d.run, d.photos, d.extras = one.lanes, one.plan, one.run, one.photos, one.extras
        d.coverage = one.coverage if d.taken is None else _union_coverage(d, [_views(one.photos)])
        flights = [d]
    else:
        _join_flights(d, flights)
    coverage = d.coverage
    assert coverage is not None and d.target is not None and d.photos is not None   # every flight has its photos
    assert d.lanes is not None                                                      # and its lanes
    with d.timed("coverage"):
        d.overlaps = _overlaps(d.target, d.photos, d.lanes, d.spec)
    if coverage.fraction < d.spec.coverage:
        raise SurveyRefusal(SurveyStatus.COVERAGE_SHORT, _short_reason(coverage, d.spec, d.target, d.lanes.yaw_rad))
    with d.timed("gcp"):
        d.gcps = tuple(suggest_gcps(d.scene, d.target, d.photos, d.spec.camera, d.spec.gsd_m))
    if d.home is not None and d.spec.camera.trigger != "dji":
        with d.timed("mission"):
            _each(d, flights, "mission", _mission)
            _check_replays(d, flights)
    if settings.flight is not None:
        with d.timed("flight"):
            _each(d, flights, "flight", _fly)
            if d.flights or d.taken is not None:
                d.flown_coverage = _union_coverage(d, [_views(f.photos, f.flown_positions) for f in flights])
            if d.flights:
                offset = np.concatenate([np.linalg.norm(f.flown_positions - f.photos.position, axis=1)
                                         for f in flights if f.flown_positions is not None and f.photos is not None])
                d.extras["flown"] = {"max_photo_offset_m": float(offset.max()),
                                     "mean_photo_offset_m": float(offset.mean())}
    if d.rehearsal_settings is not None or d.spec.rehearsal is not None:
        with d.timed("rehearsal"):
            _rehearse(d)


def _rehearse(d: _Draft) -> None:
    """Step 7: the rehearsal of every photo (those kept by a resume too) into a work folder the output folder takes
    over (:func:`optplan.photogrammetry.write_survey`)."""
    import tempfile
    from pathlib import Path

    from optplan.rehearsal.result import Site
    from optplan.rehearsal.run import rehearse_photos

    assert d.target is not None and d.photos is not None        # step 7 follows the photos
    shots = [d.taken, d.photos] if d.taken is not None else [d.photos]
    rows = np.vstack([np.column_stack([p.t, p.position, p.yaw, p.pitch_deg]) for p in shots])
    work = Path(tempfile.mkdtemp(prefix="optplan-rehearsal-"))
    site = Site(d.scene, d.target, d.spec.camera, d.spec.gsd_m)
    result = rehearse_photos(site, rows, d.rehearsal_settings or RehearsalSettings(), work,
                             requirement=d.spec.rehearsal,
                             progress=lambda m: log.warning("survey: rehearsal: %s", m))
    d.rehearsal = RehearsalOutcome(result, site, work)
    if d.spec.rehearsal is not None and not result.ok:
        raise SurveyRefusal(SurveyStatus.REHEARSAL_SHORT, f"the rehearsal's model {result.reason} "
                            "(rehearsal.png shows where: fly more views there, or a finer GSD)")


def _each(d: _Draft, flights: list[_Draft], stage: str, step: Callable[[_Draft, str], None]) -> None:
    """``step(flight, which)`` on each flight in order (``which`` names it in a reason when there are several), timed
    in the flight's own ``timings`` (the survey's times the whole)."""
    for k, f in enumerate(flights):
        which = f"flight {k + 1}: " if len(flights) > 1 else ""
        with f.timed(stage) if f is not d else contextlib.nullcontext():
            step(f, which)


def _flights(d: _Draft, settings: PlanSettings, vehicle: VehicleProfile) -> list[_Draft]:
    """The survey's flights (:mod:`optplan.photogrammetry.flights`), each planned (steps 3 to 5): one without a
    battery limit, else the fewest that fit it. The split is made on estimates, the flights are planned, the
    estimates of the transits and of the lanes are scaled by what the planned ones took (:func:`_scales`), and the
    survey is split again while that promises fewer flights or a flight did not fit (:data:`SPLIT_ROUNDS` at
    most); a flight planned once is not planned again."""
    lanes = d.lanes
    assert lanes is not None        # step 2 (_steps) set them
    units = list(lanes.lanes) if d.taken is None else _untaken(d)
    clocks: list[dict[str, float]] = []         # each flight tried times its own stages; the survey, all of them
    try:
        return _split_and_plan(d, units, settings, vehicle, clocks)
    finally:
        for clock in clocks:
            for stage, seconds in clock.items():
                d.timings[stage] = d.timings.get(stage, 0.0) + seconds


def _split_and_plan(d: _Draft, units: list[Lane], settings: PlanSettings, vehicle: VehicleProfile,
                    clocks: list[dict[str, float]]) -> list[_Draft]:
    """:func:`_flights`' rounds; each flight planned with a clock of its own, appended to ``clocks``."""
    lanes, budget = d.lanes, d.spec.budget_s
    assert lanes is not None        # step 2 (_steps) set them

    def flight(group: list[Lane]) -> _Draft:
        clocks.append({})
        return _flight(d, group, settings, vehicle, clocks[-1])

    if budget is None:
        return [flight(units)]
    planned: dict[tuple[tuple[int, int, int], ...], _Draft] = {}
    best: list[_Draft] | None = None
    scales = PRIOR_SCALES
    for _ in range(SPLIT_ROUNDS):
        fewer = None if best is None else len(best) - 1          # once a split fits, one flight fewer is tried
        groups = _split(d, units, vehicle, budget, scales, fewer)
        if fewer == 0 or groups is None or all(key in planned for key, _ in groups):
            break
        try:
            for key, group in groups:
                if key not in planned:
                    planned[key] = flight(group)
        except SurveyRefusal:
            if best is None:
                raise
            break                   # one flight fewer cannot be flown: the split that fits stands
        drafts = [planned[key] for key, _ in groups]
        if all(f.extras["flight_time_s"] <= budget for f in drafts) and (best is None or len(drafts) < len(best)):
            best = drafts
        scales = _scales(d, vehicle, list(planned.values()))
        log.info("survey: %d flight(s) of %s min for %.1f min each; the estimates scaled by %.2f (transits) and "
                 "%.2f (lanes)", len(drafts), ", ".join(f"{f.extras['flight_time_s'] / 60:.1f}" for f in drafts),
                 budget / 60, *scales)
    if best is None:
        raise SurveyRefusal(SurveyStatus.TOO_LONG, too_long_reason(
            f"is not split into flights within the {duration(budget)} a flight may take in {SPLIT_ROUNDS} tries",
            lanes, d.spec))
    return best


def _scales(d: _Draft, vehicle: VehicleProfile, flights: list[_Draft]) -> tuple[float, float]:
    """What the planned ``flights`` took over their estimates, the most of any of them: the transits out and home
    with the take-off and landing, and the lanes with the turns between them (minimum snap's pieces apart)."""
    transit, body = 1.0, 1.0
    climb = _climb_s(d.scene, vehicle)
    for f in flights:               # at the lane speed the split assumed (a flight may have had to fly slower)
        assert f.lanes is not None and len(f.piece_s) == 3     # _flight planned its three pieces
        t = _estimates(d, vehicle, list(f.lanes.lanes))
        out, lanes_s, home = f.piece_s
        transit = max(transit, (out + home + climb) / (t.out_s[0] + t.home_s[-1]))
        body = max(body, lanes_s / t.body_s(0, len(t.lane_s) - 1))
    return 1.02 * transit, 1.02 * body


def _split(d: _Draft, units: list[Lane], vehicle: VehicleProfile, budget: float, scales: tuple[float, float],
           flights: int | None = None) -> list[tuple[tuple[tuple[int, int, int], ...], list[Lane]]] | None:
    """:func:`optplan.photogrammetry.flights.split` of ``units`` on the estimates of this scene and vehicle scaled by
    ``scales`` (transits, lanes)."""
    assert d.lanes is not None      # step 2 (_steps) set them

    def times(group: list[Lane], joined: list[Lane | None] | None = None) -> UnitTimes:
        return _estimates(d, vehicle, group, joined).scaled(*scales)

    return split(units, times, budget, d.spec, d.lanes, flights)


def _estimates(d: _Draft, vehicle: VehicleProfile, group: list[Lane],
               joined: list[Lane | None] | None = None) -> UnitTimes:
    """:func:`optplan.photogrammetry.flights.unit_times` of ``group`` in this survey: from its start to its goal, at
    the lane speed the split assumes, with the take-off and landing below the start."""
    assert d.lanes is not None      # step 2 (_steps) set them
    return unit_times(group, d.scene.start, d.scene.goal, d.lanes.speed_mps, vehicle, _climb_s(d.scene, vehicle),
                      joined)


def _flight(d: _Draft, units: list[Lane], settings: PlanSettings, vehicle: VehicleProfile,
            timings: dict[str, float]) -> _Draft:
    """One flight over ``units`` (lanes or pieces of lanes, flown as a serpentine from the start): steps 3 to 5,
    timed in ``timings``."""
    assert d.lanes is not None      # step 2 (_steps) set them
    whole = len(units) == len(d.lanes.lanes) and all(u is ln for u, ln in zip(units, d.lanes.lanes, strict=True))
    lanes = d.lanes if whole else replace(d.lanes, lanes=serpentine(units, d.scene.start))
    f = _Draft(d.scene, d.spec, d.target, lanes, home=d.home, timings=timings, transits=d.transits)
    with f.timed("transits"):
        pieces = _pieces(f.scene, lanes, settings)
    _photographed(f, pieces, settings, vehicle)
    return f


def _untaken(d: _Draft) -> list[Lane]:
    """The lanes, or their pieces, whose stations were not photographed before the survey resumed."""
    lanes, taken = d.lanes, d.taken
    assert lanes is not None and taken is not None      # called on a resumed survey after step 2
    tol = 0.5 * lanes.least_spacing_m
    units = [piece for lane in lanes.lanes      # a photo of another pass may stand at the same place
             for piece in untaken(lane, taken.position[taken.pitch_deg == lane.pitch_deg], tol)]
    if not units:
        raise InputError("command line", "--from-photo", len(taken) + 1, "every photo station of the survey was "
                         "photographed before it: nothing is left to fly")
    return units


def _join_flights(d: _Draft, flights: list[_Draft]) -> None:
    """The survey of several flights: their photos one after the other (each on its own flight's clock, its lanes
    numbered on from the last flight's), the coverage of them all (and of the photos kept when resumed)."""
    photos = [f.photos for f in flights if f.photos is not None]     # _flight returns only with the photos
    base = np.cumsum([0] + [int(p.lane.max()) + 1 for p in photos])

    def joined(k: str) -> np.ndarray:
        return np.concatenate([getattr(p, k) for p in photos])

    d.photos = Photos(joined("t"), joined("position"), joined("yaw"), joined("pitch_deg"),
                      np.concatenate([p.lane + b for p, b in zip(photos, base, strict=False)]), joined("speed"),
                      joined("lane_t"), joined("gimbal_yaw_deg"))
    d.coverage = _union_coverage(d, [_views(p) for p in photos])
    d.flights = tuple(flights)
    d.extras = {"flight_time_s": float(sum(f.extras["flight_time_s"] for f in flights)),
                "max_blur_px": max(f.extras["max_blur_px"] for f in flights),
                "min_photo_interval_s": min(f.extras["min_photo_interval_s"] for f in flights)}


def _views(photos: Photos | None, positions: np.ndarray | None = None) -> Shots:
    """``photos`` as :data:`~optplan.photogrammetry.coverage.Shots` (at ``positions`` instead of their own, where
    given: where they were flown)."""
    assert photos is not None       # a flight's photos, taken before anything asks for their coverage
    return (photos.position if positions is None else positions), photos.yaw, photos.pitch_deg


def _union_coverage(d: _Draft, views: Sequence[Shots]) -> Coverage:
    """The coverage of the photos of every flight (``views``) and of those kept from before a resume."""
    assert d.target is not None     # step 1 (_steps) set it
    every = ([_views(d.taken)] if d.taken is not None else []) + list(views)
    P, yaw, pitch = (np.concatenate([v[i] for v in every]) for i in range(3))
    return compute_coverage(d.target, (P, yaw, pitch), d.spec.camera, d.spec.gsd_m, d.scene, d.spec.min_views)


def _mission(d: _Draft, which: str = "") -> None:
    """Step 6: a flight's ``mission.plan``, replayed as PX4 flies it; refused when a leg or the landing breaks the
    scene's rule or PX4 would refuse the mission (``which`` names the flight in the reason)."""
    run, photos, lanes, target, home = d.run, d.photos, d.lanes, d.target, d.home
    assert run is not None and run.setpoints is not None and photos is not None and lanes is not None
    assert target is not None and home is not None      # steps 2 to 5 set them; _steps calls this with a home
    try:
        d.mission = plan_mission(d.scene, home, run.setpoints, photos, lanes, d.spec, target)
    except (MissionClearanceError, MissionEndError) as e:
        raise SurveyRefusal(SurveyStatus.MISSION_FAILED, f"{which}mission.plan cannot be flown safely: {e}") from None
    if d.mission.replay.refused:
        raise SurveyRefusal(SurveyStatus.MISSION_FAILED, f"{which}mission.plan replayed as PX4 flies it: "
                            f"{d.mission.replay.refused}")


def _check_replays(d: _Draft, flights: list[_Draft]) -> None:
    """Refuse the survey when the photos its missions take, replayed as PX4 flies them (with those kept from before
    a resume), cover less than asked."""
    missions = [f.mission for f in flights if f.mission is not None]        # _mission set every flight's
    assert d.photos is not None                                             # _steps joined the flights' photos
    replays = [m.replay for m in missions]
    coverage = missions[0].coverage if len(flights) == 1 and d.taken is None else _union_coverage(
        d, [(r.shots, r.shot_yaw, r.shot_pitch_deg) for r in replays])
    d.extras["replayed_coverage"] = coverage.fraction
    if coverage.fraction >= d.spec.coverage:
        return
    short = [(r, m) for r, m in zip(replays, missions, strict=True) if len(r.shots) < len(m.offsets_m)]
    flown = short[0][0] if short else replays[0]
    missed = [e for e in flown.events if "photo" in e] if short else []
    what = next(iter(missed or flown.events), "the photos land elsewhere")
    shots = sum(len(r.shots) for r in replays)
    raise SurveyRefusal(SurveyStatus.MISSION_FAILED, f"mission.plan replayed as PX4 flies it takes {shots} of "
                        f"{len(d.photos)} photos, covering {coverage.fraction:.3f} < {d.spec.coverage:g}: {what}")


def _photographed(d: _Draft, pieces: list[tuple[bool, np.ndarray]], settings: PlanSettings,
                  vehicle: VehicleProfile) -> None:
    """Steps 4 and 5: the trajectory (out and home at the vehicle's limits, the lanes at the lane speed) and its
    photos, the lane speed lowered while they break the blur or the trigger interval (:data:`SPEED_ROUNDS` at
    most)."""
    lanes, target = d.lanes, d.target
    assert lanes is not None and target is not None     # step 2 (_steps) set them
    cam, speed = d.spec.camera, lanes.speed_mps
    planned = _survey_path(d, pieces)
    lane_settings = settings
    if lanes.least_spacing_m < CLOSE_LANES_M:
        minsnap = settings.minsnap
        assert minsnap is not None      # survey() refuses settings without minimum snap
        chord = min(minsnap.max_chord_m or math.inf, CLOSE_LANES_M)
        lane_settings = replace(settings, minsnap=replace(minsnap, max_chord_m=chord))
    with d.timed("minsnap"):
        transits = {i: d.transits.get(p.tobytes()) or d.transits.setdefault(p.tobytes(), _snap(
            d.scene, p, vehicle, settings)) for i, (lane, p) in enumerate(pieces) if not lane}
    for _ in range(SPEED_ROUNDS):
        d.photos = d.coverage = None
        lane_vehicle = replace(vehicle, max_speed_xy=min(vehicle.max_speed_xy, speed), max_speed_up=min(
            vehicle.max_speed_up, speed), max_speed_down=min(vehicle.max_speed_down, speed))
        with d.timed("minsnap"):
            snaps = [_snap(d.scene, p, lane_vehicle, lane_settings) if lane else transits[i]
                     for i, (lane, p) in enumerate(pieces)]
            d.run = run = _joined(d, planned, snaps, vehicle, settings)
            d.piece_s = tuple(float(sn.trajectory.duration) for sn in snaps if sn.trajectory is not None)
        setpoints, snapped = run.setpoints, run.snapped
        assert setpoints is not None and snapped is not None    # _joined built the run on its trajectory and sampled it
        with d.timed("coverage"):
            d.photos = _photos(snapped.trajectory, setpoints, lanes)
            _check_on_lanes(d.photos, lanes)
            d.coverage = compute_coverage(target, _views(d.photos), cam, d.spec.gsd_m, d.scene, d.spec.min_views)
        d.extras = {**_photo_checks(d.photos, d.coverage, d.spec, lanes, setpoints),
                    "flight_time_s": _flight_time(d.scene, setpoints, vehicle)}
        run.timings.update(planner=planned.solve_time_s, minsnap=d.timings.get("minsnap", 0.0))
        d.plan = run.finish(PlanStatus.OK, "ok")
        blur, interval = d.extras["max_blur_px"], d.extras["min_photo_interval_s"]
        slower = min(MAX_BLUR_PX / max(blur, 1e-9), interval / cam.min_trigger_interval_s)
        if slower >= 1:
            return
        if 0.95 * slower * speed < MIN_SPEED_MPS:
            break
        speed *= 0.95 * slower
        d.lanes = lanes = replace(lanes, speed_mps=speed)
        log.info("survey: blur %.2f px, interval %.2f s: lowering the speed to %.2f m/s", blur, interval, speed)
    raise SurveyRefusal(SurveyStatus.PHOTO_LIMITS,
                        f"at a lane speed of {speed:.2f} m/s the photos break a limit: blur {blur:.2f} px (at most "
                        f"{MAX_BLUR_PX}), least interval between photos {interval:.2f} s (at least "
                        f"{cam.min_trigger_interval_s:g} s), and flying slower than {MIN_SPEED_MPS:g} m/s or more "
                        f"than {SPEED_ROUNDS} times is not tried: use a shorter shutter ({shutter_hint()}), or "
                        "less front overlap (--overlap, or survey.overlap.front)")


# -- step 3: one path ---------------------------------------------------------------------------------------------

def _pieces(scene: Scene, lanes: LanePlan, settings: PlanSettings) -> list[tuple[bool, np.ndarray]]:
    """The survey path in three pieces, each ``(at lane speed, path)``: the transit from the start to the first
    lane, the lanes with the transits between them, the transit home."""
    body = [lanes.lanes[0].path]
    for k, lane in enumerate(lanes.lanes[1:], start=1):
        body += [_transit(scene, body[-1][-1], lane.path[0], settings, f"to lane {k}")[1:-1], lane.path]
    return [(False, _transit(scene, scene.start, lanes.lanes[0].path[0], settings, "to lane 0")),
            (True, np.concatenate(body)), (False, _transit(scene, body[-1][-1], scene.goal, settings, "home"))]


def _transit(scene: Scene, a: np.ndarray, b: np.ndarray, settings: PlanSettings, what: str) -> np.ndarray:
    """A path from ``a`` to ``b``: the straight segment, else a vertical climb at ``a`` then straight, else
    straight then a vertical descent at ``b`` (each through the take-off or landing point of a start or goal on the
    ground, :attr:`apf.Scene.takeoff_leg`, or the flight band's floor), the first that keeps the clearance and the
    ground rule (:func:`apf.judge_path`); else the pipeline's planner and smoother."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    up, down = _leg_end(scene, a, scene.takeoff_leg), _leg_end(scene, b, scene.landing_leg)
    top = max(up[2], down[2])
    for legs in ([a, up, down, b], [a, up, [a[0], a[1], top], down, b], [a, up, [b[0], b[1], top], down, b]):
        candidate: FloatArray = np.array(legs, dtype=float)
        candidate = candidate[np.r_[True, np.linalg.norm(np.diff(candidate, axis=0), axis=1) > 1e-9]]
        if apf.judge_path(scene, candidate).ok:
            return candidate
    leg = replace(scene, start=a, goal=b, survey=None)
    log.info("survey: planning the transit %s", what)
    result = plan(leg, replace(settings, minsnap=None, flight=None))
    if not result.success:
        raise SurveyRefusal(SurveyStatus.NO_TRANSIT, f"the transit {what} from {np.round(a, 1).tolist()} to "
                            f"{np.round(b, 1).tolist()}: {result.reason}")
    return result.final_path


def _leg_end(scene: Scene, p: np.ndarray, leg: apf.takeoff.Leg) -> np.ndarray:
    """Where a transit from (to) ``p`` leaves (joins) the vertical above it: the scene's take-off (landing) point
    when ``p`` is that leg's base, else ``p`` raised to the flight band's floor where it lies lower."""
    if leg.low and np.array_equal(p, leg.base):
        return np.asarray(leg.top, dtype=float)
    return np.array([p[0], p[1], max(float(p[2]), float(scene.flight_bounds_min[2]))])


# -- step 4: the trajectory -----------------------------------------------------------------------------------

def _snap(scene: Scene, path: np.ndarray, vehicle: VehicleProfile, settings: PlanSettings) -> MinsnapResult:
    """Minimum snap, rest to rest, along one piece of the survey path."""
    snapped = minimum_snap(scene, path, vehicle, settings.minsnap)
    f = snapped.feasibility
    if not (snapped.success and snapped.trajectory is not None and f is not None and f.feasible):
        raise SurveyRefusal(SurveyStatus.NO_TRAJECTORY, f"minimum snap along the survey path from "
                            f"{np.round(path[0], 1).tolist()} to {np.round(path[-1], 1).tolist()}: "
                            f"{snapped.status.value}")
    return snapped


def _joined(d: _Draft, planned: PlannerResult, pieces: list[MinsnapResult], vehicle: VehicleProfile,
            settings: PlanSettings) -> PlanRun:
    """The pieces' trajectories one after the other (each at rest at its ends: continuous up to jerk), checked
    densely as one (:func:`optplan.minsnap.check_feasibility`, exact clearance and the vehicle's limits), as a plan
    whose setpoints, heading fixed facing the face, are the pipeline's stage (:func:`optplan.pipeline.stage_sample`:
    checked as ``optplan plan`` checks its own)."""
    parts: list[Trajectory] = []
    for p in pieces:
        assert p.trajectory is not None     # _snap returns only pieces with a trajectory
        parts.append(p.trajectory)
    trajectory = Trajectory(np.concatenate([tr.durations for tr in parts]),
                            np.concatenate([tr.coeffs for tr in parts]))
    report = check_feasibility(trajectory, d.scene, vehicle)
    if not report.feasible:
        raise SurveyRefusal(SurveyStatus.NO_TRAJECTORY, f"the survey's trajectory: {'; '.join(report.violations)}")
    reasons = [r for p in pieces for r in p.reasons]
    snapped = replace(pieces[0], trajectory=trajectory, waypoints=np.concatenate([p.waypoints for p in pieces]),
                      iterations=sum(p.iterations for p in pieces), feasibility=report,
                      build_time_s=sum(p.build_time_s for p in pieces),
                      solve_time_s=sum(p.solve_time_s for p in pieces),
                      extras={"reasons": reasons, "pieces": len(pieces)})
    assert d.lanes is not None          # step 2 (_steps) set them
    yaw = YawSettings(mode="fixed", fixed_yaw_rad=d.lanes.yaw_rad)
    run = PlanRun(d.scene, replace(settings, yaw=yaw), vehicle, planned=planned, snapped=snapped,
                  attempts=[MinsnapAttempt("survey path", snapped.status.value, snapped.reasons)])
    ended = stage_sample(run)
    if ended is not None:
        raise SurveyRefusal(SurveyStatus.NO_TRAJECTORY, f"the survey's setpoints: {ended.reason}")
    return run


def _survey_path(d: _Draft, pieces: list[tuple[bool, np.ndarray]]) -> PlannerResult:
    """The whole survey path as the planner stage's result (``path.csv``, the plan summary's ``path``)."""
    path = np.concatenate([p if k == 0 else p[1:] for k, (_, p) in enumerate(pieces)])
    clearance = d.scene.geometry.path_clearance(path) if d.scene.obstacles else math.inf
    assert d.lanes is not None          # step 2 (_steps) set them
    n, t = len(d.lanes.lanes), d.timings
    return PlannerResult(path, PlannerStatus.OK, "survey", "survey", n, 0, 0.0,
                         t.get("lanes", 0.0) + t.get("transits", 0.0), clearance,
                         {"detail": f"{n} lanes joined by transits"})


# -- step 5: the photos -----------------------------------------------------------------------------------------

def _photos(trajectory: Any, setpoints: Setpoints, lanes: LanePlan) -> Photos:
    """Each station's photo at the time the trajectory passes closest to it, in flying order; its camera's heading
    the vehicle's there less its lane's gimbal yaw."""
    ts = np.arange(0.0, trajectory.duration, _DT)
    X = trajectory.evaluate(ts, 0)
    tree = cKDTree(X)
    times, lane_of, pitch, lane_t, gimbal = [], [], [], [], []
    j = 0
    for k, lane in enumerate(lanes.lanes):
        begin = j = _pass_by(X, tree, j, lane.path[0])
        for station in lane.stations:
            j = _pass_by(X, tree, j, station)
            times.append(ts[j])
            lane_of.append(k)
            pitch.append(lane.pitch_deg)
            gimbal.append(lane.gimbal_yaw_deg)
        j = _pass_by(X, tree, j, lane.path[-1])
        lane_t.append((ts[begin], ts[j]))
    t = np.array(times)
    speed = np.linalg.norm(trajectory.evaluate(t, 1), axis=1)
    gimbal_yaw = np.array(gimbal, dtype=float)
    yaw = np.interp(t, setpoints.t, np.unwrap(setpoints.yaw)) - np.radians(gimbal_yaw)
    return Photos(t, trajectory.evaluate(t, 0), yaw, np.array(pitch, dtype=float), np.array(lane_of), speed,
                  np.array(lane_t), gimbal_yaw)


def _check_on_lanes(photos: Photos, lanes: LanePlan) -> None:
    """Refuse a trajectory that strays from its stations by more than half the least spacing of the lanes and
    photos (a photo could then be taken at a neighbouring lane's station, or twice at one)."""
    spacing = lanes.least_spacing_m
    stations = np.concatenate([ln.stations for ln in lanes.lanes])
    off = np.linalg.norm(photos.position - stations, axis=1)
    k = int(np.argmax(off))
    if off[k] > 0.5 * spacing:
        raise SurveyRefusal(SurveyStatus.NO_TRAJECTORY,
                            f"minimum snap's trajectory passes {off[k]:.2f} m from the station "
                            f"{np.round(stations[k], 2).tolist()} of lane {int(photos.lane[k])}, more than half the "
                            f"spacing of the lanes and photos ({spacing:.2f} m): lower the overlap (--overlap)")


def _pass_by(X: np.ndarray, tree: cKDTree, j: int, point: np.ndarray) -> int:
    """The index from ``j`` on where the sampled trajectory ``X`` first passes closest to ``point``: the nearest
    sample of the first run of samples within 0.5 m of the least distance.

    Measured on the samples the k-d tree ``tree`` of ``X`` finds: the nearest ones until one lies at ``j`` or after
    (the least distance is at most its ``r``), then all within ``r + 0.5`` m and a micrometre (more than the tree's
    rounding), which hold every sample within 0.5 m of the least; their distances are numpy's, as over ``X[j:]``."""
    k, idx = 8, np.zeros(0, dtype=np.intp)
    while not np.any(idx >= j) and k < 8 * len(X):      # the nearest k samples, k growing till one is at j on
        idx, k = np.atleast_1d(tree.query(point, k=min(k, len(X)))[1]), 8 * k
    r = float(np.linalg.norm(X[idx[idx >= j]] - point, axis=1).min())
    near = np.sort(np.asarray(tree.query_ball_point(point, r + 0.5 + 1e-6), dtype=np.intp))
    near = near[near >= j]
    d = np.linalg.norm(X[near] - point, axis=1)
    keep = d <= d.min() + 0.5
    near, d = near[keep], d[keep]
    run = int(np.flatnonzero(np.diff(np.append(near, near[-1] + 2)) > 1)[0]) + 1      # the first run of samples
    return int(near[np.argmin(d[:run])])


def _photo_checks(photos: Photos, coverage: Coverage, spec: SurveySpec, lanes: LanePlan,
                  setpoints: Setpoints) -> dict[str, Any]:
    """Blur, trigger interval and the photos' distance from the setpoints at their times."""
    cam = spec.camera
    gsd = np.where(np.isnan(coverage.photo_gsd_m), cam.gsd_m(lanes.standoff_m), coverage.photo_gsd_m)
    blur = photos.speed * cam.shutter_s / gsd
    sp = _at(photos.t, setpoints.t, setpoints.position)
    interval = float(np.diff(photos.t).min()) if len(photos) > 1 else math.inf
    duration = float(setpoints.duration)
    return {"max_blur_px": float(blur.max()), "min_photo_interval_s": interval,
            "max_photo_offset_m": float(np.linalg.norm(sp - photos.position, axis=1).max()),
            "duration_s": duration, "max_photo_speed_mps": float(photos.speed.max())}


def _at(t: np.ndarray, times: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``positions`` ``(n, 3)`` sampled at ``times``, linearly interpolated at ``t``, ``(len(t), 3)``."""
    return np.column_stack([np.interp(t, times, positions[:, i]) for i in range(3)])


def _flight_time(scene: Scene, setpoints: Setpoints, vehicle: VehicleProfile) -> float:
    """What the battery sees, s: the take-off from the ground below the start, the trajectory, the landing there."""
    return float(setpoints.duration) + _climb_s(scene, vehicle)


def _climb_s(scene: Scene, vehicle: VehicleProfile) -> float:
    """The take-off from the ground below the start to it and the landing back there, s."""
    start = scene.start
    ground = [float(o.height(start[None, :2])[0]) for o in scene.obstacles if type(o).ground]
    h = max(float(start[2]) - max(ground, default=float(scene.bounds_min[2])), 0.0)
    return h / vehicle.max_speed_up + h / vehicle.max_speed_down


def _overlaps(target: Target, photos: Photos, lanes: LanePlan, spec: SurveySpec) -> Overlaps:
    """The overlaps the photos achieve (:func:`optplan.photogrammetry.coverage.photo_overlaps`), each photo in the
    lane of the plan whose station of its pass it was taken at (the nearest: a flight may fly a piece of a lane),
    in the stations' order along it."""
    stations = np.concatenate([ln.stations for ln in lanes.lanes])
    lane = np.concatenate([np.full(len(ln.stations), k) for k, ln in enumerate(lanes.lanes)])
    rank = np.concatenate([np.arange(len(ln.stations)) for ln in lanes.lanes])
    pitch = np.concatenate([np.full(len(ln.stations), ln.pitch_deg) for ln in lanes.lanes])
    gap = np.linalg.norm(photos.position[:, None] - stations[None], axis=2)
    gap[photos.pitch_deg[:, None] != pitch[None]] = np.inf          # a photo of another pass may stand there too
    at = np.argmin(gap, axis=1)
    return photo_overlaps(target, _views(photos), spec, lane[at], rank[at])


def _short_reason(coverage: Coverage, spec: SurveySpec, target: Target, yaw_rad: float) -> str:
    """Why the coverage falls short, and what would help."""
    miss = ~coverage.covered
    lo, hi = target.points[miss].min(axis=0), target.points[miss].max(axis=0)
    seen_fine = float(target.areas[coverage.views >= coverage.min_views].sum() / target.areas.sum())
    facing = -target.normals[miss, :2] @ np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
    aside = facing < 0.5 * np.linalg.norm(target.normals[miss, :2], axis=1)      # more than 60 degrees off
    if aside.mean() > 0.5:
        hint = ("most of it faces more than 60 degrees away from the camera's heading (the ends of a slab, a "
                "gully's walls): narrow the region, or survey that side on its own")
    elif seen_fine > coverage.fraction + 0.01:
        hint = "occlusion hides part of it: add a pass at another pitch"
    else:
        hint = "raise the overlap, add a pass at another pitch, or accept a coarser GSD"
    return (f"coverage {coverage.fraction:.3f} < {spec.coverage:g}: {int(miss.sum())} of {len(target.points)} target "
            f"points between {np.round(lo, 1).tolist()} and {np.round(hi, 1).tolist()} have fewer than "
            f"{coverage.min_views} unoccluded views at {spec.gsd_cm:g} cm/px on the rock (incidence counted), or none "
            f"{MIN_TRIANGULATION_DEG:g} degrees apart; {hint}")


# -- step 6: the flight ---------------------------------------------------------------------------------------------

def _fly(d: _Draft, which: str = "") -> None:
    """A flight flown in RotorPy (the pipeline's stage), and the coverage of the photos where the simulated vehicle
    was (``which`` names the flight in the reason)."""
    log.info("survey: flying the setpoints in RotorPy")
    run, ph, target = d.run, d.photos, d.target
    assert run is not None and ph is not None and target is not None    # steps 2 to 5 set them
    ended = stage_fly(run)
    d.plan = ended or run.finish(PlanStatus.OK, "ok")
    if ended is not None:           # the pipeline's rule: a failed flight leaves no setpoints
        raise SurveyRefusal(SurveyStatus.FLIGHT_FAILED, f"{which}{ended.reason}")
    flight = run.flight
    assert flight is not None       # _fly runs with settings.flight set, and the flight did not end the plan
    flown = _at(ph.t, flight.t, flight.flown)
    d.flown_coverage = compute_coverage(target, (flown, ph.yaw, ph.pitch_deg), d.spec.camera, d.spec.gsd_m, d.scene,
                                        d.spec.min_views)
    offset = np.linalg.norm(flown - ph.position, axis=1)
    d.extras["flown"] = {"max_photo_offset_m": float(offset.max()), "mean_photo_offset_m": float(offset.mean())}
    d.flown_positions = flown
