"""The whole job: scene -> planner -> smoother -> minimum snap -> setpoints, and the output folder.

Each stage runs on its own settings and returns its own result; :func:`plan` chains them and judges the final
output by exact geometry and the vehicle model: ``success`` is true only when what would be flown keeps the
clearance and every vehicle limit.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from apf import SafeZone, Scene, load_scene, path_length
from optplan._io import InterruptWatch, jsonable
from optplan.errors import InputError
from optplan.folder import plan_reference
from optplan.minsnap import MinsnapResult, MinsnapSettings, minimum_snap
from optplan.planners import PlannerResult, ShortenSettings, plan_path
from optplan.setpoints import (
    SetpointLimitError,
    Setpoints,
    UnsafeSetpointsError,
    YawSettings,
    check_flyable,
    sample_setpoints,
)
from optplan.setpoints.flyable import scene_violation
from optplan.smoother import SmootherResult, SmootherSettings, smooth_path
from optplan.vehicle import VehicleProfile, load_vehicle

if TYPE_CHECKING:
    from optplan.fly import FlightResult, FlightSettings
    from optplan.trajectory import Trajectory

__all__ = ["PlanSettings", "PlanResult", "PlanStatus", "MinsnapAttempt", "PlanRun", "STAGES", "plan", "run_stages",
           "stage_fly", "stage_sample"]

log = logging.getLogger(__name__)

T = TypeVar("T")


class PlanStatus(StrEnum):
    """How a whole plan ended."""

    OK = "ok"
    NO_PATH = "no path: the planner found no route that keeps the clearance"
    NO_TRAJECTORY = "no flyable trajectory: minimum snap could not meet the clearance and vehicle limits"
    UNSAFE = "rejected: the final output breaks the clearance or the bounds"
    FLIGHT_FAILED = "rejected: the simulated flight (RotorPy) did not track the trajectory safely"
    PATH_ONLY = "ok: path only (minimum snap skipped, so no setpoints)"


@dataclass(frozen=True)
class PlanSettings:
    """Settings of :func:`plan`: one field per stage, named after it; a stage runs when its field is not None.

    Attributes
    ----------
    planner : str or SZSettings, MIPSettings, SearchSettings, AutoSettings
        The planner's settings (their class names the planner: :func:`optplan.planners.settings_class`), or a
        planner's name (any case) for its defaults: ``"auto"`` (never stays stuck), ``"sz"``, ``"mip"``,
        ``"search"`` or a method registered in :data:`optplan.planners.METHODS`. A name is stored as its default
        settings; :attr:`planner_name` gives the name back.
    shorten : ShortenSettings or None
        How the planner's path is shortened in the exact free space (``optplan/planners/shorten.py``); ``None``:
        the planner's own path, as the paper's methods make it.
    smoother : SmootherSettings or None
        The smoothing NLP (points, solver ...); ``None``: no smoothing.
    minsnap : MinsnapSettings or None
        The minimum-snap QP (degree, QP solver ...); ``None``: the path only (no timing, hence no setpoints).
    rate_hz : float
        Setpoint rate, Hz.
    yaw : YawSettings
        Yaw mode of the setpoints (default: along the velocity).
    flight : FlightSettings or None
        Fly the setpoints in the RotorPy simulator (the ``sim`` extra) after planning, flown and judged with these
        settings (tracking bound ...); a failed flight makes the plan fail. ``None``: no flight.
    """

    planner: object = "auto"
    shorten: ShortenSettings | None = field(default_factory=ShortenSettings)
    smoother: SmootherSettings | None = field(default_factory=SmootherSettings)
    minsnap: MinsnapSettings | None = field(default_factory=MinsnapSettings)
    rate_hz: float = 50.0
    yaw: YawSettings = field(default_factory=YawSettings)
    flight: FlightSettings | None = None

    def __post_init__(self) -> None:
        from optplan.fly.settings import FlightSettings
        from optplan.planners.registry import canonical_planner, planner_names
        from optplan.planners.settings import planner_of, settings_class
        from optplan.setpoints.sampling import MAX_RATE_HZ, MIN_RATE_HZ

        src = "plan settings"
        if isinstance(self.planner, str):
            name = canonical_planner(self.planner)
            if name not in planner_names():
                raise InputError(src, "planner", self.planner, f"choose one of {', '.join(planner_names())}")
            object.__setattr__(self, "planner", settings_class(name)())
        if planner_of(self.planner) is None:
            raise InputError(src, "planner", type(self.planner).__name__, "expected a planner name or settings ("
                             + ", ".join(settings_class(n).__name__ for n in planner_names()) + ")")
        for key, kind in (("shorten", ShortenSettings), ("smoother", SmootherSettings), ("minsnap", MinsnapSettings),
                          ("flight", FlightSettings), ("yaw", YawSettings)):
            value = getattr(self, key)
            if not (isinstance(value, kind) or (value is None and key != "yaw")):
                raise InputError(src, key, type(value).__name__, f"expected {kind.__name__}"
                                 + (" or None" if key != "yaw" else ""))
        rate = self.rate_hz
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not MIN_RATE_HZ < rate <= MAX_RATE_HZ:
            raise InputError(src, "rate_hz", rate, f"expected a setpoint rate above {MIN_RATE_HZ:g} Hz (PX4 leaves "
                             f"OFFBOARD below it) and at most {MAX_RATE_HZ:g} Hz; 50 is usual")

    @property
    def planner_name(self) -> str:
        """The planner's name (``"auto"``, ``"sz"``, ``"mip"``, ``"search"`` or a registered method's)."""
        from optplan.planners.settings import planner_of

        name = planner_of(self.planner)
        assert name is not None     # checked at construction
        return name


@dataclass(frozen=True)
class MinsnapAttempt:
    """One call of minimum snap in :func:`plan`'s sequence of attempts (the first success ends it)."""

    what: str
    """Which path and settings, e.g. ``"smoothed path"`` or ``"search planner's path"``."""
    status: str
    """The stage's status (``"ok"`` or a sentence)."""
    reasons: tuple[str, ...]
    """The stage's reasons (every fix, fallback or failure)."""

    def summary(self) -> dict[str, Any]:
        return {"what": self.what, "status": self.status, "reasons": list(self.reasons)}


