"""``plan_path``: one entry point for the planners, ``auto``, which never stays stuck, and the shortening of every
path found (``optplan/planners/shorten.py``)."""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Any

import numpy as np

import apf
from optplan.errors import InputError
from optplan.planners._core import Effort, Evaluator, finish
from optplan.planners.registry import AUTO, METHODS, canonical_planner, planner_names
from optplan.planners.result import PlannerResult
from optplan.planners.settings import AutoSettings, ShortenSettings, settings_class
from optplan.planners.shorten import shorten as shorten_path

__all__ = ["plan_path"]

log = logging.getLogger(__name__)

DEFAULT_SHORTEN = ShortenSettings()
"""The shortening :func:`plan_path` applies unless told otherwise."""

CONTENDERS = 1.05
"""In ``auto``, the successes whose path after the shortening's greedy part is at most this many times the shortest
are shortened in full, and the shortest of those wins (the levels take up to 4.2 % more off a greedy path, on
``scenes/paper-3d.yaml``; a path 5 % longer after the greedy part is not worth their time)."""


def plan_path(scene: apf.Scene, planner: str = AUTO, settings: Any = None,
              safe_zone: apf.SafeZone | None = None,
              shorten: ShortenSettings | None = DEFAULT_SHORTEN) -> PlannerResult:
    """Plan a polyline from ``scene.start`` to ``scene.goal`` that keeps ``scene.clearance`` on every segment.

    Parameters
    ----------
    scene : apf.Scene
        The validated scene.
    planner : str
        A method of :data:`~optplan.planners.registry.METHODS` (any case): ``"sz"`` (safe zone), ``"mip"`` (moving
        independent points), ``"search"`` (lazy roadmap, ``optplan/planners/search.py``), or ``"auto"`` (the
        methods of :attr:`AutoSettings.order` until one succeeds, the search as well after a gradient planner's
        success, the shortest path kept).
    settings : the planner's settings class (SZSettings, MIPSettings, SearchSettings, AutoSettings ...), optional
        Settings of the chosen planner (defaults when ``None``).
    safe_zone : apf.SafeZone, optional
        A safe zone built before (``apf.SafeZone.from_scene(scene)``); built here when ``None`` (its time is the
        result's ``build_time_s``).
    shorten : ShortenSettings or None
        How a path found is shortened in the exact free space (``optplan/planners/shorten.py``; its time counts in
        ``solve_time_s``, the length before it is ``extras["unshortened_length_m"]``); ``None`` returns the
        planner's own path, as the paper's methods make it.

    Returns
    -------
    PlannerResult
        Success only when the path joins start and goal exactly, stays in the bounds and every segment keeps the
        clearance by exact geometry (no tolerance). A start or goal lower than the flight band (``floor +
        ground_clearance``) is joined by a vertical climb to ``scene.takeoff_point`` (a descent from
        ``scene.landing_point``); the planners plan in between.

    Raises
    ------
    InputError
        For an unknown planner name, settings of the wrong type, or a safe zone for a smaller clearance.
    """
    planner = canonical_planner(planner)
    if planner not in planner_names():
        raise InputError("plan_path", "planner", planner,
                         f"unknown planner: choose one of {', '.join(planner_names())}")
    expected = settings_class(planner)
    if settings is None:
        settings = expected()
    if not isinstance(settings, expected):
        raise InputError("plan_path", "settings", type(settings).__name__,
                         f"planner {planner!r} takes {expected.__name__}")
    t0 = time.perf_counter()
    if safe_zone is None:
        safe_zone = apf.SafeZone.from_scene(scene)
    elif safe_zone.clearance < scene.clearance:
        raise InputError("plan_path", "safe_zone.clearance", safe_zone.clearance,
                         f"the safe zone guarantees less than the scene's clearance {scene.clearance} m")
    build = time.perf_counter() - t0
    band = _between_takeoff_and_landing(scene)
    if isinstance(settings, AutoSettings):      # planner == "auto": its settings were checked above
        result = _auto(band, safe_zone, settings, build, shorten)
    else:
        result = METHODS[planner](band, safe_zone, settings, planner=planner, build_time_s=build)
        result = _shortened(band, safe_zone, result, shorten)
    return result if band is scene else _with_climb_and_descent(scene, result)


def _between_takeoff_and_landing(scene: apf.Scene) -> apf.Scene:
    """The scene the planners plan in: from the take-off point to the landing point (the start and the goal raised
    to the flight band where they lie lower, ``apf.Scene.takeoff_point``); the scene itself otherwise."""
    if not (scene.low_start or scene.low_goal) or np.array_equal(scene.takeoff_point, scene.landing_point):
        return scene
    return dataclasses.replace(scene, start=scene.takeoff_point.copy(), goal=scene.landing_point.copy())


