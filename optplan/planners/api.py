"""``plan_path``: one entry point for the planners, and ``auto``, which never stays stuck."""

from __future__ import annotations

import logging
import time

import apf
from optplan.errors import InputError
from optplan.planners.mip import plan_mip
from optplan.planners.result import PlannerResult
from optplan.planners.search import plan_search
from optplan.planners.settings import AutoSettings, MIPSettings, SearchSettings, SZSettings
from optplan.planners.sz import plan_sz

__all__ = ["plan_path", "PLANNERS"]

log = logging.getLogger(__name__)

PLANNERS = ("sz", "mip", "search", "auto")
"""Names accepted by :func:`plan_path`."""

_METHODS = {"sz": (plan_sz, SZSettings), "mip": (plan_mip, MIPSettings), "search": (plan_search, SearchSettings)}


def plan_path(scene: apf.Scene, planner: str = "auto", settings=None,
              safe_zone: apf.SafeZone | None = None) -> PlannerResult:
    """Plan a polyline from ``scene.start`` to ``scene.goal`` that keeps ``scene.clearance`` on every segment.

    Parameters
    ----------
    scene : apf.Scene
        The validated scene.
    planner : str
        One of :data:`PLANNERS`: ``"sz"`` (safe zone), ``"mip"`` (moving independent points), ``"search"`` (grid
        search over the safe zone) or ``"auto"`` (safe zone, then moving points, then the search; the first
        success wins).
    settings : SZSettings, MIPSettings, SearchSettings or AutoSettings, optional
        Settings of the chosen planner (defaults when ``None``).
    safe_zone : apf.SafeZone, optional
        A safe zone built before (``apf.SafeZone.from_scene(scene)``); built here when ``None`` (its time is the
        result's ``build_time_s``).

    Returns
    -------
    PlannerResult
        Success only when the path joins start and goal exactly, stays in the bounds and every segment keeps the
        clearance by exact geometry (no tolerance).

    Raises
    ------
    InputError
        For an unknown planner name, settings of the wrong type, or a safe zone for a smaller clearance.
    """
    if planner not in PLANNERS:
        raise InputError("plan_path", "planner", planner, f"unknown planner: choose one of {', '.join(PLANNERS)}")
    expected = AutoSettings if planner == "auto" else _METHODS[planner][1]
    if settings is None:
        settings = expected()
    if not isinstance(settings, expected):
        raise InputError("plan_path", "settings", type(settings).__name__,
                         f"planner {planner!r} takes {expected.__name__}")
    if planner == "auto":
        unknown = [m for m in settings.order if m not in _METHODS]
        if unknown or not settings.order:
            raise InputError("AutoSettings", "order", settings.order,
                             f"methods must be among {', '.join(_METHODS)} (unknown: {unknown})")
    t0 = time.perf_counter()
    if safe_zone is None:
        safe_zone = apf.SafeZone.from_scene(scene)
    elif safe_zone.clearance < scene.clearance:
        raise InputError("plan_path", "safe_zone.clearance", safe_zone.clearance,
                         f"the safe zone guarantees less than the scene's clearance {scene.clearance} m")
    build = time.perf_counter() - t0
    if planner != "auto":
        return _METHODS[planner][0](scene, safe_zone, settings, planner=planner, build_time_s=build)
    return _auto(scene, safe_zone, settings, build)


def _auto(scene: apf.Scene, safe_zone: apf.SafeZone, settings: AutoSettings, build: float) -> PlannerResult:
    attempts, results = [], []
    for name in settings.order:
        res = _METHODS[name][0](scene, safe_zone, getattr(settings, name), planner="auto", build_time_s=0.0)
        results.append(res)
        attempts.append({"method": name, "status": res.status.value, "solve_time_s": res.solve_time_s,
                         "iterations": res.iterations, "min_clearance_m": res.min_clearance_m,
                         "detail": res.extras.get("detail", "")})
        log.info("auto on %s: %s -> %s", scene.name, name, res.status.value)
        if res.success:
            break
    final = next((r for r in results if r.success), results[-1])
    extras = dict(final.extras)
    extras["attempts"] = attempts
    return PlannerResult(path=final.path, status=final.status, planner="auto", method=final.method,
                         iterations=sum(r.iterations for r in results),
                         field_evaluations=sum(r.field_evaluations for r in results),
                         build_time_s=build + sum(r.build_time_s for r in results),
                         solve_time_s=sum(r.solve_time_s for r in results),
                         min_clearance_m=final.min_clearance_m, extras=extras)