@dataclass(frozen=True)
class PlanResult:
    """Everything one plan produced, stage by stage.

    Attributes
    ----------
    scene : Scene
    status : PlanStatus
    reason : str
        The deciding stage's own status (why a plan failed), or ``"ok"``.
    vehicle : VehicleProfile
    planner : PlannerResult
    smoother : SmootherResult or None
        ``None`` when smoothing was off.
    minsnap : MinsnapResult or None
        ``None`` when minimum snap was off or there was no path.
    setpoints : Setpoints or None
        Only for a successful plan with minimum snap.
    timings_s : dict
        Seconds per stage (build + solve) and in total.
    flight : FlightResult or None
        The simulated flight, when asked for and the plan got that far.
    settings : PlanSettings
        The settings the plan was made with.
    minsnap_attempts : tuple of MinsnapAttempt
        Every minimum-snap call in order (:func:`plan` tries other paths and settings when the first fails);
        :attr:`minsnap` is the last one's result.
    """

    scene: Scene
    status: PlanStatus
    reason: str
    vehicle: VehicleProfile
    planner: PlannerResult
    smoother: SmootherResult | None
    minsnap: MinsnapResult | None
    setpoints: Setpoints | None
    timings_s: dict[str, float]
    flight: FlightResult | None = None
    settings: PlanSettings = field(default_factory=PlanSettings)
    minsnap_attempts: tuple[MinsnapAttempt, ...] = ()

    @property
    def success(self) -> bool:
        return self.status in (PlanStatus.OK, PlanStatus.PATH_ONLY)

    @property
    def final_path(self) -> np.ndarray:
        """The geometric path handed to minimum snap (smoothed when smoothing succeeded)."""
        if self.smoother is not None and self.smoother.success:
            return self.smoother.path
        return self.planner.path

    def summary(self) -> dict[str, Any]:
        """The machine-readable summary (``summary.json``, design contract)."""
        p = self.planner
        out: dict[str, Any] = {
            "scene": self.scene.name, "success": self.success, "status": self.status.value,
            "reason": self.reason, "planner": p.method, "planner_requested": p.planner,
            "scene_file": self.scene.source, "vehicle": self.vehicle.name,
            "start": self.scene.start.tolist(), "goal": self.scene.goal.tolist(),
            "clearance_m": self.scene.clearance, "ground_clearance_m": self.scene.ground_clearance,
            "reference": plan_reference(self.scene, self.vehicle),
            "timings_s": {k: round(v, 6) for k, v in self.timings_s.items()},
            "path": {"points": int(len(p.path)), "length_m": path_length(p.path), "min_clearance_m": p.min_clearance_m,
                     "status": p.status.value, "iterations": p.iterations, "field_evaluations": p.field_evaluations},
        }
        if self.smoother is not None:
            s = self.smoother
            out["smoothed"] = {"points": int(len(s.path)), "length_m": s.length_after_m,
                               "min_clearance_m": s.min_clearance_m, "status": s.status.value, "solver": s.solver,
                               "iterations": s.iterations, "smoothness_before": s.smoothness_before,
                               "smoothness_after": s.smoothness_after, "message": s.message,
                               "return_status": s.return_status}
        if self.minsnap is not None:
            m, f = self.minsnap, self.minsnap.feasibility
            out["trajectory"] = {"status": m.status.value, "segments": max(int(len(m.waypoints)) - 1, 0),
                                 "iterations": m.iterations, "feasible": False}
            if f is not None:
                out["trajectory"].update(f.summary())
            out["trajectory"]["attempts"] = [a.summary() for a in self.minsnap_attempts]
        if self.flight is not None:
            out["flight"] = self.flight.summary()
        if self.setpoints is not None:
            out["setpoints"] = {"count": int(len(self.setpoints.t)), "rate_hz": self.setpoints.rate_hz,
                                "duration_s": self.setpoints.duration,
                                "yaw": self.settings.yaw.summary(self.vehicle)}
        summary: dict[str, Any] = jsonable(out)
        return summary


