"""What a survey asks for: the scene file's ``survey`` section, validated (``docs/survey.md``).

```yaml
survey:
  target: {region: [[x, y], ...], z: [zmin, zmax], min_slope_deg: 40}   # terrain or mesh inside a plan-view polygon
  # or target: {polygon: [[x, y, z], ...]}                              # a planar polygon (a box face)
  gsd_cm: 1.0
  overlap: {front: 0.75, side: 0.65}
  pitches_deg: [0, -30]
  camera: sony-a6000-16mm    # a built-in name or a mapping of the Camera's fields
  coverage: 0.95
  min_views: 3               # unoccluded views of a covered point at the GSD on the rock (2..10, default 3)
  max_flight_min: 25         # optional: the battery's flight time; longer surveys are split into flights
  reserve: 0.2               # the fraction of it kept in reserve (default 0.2)
  rehearsal: {min_complete: 0.95}   # optional: ok only if a rehearsal's model covers this share at 3 points/m^2
  convergence_deg: 10        # the gimbal's yaw off the face of alternate lanes, +- this (0: every photo faces it)
```
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, overload

from optplan.errors import InputError
from optplan.photogrammetry.camera import DEFAULT_CAMERA, Camera, load_camera, with_shutter

__all__ = ["RegionTarget", "PolygonTarget", "RehearsalRequirement", "SurveySpec", "survey_spec", "OVERRIDES",
           "REHEARSAL_DENSITIES", "CONVERGENCE_DEG", "MAX_CONVERGENCE_DEG"]

_KEYS = ("target", "gsd_cm", "overlap", "pitches_deg", "camera", "coverage", "min_views", "max_flight_min",
         "reserve", "convergence_deg", "rehearsal")
OVERRIDES = ("gsd_cm", "front", "side", "pitches_deg", "camera", "coverage", "min_views", "max_flight_min",
             "reserve", "shutter_s", "convergence_deg")
"""What :func:`survey_spec` (and :func:`optplan.survey`) take as keyword overrides of the section."""
MIN_VIEWS = 3
"""Unoccluded views a covered point needs by default (``optplan/photogrammetry/coverage.py``'s rule): two views
triangulate a point but nothing checks it; a third checks every match (a blunder of one pair shows), and SfM guidance
asks for at least three (``docs/survey.md``, the coverage rule's sources)."""
VIEWS_RANGE = (2, 10)
"""Accepted ``min_views``: two views triangulate a point; more than ten asks what no survey plan gives."""
MAX_PITCHES = 4
"""Most passes (gimbal pitches) a survey flies."""
MAX_GSD_CM = 100.0
"""Coarsest GSD asked for, cm/px (1 m/px: a satellite's, not a survey's)."""
MAX_FLIGHT_MIN = 1440.0
"""Longest battery time accepted, minutes (a day)."""
MAX_RESERVE = 0.9
"""Largest reserve, a fraction of the battery's flight time."""
MAX_CORNERS = 1000
"""Most corners of a target polygon or region."""
MAX_COORD_M = 1e6
"""Largest coordinate of a target corner or height band, m (scenes are local ENU frames)."""
CONVERGENCE_DEG = 10.0
"""Default :attr:`SurveySpec.convergence_deg`: every point of the face seen from two headings 20 degrees apart
(convergent views, the remedy for the doming that parallel views leave in self-calibrating structure from motion:
James and Robson 2014, Earth Surf. Process. Landforms 39:1413), and small enough that the far edge of the frame of
every built-in camera (half a horizontal field of view up to 37 degrees) still lies within the GSD at the lanes'
standoff on a plane (its depth ``cos d cos h / cos(d + h)`` = 1.15 of the centre's, below ``1 / STANDOFF`` = 1.18)."""
MAX_CONVERGENCE_DEG = 30.0
"""Largest :attr:`SurveySpec.convergence_deg` accepted, degrees (beyond it the far half of a wide frame leaves the
GSD and the incidence limit of 60 degrees)."""


@dataclass(frozen=True)
class RegionTarget:
    """The terrain or mesh surface inside a plan-view polygon and a height band, steeper than a slope."""

    region: tuple[tuple[float, float], ...]
    """Plan-view polygon, ENU metres (at least 3 corners, not self-intersecting)."""
    z: tuple[float, float]
    """Height band ``(zmin, zmax)``, m."""
    min_slope_deg: float = 40.0
    """Least slope of a surface element that belongs to the face, degrees from horizontal."""


@dataclass(frozen=True)
class PolygonTarget:
    """A planar polygon in 3-D (a wall, a box face), ENU metres."""

    polygon: tuple[tuple[float, float, float], ...]


REHEARSAL_DENSITIES = (1.0, 3.0, 10.0, 30.0)
"""Model point densities a rehearsal reports its completeness at, points/m^2 (``optplan.rehearsal.metrics``)."""


@dataclass(frozen=True)
class RehearsalRequirement:
    """What a survey asks of its rehearsal (``survey.rehearsal``): ``min_complete`` of the target's area at
    ``density`` model points/m^2 or more (``docs/rehearsal.md``).

    Raises
    ------
    InputError
        On a fraction out of (0, 1] or a density not among :data:`REHEARSAL_DENSITIES`.
    """

    min_complete: float = 0.95
    density: float = 3.0
    source: str = "survey"
    key: str = "survey.rehearsal.min_complete"

    def __post_init__(self) -> None:
        if not _number(self.min_complete) or not 0 < self.min_complete <= 1:
            raise InputError(self.source, self.key, self.min_complete, "expected a fraction in (0, 1], e.g. 0.95")
        if self.density not in REHEARSAL_DENSITIES:
            raise InputError(self.source, "survey.rehearsal.density", self.density, "expected one of "
                             f"{', '.join(f'{d:g}' for d in REHEARSAL_DENSITIES)} points/m^2")


@dataclass(frozen=True)
class SurveySpec:
    """A validated survey request (see the module docstring); construct it with :func:`survey_spec`, or directly.

    Raises
    ------
    InputError
        On a value out of range (named by its key under ``survey``).
    """

    target: RegionTarget | PolygonTarget
    gsd_cm: float
    """Worst ground sample distance accepted, cm/px."""
    front: float = 0.75
    """Overlap of consecutive photos along a lane, fraction."""
    side: float = 0.65
    """Overlap of neighbouring lanes, fraction."""
    pitches_deg: tuple[float, ...] = (0.0,)
    """Gimbal pitch of each pass, degrees (0 horizontal, negative down), flown in this order."""
    camera: Camera = field(default_factory=lambda: load_camera(DEFAULT_CAMERA))
    coverage: float = 0.95
    """Fraction of the target's area to cover."""
    min_views: int = MIN_VIEWS
    """Unoccluded views (in frame, within 60 degrees of the normal, at the GSD on the rock) a covered point needs,
    :data:`VIEWS_RANGE`."""
    max_flight_min: float | None = None
    """Longest flight the battery allows, minutes (take-off to landing); ``None``: not limited."""
    reserve: float = 0.2
    """Fraction of ``max_flight_min`` kept in reserve: each flight lasts at most ``max_flight_min * (1 - reserve)``."""
    rehearsal: RehearsalRequirement | None = None
    """What a rehearsal of the photos must show for the survey to be ``ok`` (``None``: no rehearsal needed)."""
    convergence_deg: float = CONVERGENCE_DEG
    """Convergent views, degrees: the gimbal yaws the camera this far off the face's heading, to the right on
    alternate lanes and to the left on the others (and the other way round on the next pass), so that neighbouring
    lanes see the face from headings twice this apart; 0: every photo faces the face. The lanes reduce it where the
    face does not allow it (:func:`optplan.photogrammetry.lanes.plan_lanes`)."""
    source: str = "survey"
    """Where the request came from (for messages)."""

    def __post_init__(self) -> None:
        src = self.source
        if not isinstance(src, str):
            raise InputError("survey()", "source", src, "expected a string naming where the request came from")
        if not isinstance(self.target, RegionTarget | PolygonTarget):
            raise InputError(src, "survey.target", self.target, "expected a RegionTarget or a PolygonTarget")
        _positive(self.gsd_cm, src, "survey.gsd_cm", "cm/px, e.g. 1.0", MAX_GSD_CM)
        for key in ("front", "side"):
            v = getattr(self, key)
            if not _number(v) or not 0 <= v <= 0.95:
                raise InputError(src, f"survey.overlap.{key}", v, "expected a fraction in 0..0.95 (e.g. 0.75)")
        _check_pitches(self.pitches_deg, src)
        if self.rehearsal is not None and not isinstance(self.rehearsal, RehearsalRequirement):
            raise InputError(src, "survey.rehearsal", self.rehearsal, "expected a RehearsalRequirement")
        if not isinstance(self.camera, Camera):
            raise InputError(src, "survey.camera", self.camera, "expected a Camera")
        if not _number(self.coverage) or not 0 < self.coverage <= 1:
            raise InputError(src, "survey.coverage", self.coverage, "expected a fraction in (0, 1], e.g. 0.95")
        lo, hi = VIEWS_RANGE
        if isinstance(self.min_views, bool) or not isinstance(self.min_views, int) or not lo <= self.min_views <= hi:
            raise InputError(src, "survey.min_views", self.min_views, f"expected a whole number of views in {lo}..{hi} "
                             f"(default {MIN_VIEWS}: each covered point seen, unoccluded, by that many photos)")
        if self.max_flight_min is not None:
            _positive(self.max_flight_min, src, "survey.max_flight_min", "minutes of flight a battery allows, e.g. 25",
                      MAX_FLIGHT_MIN)
        if not _number(self.reserve) or not 0 <= self.reserve <= MAX_RESERVE:
            raise InputError(src, "survey.reserve", self.reserve, f"expected the fraction of max_flight_min kept in "
                             f"reserve, 0..{MAX_RESERVE:g} (e.g. 0.2)")
        if not _number(self.convergence_deg) or not 0 <= self.convergence_deg <= MAX_CONVERGENCE_DEG:
            raise InputError(src, "survey.convergence_deg", self.convergence_deg, f"expected degrees in "
                             f"0..{MAX_CONVERGENCE_DEG:g}: the gimbal's yaw off the face on alternate lanes (e.g. "
                             f"{CONVERGENCE_DEG:g}; 0 for every photo facing the face)")

    @property
    def budget_s(self) -> float | None:
        """The longest flight planned, s: ``max_flight_min`` less the reserve (``None``: not limited)."""
        return None if self.max_flight_min is None else 60.0 * self.max_flight_min * (1.0 - self.reserve)

    @property
    def gsd_m(self) -> float:
        return self.gsd_cm / 100.0

    def summary(self) -> dict[str, Any]:
        return {"gsd_cm": self.gsd_cm, "overlap": {"front": self.front, "side": self.side},
                "pitches_deg": list(self.pitches_deg), "coverage_required": self.coverage,
                "min_views": self.min_views,
                "camera": self.camera.name, "camera_profile": self.camera.summary(),
                "max_flight_min": self.max_flight_min, "reserve": self.reserve,
                "convergence_deg_requested": self.convergence_deg,
                "rehearsal_required": None if self.rehearsal is None else {
                    "min_complete": self.rehearsal.min_complete, "density_per_m2": self.rehearsal.density}}


def _check_pitches(p: Any, src: str) -> None:
    if not isinstance(p, tuple) or not 1 <= len(p) <= MAX_PITCHES or not all(_number(v) and -90 <= v <= 30 for v in p):
        raise InputError(src, "survey.pitches_deg", p, f"expected 1 to {MAX_PITCHES} gimbal pitches in -90..30 "
                         "degrees (0 horizontal, negative down), e.g. [0, -30]")
    if len(set(p)) < len(p):
        raise InputError(src, "survey.pitches_deg", p, "each pitch once: a pass flown twice takes the same photos "
                         "twice")


def _number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


def _coordinate(v: Any) -> bool:
    return _number(v) and abs(v) <= MAX_COORD_M


def _positive(v: Any, source: str, key: str, hint: str, most: float) -> float:
    if not _number(v) or not 0 < v <= most:
        raise InputError(source, key, v, f"expected a number > 0 and at most {most:g} ({hint})")
    return float(v)


@overload
def _points(raw: Any, dim: Literal[2], source: str, key: str) -> tuple[tuple[float, float], ...]: ...


@overload
def _points(raw: Any, dim: Literal[3], source: str, key: str) -> tuple[tuple[float, float, float], ...]: ...


def _points(raw: Any, dim: int, source: str, key: str) -> tuple[tuple[float, ...], ...]:
    if not isinstance(raw, Sequence) or isinstance(raw, str) or not 3 <= len(raw) <= MAX_CORNERS:
        raise InputError(source, key, raw, f"expected a list of 3 to {MAX_CORNERS} points of {dim} coordinates")
    out = []
    for i, p in enumerate(raw):
        if (not isinstance(p, Sequence) or isinstance(p, str) or len(p) != dim
                or not all(_coordinate(v) for v in p)):
            raise InputError(source, f"{key}[{i}]", p, f"expected {dim} finite coordinates (metres, ENU, at most "
                             f"{MAX_COORD_M:g} from the origin)")
        out.append(tuple(float(v) for v in p))
    return tuple(out)


def _target(raw: Any, source: str) -> RegionTarget | PolygonTarget:
    key = "survey.target"
    if not isinstance(raw, Mapping) or not ({"region", "polygon"} & set(raw)):
        raise InputError(source, key, raw, "expected {region: [[x, y], ...], z: [zmin, zmax], min_slope_deg: 40} "
                         "or {polygon: [[x, y, z], ...]}")
    if "polygon" in raw:
        extra = sorted(set(raw) - {"polygon"}, key=str)
        if extra:
            raise InputError(source, f"{key}.{extra[0]}", raw[extra[0]], "a polygon target takes only 'polygon'")
        return PolygonTarget(_points(raw["polygon"], 3, source, f"{key}.polygon"))
    extra = sorted(set(raw) - {"region", "z", "min_slope_deg"}, key=str)
    if extra:
        raise InputError(source, f"{key}.{extra[0]}", raw[extra[0]], "unknown key (allowed: region, z, "
                         "min_slope_deg)")
    region = _points(raw["region"], 2, source, f"{key}.region")
    z = raw.get("z")
    if (not isinstance(z, Sequence) or isinstance(z, str) or len(z) != 2 or not all(_coordinate(v) for v in z)
            or not z[0] < z[1]):
        raise InputError(source, f"{key}.z", z, f"expected the height band [zmin, zmax], m, zmin < zmax, each at most "
                         f"{MAX_COORD_M:g} from 0")
    slope = raw.get("min_slope_deg", 40.0)
    if not _number(slope) or not 0 <= slope < 90:
        raise InputError(source, f"{key}.min_slope_deg", slope, "expected degrees in 0..90 (e.g. 40)")
    return RegionTarget(region, (float(z[0]), float(z[1])), float(slope))


def _rehearsal(raw: Any, source: str) -> RehearsalRequirement | None:
    if raw is None:
        return None
    if not isinstance(raw, Mapping) or set(raw) - {"min_complete", "density"}:
        raise InputError(source, "survey.rehearsal", raw, "expected {min_complete: 0.95} (and optionally density: 3, "
                         "points/m^2)")
    return RehearsalRequirement(raw.get("min_complete", 0.95), raw.get("density", 3.0), source)


def survey_spec(raw: Any, source: str = "survey", **overrides: Any) -> SurveySpec:
    """Validate a ``survey`` section (a mapping as in the module docstring) into a :class:`SurveySpec`.

    ``overrides`` replace fields after reading (the command line's ``--gsd``, ``--overlap``, ``--camera``,
    ``--shutter``, ``--convergence``): any of :data:`OVERRIDES`, ``None`` meaning not given; ``shutter_s`` replaces
    the camera's.

    Raises
    ------
    InputError
        Naming ``source`` and the key under ``survey`` on anything missing, unknown or out of range, or the override
        on an unknown or bad one.
    """
    if not isinstance(source, str):
        raise InputError("survey_spec()", "source", source, "expected a string naming where the section came from")
    unknown = sorted(set(overrides) - set(OVERRIDES))
    if unknown:
        raise InputError("survey()", unknown[0], overrides[unknown[0]], f"unknown setting (allowed: "
                         f"{', '.join(OVERRIDES)})")
    if raw is None:
        raise InputError(source, "survey", None, "the scene has no survey section: add one (target, gsd_cm, "
                         "overlap, pitches_deg, camera: see docs/survey.md)")
    if not isinstance(raw, Mapping):
        raise InputError(source, "survey", raw, "expected a mapping (target, gsd_cm, overlap, ...)")
    unknown = sorted(set(raw) - set(_KEYS), key=str)
    if unknown:
        raise InputError(source, f"survey.{unknown[0]}", raw[unknown[0]], f"unknown key (allowed: {', '.join(_KEYS)})")
    for key in ("target", "gsd_cm"):
        if key not in raw:
            raise InputError(source, f"survey.{key}", None, "is required")
    overlap = raw.get("overlap", {})
    if not isinstance(overlap, Mapping) or set(overlap) - {"front", "side"}:
        raise InputError(source, "survey.overlap", overlap, "expected {front: 0.75, side: 0.65}")
    pitches = raw.get("pitches_deg", [0.0])
    pitches = tuple(pitches) if isinstance(pitches, list | tuple) else pitches
    kw: dict[str, Any] = {"target": _target(raw["target"], source), "gsd_cm": raw["gsd_cm"],
                          "front": overlap.get("front", 0.75), "side": overlap.get("side", 0.65),
                          "pitches_deg": pitches, "camera": load_camera(raw.get("camera", DEFAULT_CAMERA), source),
                          "coverage": raw.get("coverage", 0.95), "min_views": raw.get("min_views", MIN_VIEWS),
                          "max_flight_min": raw.get("max_flight_min"), "reserve": raw.get("reserve", 0.2),
                          "convergence_deg": raw.get("convergence_deg", CONVERGENCE_DEG),
                          "rehearsal": _rehearsal(raw.get("rehearsal"), source), "source": source}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if "camera" in overrides:
        overrides["camera"] = load_camera(overrides["camera"], "command line", "--camera")
    if isinstance(overrides.get("pitches_deg"), list):
        overrides["pitches_deg"] = tuple(overrides["pitches_deg"])
    shutter = overrides.pop("shutter_s", None)
    kw.update(overrides)
    if shutter is not None:
        kw["camera"] = with_shutter(kw["camera"], shutter)
    return SurveySpec(**kw)
