"""The planning methods, one module each behind one protocol, in one registry (:data:`METHODS`).

A method is a :class:`Planner`: its settings class (a frozen dataclass, validated at construction) and the function
that plans with them. ``auto`` is not a method: it is :func:`optplan.planners.plan_path`'s driver over them.

Adding a planner
----------------
1. Write a module with a function ``plan(scene, safe_zone, settings, *, planner, build_time_s) -> PlannerResult``
   (its result made by :func:`optplan.planners.finish`, which judges the path by exact geometry) and
   ``PLANNER = Planner(YourSettings, plan)``.
2. Add one line to :data:`METHODS` (or, from outside the package, ``METHODS.register("name", "module:PLANNER")``).

The command line's ``--planner`` choices, ``auto``'s ``order``, :class:`optplan.PlanSettings` and the comparison
suites read the names from here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from apf.plugins import Registry

if TYPE_CHECKING:
    import apf
    from optplan.planners.result import PlannerResult

__all__ = ["AUTO", "METHODS", "Planner", "canonical_planner", "planner_names"]

AUTO = "auto"
"""The name of :func:`optplan.planners.plan_path`'s driver over :data:`METHODS`."""


@dataclass(frozen=True)
class Planner:
    """A planning method (the protocol of :data:`METHODS`)."""

    settings: type
    """Its settings class (constructible without arguments: the defaults)."""
    plan: Callable[..., PlannerResult]
    """``plan(scene, safe_zone, settings, *, planner, build_time_s)``: a polyline from ``scene.start`` to
    ``scene.goal`` as a :class:`~optplan.planners.result.PlannerResult` (``planner`` is the name asked for, recorded
    in the result; ``build_time_s`` the safe zone's build time)."""

    def __call__(self, scene: apf.Scene, safe_zone: apf.SafeZone, settings: Any, *, planner: str,
                 build_time_s: float) -> PlannerResult:
        return self.plan(scene, safe_zone, settings, planner=planner, build_time_s=build_time_s)


METHODS: Registry[Planner] = Registry("planner", {
    "sz": "optplan.planners.sz:PLANNER",
    "mip": "optplan.planners.mip:PLANNER",
    "search": "optplan.planners.search:PLANNER",
})
"""The planning methods by name (each module imported on first use)."""


def planner_names() -> tuple[str, ...]:
    """Every name :func:`optplan.planners.plan_path` takes: the methods, then ``auto``."""
    return (*METHODS.names, AUTO)


def canonical_planner(name: object) -> Any:
    """The planner name ``name`` spells in any case (``"SZ"`` -> ``"sz"``, ``"Auto"`` -> ``"auto"``), else ``name``
    as it is, for the caller to refuse (it is then not in :func:`planner_names`)."""
    return AUTO if isinstance(name, str) and name.casefold() == AUTO else METHODS.canonical(name)