VehicleSpec = VehicleProfile | str | Mapping[str, Any] | os.PathLike[str] | None
"""A vehicle as :func:`plan` takes it: a profile, a built-in's name, a mapping of its fields or a YAML file."""


def plan(scene: Scene | str | os.PathLike[str], settings: PlanSettings | None = None, *,
         vehicle: VehicleSpec = None, **overrides: Any) -> PlanResult:
    """Plan a flight-ready reference trajectory through a scene.

    Parameters
    ----------
    scene : Scene or path
        A validated scene, or a scene file to load.
    settings : PlanSettings, optional
        Stage switches and settings; keyword ``overrides`` replace single fields (``plan(s, planner="sz")``).
    vehicle : VehicleProfile, name, mapping or YAML path, optional
        Default: the scene's ``vehicle``, else ``px4-default``.

    Returns
    -------
    PlanResult
        Never raises for a plan that merely fails: the status says why. Bad input raises
        :class:`apf.SceneError` or :class:`optplan.InputError`.
    """
    if not isinstance(scene, Scene | str | os.PathLike):
        raise InputError("plan()", "scene", type(scene).__name__, "expected an apf.Scene or a scene file path")
    if not isinstance(scene, Scene):
        scene = load_scene(os.fspath(scene))
    if not isinstance(settings, PlanSettings | None):
        raise InputError("plan()", "settings", type(settings).__name__, "expected PlanSettings or None")
    settings = settings or PlanSettings()
    if overrides:
        unknown = set(overrides) - set(PlanSettings.__dataclass_fields__)
        if unknown:
            raise InputError("plan()", sorted(unknown)[0], overrides[sorted(unknown)[0]],
                             f"unknown setting (allowed: {', '.join(PlanSettings.__dataclass_fields__)})")
        settings = PlanSettings(**{**settings.__dict__, **overrides})
    if scene.survey is not None and np.allclose(scene.start, scene.goal):
        raise InputError(scene.source, "goal", scene.goal.tolist(), "is the start: this scene is a survey that "
                         "returns home; fly it with optplan survey (optplan.survey), or give a goal")
    vehicle = scene_vehicle(scene, vehicle)
    with InterruptWatch() as watch:        # Ctrl-C stops the plan even inside a solver that swallows it
        return _run(scene, settings, vehicle, watch)


