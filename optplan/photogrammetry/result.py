"""What a survey ended with: its status and everything it produced."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from optplan.photogrammetry.photos import Photos
from optplan.photogrammetry.places import place
from optplan.photogrammetry.status import SurveyRefusal, SurveyStatus

if TYPE_CHECKING:
    from apf import Scene
    from optplan.photogrammetry.coverage import Coverage, Overlaps
    from optplan.photogrammetry.georef import Gcp
    from optplan.photogrammetry.lanes import LanePlan
    from optplan.photogrammetry.mission import SurveyMission
    from optplan.photogrammetry.spec import SurveySpec
    from optplan.photogrammetry.target import Target
    from optplan.pipeline import PlanResult
    from optplan.rehearsal.result import RehearsalResult, Site
    from optplan.setpoints.mission import Home

__all__ = ["SurveyStatus", "SurveyResult", "SurveyRefusal", "Photos", "RehearsalOutcome", "flight_folder"]


@dataclass(frozen=True)
class RehearsalOutcome:
    """A survey's rehearsal: its result, where it was made (the scene, target, camera) and the work folder holding
    its images and model until the output folder takes them (``rehearsal/``)."""

    result: RehearsalResult
    site: Site
    work: Path


@dataclass(frozen=True)
class SurveyResult:
    """A survey: the request, the target, the lanes, the flight (a plan of the whole survey path) and its photos.

    ``plan`` is ``None`` when the survey was refused before the flight was planned; ``photos`` and ``coverage``
    are ``None`` until there was a flyable trajectory. ``success`` needs the status ``OK``: the coverage, the
    clearance, every vehicle limit, the blur and the trigger interval (and the flight, with ``--fly``).
    """

    scene: Scene
    status: SurveyStatus
    reason: str
    spec: SurveySpec
    target: Target | None
    lanes: LanePlan | None
    plan: PlanResult | None
    photos: Photos | None = None
    coverage: Coverage | None = None
    flown_coverage: Coverage | None = None
    flown_positions: np.ndarray | None = None
    """``(k, 3)`` where the simulated vehicle was at each photo's time (with ``fly``)."""
    timings_s: dict[str, float] = field(default_factory=dict)
    extras: dict[str, Any] = field(default_factory=dict)
    refused_at: np.ndarray | None = None
    """Where a refusal happened, ENU metres (a lane's blocked segment, the point out of the bounds), when it says."""
    lanes_so_far: tuple[np.ndarray, ...] = ()
    """The lane paths planned before a refusal in the lanes' step (``lanes`` is ``None`` then)."""
    mission: SurveyMission | None = None
    """``mission.plan``, the vehicle parameters it needs and its replay as PX4 flies it (``None``: no mission, the
    summary's ``survey.mission`` says why)."""
    gcps: tuple[Gcp, ...] = ()
    """Suggested ground control markers (:func:`optplan.photogrammetry.georef.suggest_gcps`)."""
    home: Home | None = None
    """The geodetic position of the ENU origin (the scene's ``origin``, or the one given), ``None`` without."""
    flights: tuple[SurveyResult, ...] = ()
    """The flights of a survey longer than a battery, each a survey of its part of the lanes with its own plan,
    photos and mission (``coverage`` theirs alone); empty when the survey is one flight (this result). The survey's
    ``photos`` are then theirs one after the other, its ``coverage`` that of them all."""
    first_photo: int = 1
    """The number of the first photo (``photo_0001.jpg`` is 1; on from the photos kept after a resume)."""
    kept: Photos | None = None
    """The photos taken before a resume, kept (they count in ``coverage``; their stations are not flown again)."""
    rehearsal: RehearsalOutcome | None = None
    """The rehearsal of the photos (:mod:`optplan.rehearsal`), when one was asked for."""
    overlaps: Overlaps | None = None
    """The forward overlap of each photo and the side overlap of each lane achieved on the rock (``None`` until the
    survey has its photos, and for each flight of a split survey: the survey's is of all of them)."""

    @property
    def success(self) -> bool:
        return self.status is SurveyStatus.OK

    def summary(self) -> dict[str, Any]:
        """The machine-readable summary (``summary.json``): the flight's plan summary (without setpoints unless
        the survey succeeded), the survey's status as the status, and the ``survey`` key."""
        if self.plan is not None:
            out = self.plan.summary()
            if not self.success:
                out.pop("setpoints", None)
        else:
            sc = self.scene
            out = {"scene": sc.name, "scene_file": sc.source, "start": sc.start.tolist(), "goal": sc.goal.tolist(),
                   "clearance_m": sc.clearance}
            first = self.flights[0].plan if self.flights else None
            if first is not None:       # the flights' scene and vehicle, as each flight's summary binds them
                from optplan.folder import plan_reference

                out.update(vehicle=first.vehicle.name, reference=plan_reference(sc, first.vehicle))
        out.update(success=self.success, status=self.status.value, reason=self.reason, planner="survey")
        out["timings_s"] = {**out.get("timings_s", {}), **{k: round(v, 6) for k, v in self.timings_s.items()}}
        out["survey"] = self.survey_summary()
        return out

    def survey_summary(self) -> dict[str, Any]:
        """The ``survey`` key of ``summary.json``."""
        out: dict[str, Any] = {"status": self.status.value, "reason": self.reason, **self.spec.summary(),
                               "timings_s": {k: round(v, 6) for k, v in self.timings_s.items()}}
        if self.target is not None:
            out["target"] = {"points": len(self.target.points), "area_m2": self.target.area_m2,
                             "slope_deg": self.target.slope_deg}
        if self.lanes is not None:
            out["lanes"] = self.lanes.summary()
        if self.photos is not None:
            out["photos"] = len(self.photos)
            out["first_photo"] = self.first_photo
        if self.kept is not None:
            out["photos_kept"] = len(self.kept)         # taken before the resume (kept.csv), in the coverage
        if self.flights:
            out["flights"] = [_flight_row(k, f, self.spec.max_flight_min) for k, f in enumerate(self.flights)]
        return self._outcomes(out)

    def _outcomes(self, out: dict[str, Any]) -> dict[str, Any]:
        """``out`` with what the photos gave: coverage, overlaps, the flight, the mission, markers, rehearsal."""
        if self.coverage is not None:
            out.update(self.coverage.summary())
        if self.overlaps is not None and self.photos is not None:
            out["overlap_achieved"] = self.overlaps.summary(self.scene, self.photos.position, self.first_photo)
        if self.flown_coverage is not None:
            out["flown"] = {"coverage": self.flown_coverage.fraction, **self.extras.get("flown", {})}
        if self.refused_at is not None:
            out["refused_at"] = place(self.scene, self.refused_at)
        if self.mission is not None:
            out["mission"] = self.mission.summary()
        if self.gcps:
            from optplan.photogrammetry.georef import gcp_rows

            out["gcp"] = gcp_rows(list(self.gcps), self.home)
        if self.rehearsal is not None:
            out["rehearsal"] = self.rehearsal.result.brief()
        out.update({k: v for k, v in self.extras.items() if k != "flown"})
        return out


def flight_folder(k: int) -> str:
    """The folder of flight ``k`` (0 the first) in a survey's folder."""
    from optplan.folder import FLIGHT_FOLDERS

    return FLIGHT_FOLDERS[k]


def _flight_row(k: int, flight: SurveyResult, max_flight_min: float | None) -> dict[str, Any]:
    """A flight's line in the survey's summary: its folder, photos, lanes, time and share of the battery."""
    seconds = float(flight.extras.get("flight_time_s", math.nan))
    photos = 0 if flight.photos is None else len(flight.photos)
    out = {"folder": flight_folder(k), "photos": photos, "first_photo": flight.first_photo,
           "lanes": 0 if flight.lanes is None else len(flight.lanes.lanes), "flight_time_s": seconds,
           "battery": seconds / (60 * max_flight_min) if max_flight_min else None,
           "coverage_alone": None if flight.coverage is None else flight.coverage.fraction}
    if flight.mission is not None:
        out["mission"] = flight.mission.summary()
    return out
