"""optplan: reference trajectories for PX4 quadrotors from the sigmoid-field planners of the source paper.

>>> from optplan import plan
"""

from optplan.errors import InputError, OptplanError, SolverError

__version__ = "0.1.0"

__all__ = ["InputError", "OptplanError", "SolverError", "__version__"]