def scene_vehicle(scene: Scene, vehicle: VehicleSpec) -> VehicleProfile:
    """The vehicle to plan for: ``vehicle`` when given, else the scene's (a profile file beside the scene file),
    else ``px4-default``."""
    if vehicle is not None:
        return load_vehicle(Path(vehicle) if isinstance(vehicle, os.PathLike) else vehicle, source="vehicle")
    vehicle = scene.vehicle
    if isinstance(vehicle, str) and vehicle.endswith((".yaml", ".yml")) and scene.source != "<mapping>":
        vehicle = Path(scene.source).parent / vehicle     # a profile file beside the scene file
    return load_vehicle(vehicle, source=scene.source)


@dataclass
class PlanRun:
    """What the stages of one plan read and change; :meth:`finish` makes the result of what is there.

    :func:`plan` runs :data:`STAGES` on it; a survey (``optplan/photogrammetry/run.py``) fills in its own path and
    trajectory and runs the same :func:`stage_sample` and :func:`stage_fly` on them.
    """

    scene: Scene
    settings: PlanSettings
    vehicle: VehicleProfile
    safe_zone: SafeZone | None = None
    """Built by :func:`plan` for the planner and the smoother; the later stages do not need it."""
    watch: InterruptWatch = field(default_factory=InterruptWatch)
    """Ctrl-C noticed between stages (:func:`plan` enters it; one never entered never fires)."""
    t_total: float = field(default_factory=time.perf_counter)
    """When the plan started (``time.perf_counter``), s."""
    timings: dict[str, float] = field(default_factory=dict)
    planned: PlannerResult | None = None
    smoothed: SmootherResult | None = None
    snapped: MinsnapResult | None = None
    setpoints: Setpoints | None = None
    flight: FlightResult | None = None
    attempts: list[MinsnapAttempt] = field(default_factory=list)
    path: np.ndarray | None = None
    """The path the next stage takes (the planner's, then the smoothed one when smoothing succeeded)."""

    @property
    def current_path(self) -> np.ndarray:
        """The path the next stage takes (the planner's stage sets it)."""
        return _required(self.path, "a path")

    @property
    def trajectory(self) -> Trajectory:
        """Minimum snap's trajectory (its stage sets it)."""
        snapped = _required(self.snapped, "a minimum-snap result")
        return _required(snapped.trajectory, "a trajectory")

    def finish(self, status: PlanStatus, reason: str) -> PlanResult:
        total = time.perf_counter() - self.t_total
        stages = sum(v for k, v in self.timings.items() if k not in ("other", "total"))
        self.timings["other"] = max(0.0, total - stages)   # checks between stages
        self.timings["total"] = total
        return PlanResult(self.scene, status, reason, self.vehicle, _required(self.planned, "the planner's result"),
                          self.smoothed, self.snapped,
                          self.setpoints, self.timings, self.flight, self.settings, tuple(self.attempts))


