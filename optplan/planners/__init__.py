"""The paper's two gradient-descent planners (safe zone, moving independent points) and a lazy-roadmap fallback,
behind one entry point that shortens every path found in the exact free space.

>>> from optplan.planners import plan_path

The names are imported from their submodules on first use (PEP 562): the settings need no CasADi or SciPy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from optplan._lazy import lazy_names

if TYPE_CHECKING:
    from optplan.planners.api import PLANNERS, plan_path
    from optplan.planners.result import PlannerResult, PlannerStatus
    from optplan.planners.settings import (
        PLANNER_SETTINGS,
        AutoSettings,
        MIPSettings,
        SearchSettings,
        ShortenSettings,
        SZSettings,
    )

__all__ = ["PLANNERS", "PLANNER_SETTINGS", "AutoSettings", "MIPSettings", "PlannerResult", "PlannerStatus",
           "SZSettings", "SearchSettings", "ShortenSettings", "plan_path"]

_SUBMODULES = {
    "api": ("PLANNERS", "plan_path"),
    "result": ("PlannerResult", "PlannerStatus"),
    "settings": ("AutoSettings", "MIPSettings", "PLANNER_SETTINGS", "SearchSettings", "ShortenSettings",
                 "SZSettings"),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())
