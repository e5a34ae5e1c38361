"""optplan: reference trajectories for PX4 quadrotors from the sigmoid-field planners of the source paper.

>>> from optplan import plan
>>> result = plan("scenes/paper-3d-blocked.yaml")
>>> result.success, result.summary()["trajectory"]["duration_s"]

The pipeline's names are imported on first use (PEP 562): ``import optplan`` loads none of the numerical
backends (CasADi, cvxpy, SciPy), which the stages import when they run.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from optplan.errors import InputError, OptplanError, SolverError

if TYPE_CHECKING:
    from optplan.pipeline import PlanResult, PlanSettings, PlanStatus, plan, write_outputs

__version__ = "0.1.0"

__all__ = ["InputError", "OptplanError", "PlanResult", "PlanSettings", "PlanStatus", "SolverError", "__version__",
           "plan", "write_outputs"]

_LAZY = {name: "optplan.pipeline" for name in ("PlanResult", "PlanSettings", "PlanStatus", "plan", "write_outputs")}


def __getattr__(name: str) -> object:
    """Import a public name from its submodule on first access (and keep it)."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
