"""The paper's two gradient-descent planners (safe zone, moving independent points) and a grid-search fallback,
behind one entry point.

>>> from optplan.planners import plan_path

The names are imported from their submodules on first use (PEP 562): the settings need no CasADi or SciPy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from optplan.planners.api import PLANNERS, plan_path
    from optplan.planners.result import PlannerResult, PlannerStatus
    from optplan.planners.settings import AutoSettings, MIPSettings, SearchSettings, SZSettings

__all__ = ["PLANNERS", "AutoSettings", "MIPSettings", "PlannerResult", "PlannerStatus", "SZSettings",
           "SearchSettings", "plan_path"]

_SUBMODULES = {
    "api": ("PLANNERS", "plan_path"),
    "result": ("PlannerResult", "PlannerStatus"),
    "settings": ("AutoSettings", "MIPSettings", "SearchSettings", "SZSettings"),
}
_LAZY = {name: f"{__name__}.{module}" for module, names in _SUBMODULES.items() for name in names}


def __getattr__(name: str) -> object:
    """Import a public name from its submodule on first access (and keep it)."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
