"""optplan: reference trajectories for PX4 quadrotors from the sigmoid-field planners of the source paper.

>>> from optplan import plan
>>> result = plan("scenes/paper-3d-blocked.yaml")
>>> result.success, result.summary()["trajectory"]["duration_s"]

The pipeline's names are imported on first use (PEP 562): ``import optplan`` loads none of the numerical
backends (CasADi, cvxpy, SciPy), which the stages import when they run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from optplan._lazy import lazy_names
from optplan.errors import InputError, OptplanError, SolverError

if TYPE_CHECKING:
    from optplan.outputs import write_outputs
    from optplan.photogrammetry import SurveyResult, SurveyStatus, survey, write_survey
    from optplan.pipeline import PlanResult, PlanSettings, PlanStatus, plan

__version__ = "0.1.0"

__all__ = ["InputError", "OptplanError", "PlanResult", "PlanSettings", "PlanStatus", "SolverError", "SurveyResult",
           "SurveyStatus", "__version__", "plan", "survey", "write_outputs", "write_survey"]

__getattr__, __dir__ = lazy_names(
    __name__, {"pipeline": ("PlanResult", "PlanSettings", "PlanStatus", "plan"), "outputs": ("write_outputs",),
               "photogrammetry": ("SurveyResult", "SurveyStatus", "survey", "write_survey")}, globals())
