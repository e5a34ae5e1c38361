"""Minimum-snap trajectories: a QP with corridor and PX4-style limits (a banded active-set method by default,
direct OSQP, or any cvxpy QP solver), a direct KKT solve for the equality-only problem, and a dense feasibility
check by exact geometry and differential flatness.

>>> from optplan.minsnap import minimum_snap, MinsnapSettings
"""

from optplan.minsnap.basis import solve_unconstrained
from optplan.minsnap.feasibility import FeasibilityReport, check_feasibility, flat_outputs
from optplan.minsnap.qp import available_qp_solvers
from optplan.minsnap.solve import MinsnapResult, MinsnapSettings, MinsnapStatus, minimum_snap

__all__ = ["FeasibilityReport", "MinsnapResult", "MinsnapSettings", "MinsnapStatus", "available_qp_solvers",
           "check_feasibility", "flat_outputs", "minimum_snap", "solve_unconstrained"]