Stage = Callable[[PlanRun], "PlanResult | None"]
"""One stage: reads and fills a :class:`PlanRun`; returns the plan's result when the plan ends there, else None."""


def run_stages(run: PlanRun, stages: Sequence[Stage]) -> PlanResult | None:
    """Run ``stages`` in order on ``run``; the result of the one that ends the plan, else None (go on)."""
    for stage in stages:
        result = stage(run)
        if result is not None:
            return result
    return None


def _run(scene: Scene, settings: PlanSettings, vehicle: VehicleProfile, watch: InterruptWatch) -> PlanResult:
    """The stages of :func:`plan` in order (:data:`STAGES`)."""
    t_total = time.perf_counter()      # the planner's time includes the safe zone, shared with the smoother
    run = PlanRun(scene, settings, vehicle, SafeZone.from_scene(scene), watch, t_total)
    return run_stages(run, STAGES) or run.finish(PlanStatus.OK, "ok")


def _plan_path(run: PlanRun) -> PlanResult | None:
    s = run.settings
    log.info("planning %s with planner %s", run.scene.name, s.planner_name)
    run.planned = plan_path(run.scene, s.planner_name, s.planner, safe_zone=run.safe_zone, shorten=s.shorten)
    run.watch.check()
    run.timings["planner"] = time.perf_counter() - run.t_total   # wall: safe zone, planner, its exact judge
    if not run.planned.success:
        return run.finish(PlanStatus.NO_PATH, run.planned.status.value)
    run.path = run.planned.path
    return None


def _smooth(run: PlanRun) -> None:
    if run.settings.smoother is None:
        return
    log.info("smoothing %d points", len(run.current_path))
    t0 = time.perf_counter()
    run.smoothed = smooth_path(run.scene, run.current_path, run.settings.smoother, safe_zone=run.safe_zone)
    run.watch.check()
    run.timings["smoother"] = time.perf_counter() - t0   # wall: program build, solves and exact checks
    if run.smoothed.success:
        run.path = run.smoothed.path
    else:
        log.warning("smoother: %s", run.smoothed.message)


def _judge_path(run: PlanRun) -> PlanResult | None:
    broken = scene_violation(run.current_path, run.scene)          # the judge of the setpoints, on the path
    if broken is not None:
        return run.finish(PlanStatus.UNSAFE, f"the path handed to minimum snap breaks the clearance or the bounds: "
                          f"{broken[1]}")
    if run.settings.minsnap is None:
        return run.finish(PlanStatus.PATH_ONLY, "ok")
    return None


def _snap(run: PlanRun) -> PlanResult | None:
    log.info("minimum snap through %d points", len(run.current_path))
    t0 = time.perf_counter()     # wall time: the stage's build + solve and its own dense feasibility checks
    snapped = None
    for what, candidate_path, minsnap_settings in _minsnap_candidates(run):
        run.snapped = snapped = minimum_snap(run.scene, candidate_path, run.vehicle, minsnap_settings)
        run.watch.check()
        run.attempts.append(MinsnapAttempt(what, snapped.status.value, snapped.reasons))
        if _flyable(snapped):
            break
        log.warning("minimum snap on the %s: %s; trying the next way", what, snapped.status.value)
    run.timings["minsnap"] = time.perf_counter() - t0
    snapped = _required(snapped, "a minimum-snap result")     # the first candidate is always tried
    if not _flyable(snapped):
        return run.finish(PlanStatus.NO_TRAJECTORY, snapped.status.value + " (every attempt failed: "
                          + "; ".join(f"{a.what}: {_why(a)}" for a in run.attempts) + ")")
    return None


