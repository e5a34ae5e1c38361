"""The paper's two gradient-descent planners (safe zone, moving independent points) and a grid-search fallback,
behind one entry point.

>>> from optplan.planners import plan_path
"""

from optplan.planners.api import PLANNERS, plan_path
from optplan.planners.result import PlannerResult, PlannerStatus
from optplan.planners.settings import AutoSettings, MIPSettings, SearchSettings, SZSettings

__all__ = ["PLANNERS", "AutoSettings", "MIPSettings", "PlannerResult", "PlannerStatus", "SZSettings",
           "SearchSettings", "plan_path"]
