"""optplan: reference trajectories for PX4 quadrotors from the sigmoid-field planners of the source paper.

>>> from optplan import plan
>>> result = plan("scenes/paper-3d-blocked.yaml")
>>> result.success, result.summary()["trajectory"]["duration_s"]

The pipeline's names are imported on first use (PEP 562): ``import optplan`` loads none of the numerical
backends (CasADi, cvxpy, SciPy), which the stages import when they run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.plugins import lazy_names
from optplan.errors import InputError, OptplanError, SolverError

if TYPE_CHECKING:
    from optplan.fly import FlightResult, FlightSettings, FlightStatus
    from optplan.minsnap import MinsnapResult, MinsnapSettings, MinsnapStatus
    from optplan.outputs import write_outputs
    from optplan.photogrammetry import SurveyResult, SurveySpec, SurveyStatus, survey, write_survey
    from optplan.pipeline import PlanResult, PlanSettings, PlanStatus, plan
    from optplan.planners import (
        AutoSettings,
        MIPSettings,
        PlannerResult,
        PlannerStatus,
        SearchSettings,
        ShortenSettings,
        SZSettings,
    )
    from optplan.setpoints import Setpoints, StreamSettings, YawSettings
    from optplan.smoother import SmootherResult, SmootherSettings, SmootherStatus
    from optplan.vehicle import VehicleProfile

__version__ = "0.1.0"

_NAMES = {
    "pipeline": ("PlanResult", "PlanSettings", "PlanStatus", "plan"),
    "outputs": ("write_outputs",),
    "photogrammetry": ("SurveyResult", "SurveySpec", "SurveyStatus", "survey", "write_survey"),
    "planners": ("AutoSettings", "MIPSettings", "PlannerResult", "PlannerStatus", "SZSettings", "SearchSettings",
                 "ShortenSettings"),
    "smoother": ("SmootherResult", "SmootherSettings", "SmootherStatus"),
    "minsnap": ("MinsnapResult", "MinsnapSettings", "MinsnapStatus"),
    "fly": ("FlightResult", "FlightSettings", "FlightStatus"),
    "setpoints": ("Setpoints", "StreamSettings", "YawSettings"),
    "vehicle": ("VehicleProfile",),
}
"""Each stage's settings, result and status, importable from ``optplan`` (``from optplan import MinsnapSettings``)."""

__all__ = [
    "AutoSettings", "FlightResult", "FlightSettings", "FlightStatus", "InputError", "MIPSettings", "MinsnapResult",
    "MinsnapSettings", "MinsnapStatus", "OptplanError", "PlanResult", "PlanSettings", "PlanStatus", "PlannerResult",
    "PlannerStatus", "SZSettings", "SearchSettings", "Setpoints", "ShortenSettings", "SmootherResult",
    "SmootherSettings", "SmootherStatus", "SolverError", "StreamSettings", "SurveyResult", "SurveySpec",
    "SurveyStatus", "VehicleProfile", "YawSettings", "__version__", "plan", "survey", "write_outputs", "write_survey",
]

__getattr__, __dir__ = lazy_names(__name__, _NAMES, globals())