def stage_sample(run: PlanRun) -> PlanResult | None:
    """The setpoints of ``run.snapped``'s trajectory at the settings' rate and yaw, checked as export, stream and
    fly check them (:func:`optplan.setpoints.check_flyable`); a broken limit or clearance ends the plan."""
    t0 = time.perf_counter()
    candidate = sample_setpoints(run.trajectory, run.settings.rate_hz, run.settings.yaw, run.vehicle)
    try:
        check_flyable(candidate, run.scene, run.vehicle)      # the same check export, stream and fly make
    except SetpointLimitError as e:  # a limit broken at the setpoint samples: not flight-ready
        return run.finish(PlanStatus.NO_TRAJECTORY, f"setpoints break a vehicle limit: {e}")
    except UnsafeSetpointsError as e:
        return run.finish(PlanStatus.UNSAFE, str(e))
    finally:
        run.timings["setpoints"] = time.perf_counter() - t0
    run.setpoints = candidate
    return None


def stage_fly(run: PlanRun) -> PlanResult | None:
    """With ``settings.flight``, the setpoints flown in RotorPy; a failed flight ends the plan and takes its
    setpoints away (nothing is left that could be flown by mistake)."""
    if run.settings.flight is None:
        return None
    from optplan.fly import fly

    log.info("flying the setpoints in RotorPy")
    run.flight = fly(run.trajectory, run.scene, run.vehicle, run.settings.flight, setpoints=run.setpoints)
    run.timings["flight"] = run.flight.build_time_s + run.flight.solve_time_s
    if not run.flight.success:      # not flight-ready after all: no setpoints
        run.setpoints = None
        return run.finish(PlanStatus.FLIGHT_FAILED, run.flight.reason)
    return None


STAGES: tuple[Stage, ...] = (_plan_path, _smooth, _judge_path, _snap, stage_sample, stage_fly)
"""The stages of :func:`plan`, in order."""


def _flyable(snapped: MinsnapResult) -> bool:
    return bool(snapped.success and snapped.trajectory is not None and snapped.feasibility is not None
                and snapped.feasibility.feasible)


def _why(attempt: MinsnapAttempt) -> str:
    """The attempt's status with its last few reasons."""
    reasons = [r for r in attempt.reasons if r != "feasible"][-2:]
    return attempt.status + (f" ({'; '.join(reasons)})" if reasons else "")


def _required(value: T | None, what: str) -> T:
    """``value``, set by an earlier stage; a :class:`RuntimeError` when a stage runs before the one that sets it."""
    if value is None:
        raise RuntimeError(f"{what} is not there yet: the stages run in order (optplan.pipeline.STAGES)")
    return value


def _minsnap_candidates(run: PlanRun) -> Iterator[tuple[str, np.ndarray, MinsnapSettings]]:
    """What :func:`plan` hands minimum snap, in order, until one gives a flyable trajectory.

    What a person would try when the QP fails on a path that keeps the clearance: the path itself; the same path
    with more waypoints (a tenth of the waypoint tolerance); the planner's unsmoothed path; another planner's path
    (the search, complete and certified by exact geometry); the first path with the stop-and-go trapezoid
    allocation. Yields ``(what, path, MinsnapSettings)``; the later ones are built only when reached.
    """
    scene, planned, smoothed, path = run.scene, _required(run.planned, "a path"), run.smoothed, run.current_path
    base = _required(run.settings.minsnap, "minimum snap's settings")     # the judge's stage ends a plan without
    first = "smoothed path" if smoothed is not None and smoothed.success else "planner's path"
    yield first, path, base
    yield (f"{first}, more waypoints", path,
           replace(base, waypoint_tolerance_m=base.waypoint_tolerance_m / 10))
    if first == "smoothed path":
        yield "planner's path", planned.path, base
    if planned.method != "search":
        other = plan_path(scene, "search", safe_zone=run.safe_zone,      # the plan's own safe zone, not a new one
                          shorten=run.settings.shorten)
        if other.success:
            yield "search planner's path", other.path, base
    if base.allocation != "trapezoid":
        yield f"{first}, stop-and-go allocation", path, replace(base, allocation="trapezoid")