def _with_climb_and_descent(scene: apf.Scene, result: PlannerResult) -> PlannerResult:
    """The band's result as a result in ``scene``: the vertical climb from a low start before its path and the
    descent to a low goal after it, judged again in ``scene`` (where the judge allows them)."""
    path = result.path
    if result.success:
        path = np.vstack([scene.start, path, scene.goal])
    elif scene.low_start:
        path = np.vstack([scene.start, path])
    return _rejudged(scene, result, path)


def _rejudged(scene: apf.Scene, result: PlannerResult, path: np.ndarray, *, extra_s: float = 0.0,
              extras: dict[str, Any] | None = None) -> PlannerResult:
    """``result`` with a new path, judged by :func:`~optplan.planners._core.finish` in ``scene``."""
    effort = Effort(result.iterations, result.field_evaluations, result.build_time_s, result.solve_time_s + extra_s)
    return finish(scene, path, result.status, planner=result.planner, method=result.method, effort=effort,
                  extras=result.extras if extras is None else extras)


def _shortened(scene: apf.Scene, safe_zone: apf.SafeZone, result: PlannerResult,
               settings: ShortenSettings | None) -> PlannerResult:
    """A successful result with its path shortened and judged again (unchanged when ``settings`` is ``None``, the
    result failed or its path is one segment)."""
    if settings is None or not result.success or len(result.path) < 3:
        return result
    t0 = time.perf_counter()
    path = shorten_path(Evaluator(safe_zone, scene), result.path, settings)
    extras = dict(result.extras)
    extras.setdefault("unshortened_length_m", round(float(apf.geometry.path_length(result.path)), 4))
    short = _rejudged(scene, result, path, extra_s=time.perf_counter() - t0, extras=extras)
    if not short.success:       # never: every step of the shortening is certified; kept as the judge's word
        log.warning("shortening broke the judge on %s (%s); keeping the planner's path", scene.name,
                    short.detail)
        return result
    return short


def _auto(scene: apf.Scene, safe_zone: apf.SafeZone, settings: AutoSettings, build: float,
          shorten: ShortenSettings | None) -> PlannerResult:
    """The methods of ``settings.order`` in turn until one succeeds; with ``settings.compare_search`` a success of
    another method longer than ``settings.near_straight`` times the straight line is followed by the search as
    well. Of the successes the shortest path wins: each is shortened by the shortening's greedy part (its drops and
    shortcuts, ``ShortenSettings.levels`` = 0: the route round the obstacles), those within :data:`CONTENDERS` of
    the shortest then in full; without one, the search's result (why the goal was not reached at its resolution),
    else the last."""
    attempts, results = [], []
    greedy = None if shorten is None else dataclasses.replace(shorten, levels=0)

    def attempt(name: str, detail: str = "") -> PlannerResult:
        res = _shortened(scene, safe_zone, METHODS[name](scene, safe_zone, settings.method(name), planner=AUTO,
                                                         build_time_s=0.0), greedy)
        results.append(res)
        attempts.append({"method": name, "status": res.status.value, "solve_time_s": res.solve_time_s,
                         "iterations": res.iterations, "min_clearance_m": res.min_clearance_m,
                         "length_m": round(float(apf.geometry.path_length(res.path)), 4) if res.success else None,
                         "detail": detail or res.detail})
        log.info("auto on %s: %s -> %s", scene.name, name, res.status.value)
        return res

    for name in settings.order:
        if attempt(name).success:
            break
    last = results[-1]
    if (settings.compare_search and last.success and last.method != "search" and "search" in settings.order
            and apf.geometry.path_length(last.path) > settings.near_straight * float(np.linalg.norm(
                scene.goal - scene.start))):
        attempt("search", f"compared with {last.method}")
    wins = [r for r in results if r.success]
    searched = [r for r in results if r.method == "search"]      # without a success, the search says most
    final = (searched or results)[-1]
    extra_s = 0.0
    if wins:
        least = min(apf.geometry.path_length(r.path) for r in wins)
        contenders = [r for r in wins if apf.geometry.path_length(r.path) <= CONTENDERS * least]
        full = [_shortened(scene, safe_zone, r, shorten if shorten and shorten.levels else None) for r in contenders]
        final = min(full, key=lambda r: apf.geometry.path_length(r.path))
        extra_s = sum(f.solve_time_s - r.solve_time_s for f, r in zip(full, contenders, strict=True))
    extras = dict(final.extras)
    extras["attempts"] = attempts
    return PlannerResult(path=final.path, status=final.status, planner=AUTO, method=final.method,
                         iterations=sum(r.iterations for r in results),
                         field_evaluations=sum(r.field_evaluations for r in results),
                         build_time_s=build + sum(r.build_time_s for r in results),
                         solve_time_s=sum(r.solve_time_s for r in results) + extra_s,
                         min_clearance_m=final.min_clearance_m, extras=extras)
