"""The paper's two gradient-descent planners (safe zone, moving independent points) and a lazy-roadmap fallback,
behind one entry point that shortens every path found in the exact free space.

>>> from optplan.planners import plan_path

The names are imported from their submodules on first use (PEP 562): the settings need no CasADi or SciPy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.plugins import lazy_names

if TYPE_CHECKING:
    from optplan.planners._core import Effort, finish
    from optplan.planners.api import plan_path
    from optplan.planners.registry import METHODS, Planner, planner_names
    from optplan.planners.result import PlannerResult, PlannerStatus
    from optplan.planners.settings import (
        AutoSettings,
        MIPSettings,
        SearchSettings,
        ShortenSettings,
        SZSettings,
        planner_of,
        settings_class,
    )

__all__ = ["METHODS", "AutoSettings", "Effort", "MIPSettings", "Planner", "PlannerResult", "PlannerStatus",
           "SZSettings", "SearchSettings", "ShortenSettings", "finish", "plan_path", "planner_names", "planner_of",
           "settings_class"]

_SUBMODULES = {
    "_core": ("Effort", "finish"),
    "api": ("plan_path",),
    "registry": ("METHODS", "Planner", "planner_names"),
    "result": ("PlannerResult", "PlannerStatus"),
    "settings": ("AutoSettings", "MIPSettings", "SearchSettings", "ShortenSettings", "SZSettings", "planner_of",
                 "settings_class"),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())
