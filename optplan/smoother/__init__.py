"""The smoothing stage: a nonlinear program in CasADi that makes a planner's path smooth and short while the
apf field keeps it in the safe zone, with the apf's exact derivatives.

>>> from optplan.smoother import smooth_path, SmootherSettings

The names are imported from their submodules on first use (PEP 562): the settings need no CasADi.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.plugins import lazy_names

if TYPE_CHECKING:
    from optplan.smoother.measures import bending_energy, path_length, resample
    from optplan.smoother.result import SmootherResult, SmootherStatus
    from optplan.smoother.settings import SmootherSettings
    from optplan.smoother.smoother import CACHE_SIZE, Smoother, clear_cache, smooth_path
    from optplan.smoother.solvers import available_solvers

__all__ = ["CACHE_SIZE", "Smoother", "SmootherResult", "SmootherSettings", "SmootherStatus", "available_solvers",
           "bending_energy", "clear_cache", "path_length", "resample", "smooth_path"]

_SUBMODULES = {
    "measures": ("bending_energy", "path_length", "resample"),
    "result": ("SmootherResult", "SmootherStatus"),
    "settings": ("SmootherSettings",),
    "smoother": ("CACHE_SIZE", "Smoother", "clear_cache", "smooth_path"),
    "solvers": ("available_solvers",),
}
__getattr__, __dir__ = lazy_names(__name__, _SUBMODULES, globals())
