"""optplan: reference trajectories for PX4 quadrotors from the sigmoid-field planners of the source paper.

>>> from optplan import plan
>>> result = plan("scenes/paper-3d-blocked.yaml")
>>> result.success, result.summary()["trajectory"]["duration_s"]
"""

from optplan.errors import InputError, OptplanError, SolverError
from optplan.pipeline import PlanResult, PlanSettings, PlanStatus, plan, write_outputs

__version__ = "0.1.0"

__all__ = ["InputError", "OptplanError", "PlanResult", "PlanSettings", "PlanStatus", "SolverError", "__version__",
           "plan", "write_outputs"]
