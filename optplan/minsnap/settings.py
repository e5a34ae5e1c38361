"""Settings of the minimum-snap stage (``optplan/minsnap/solve.py``), validated at construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from optplan.errors import InputError
from optplan.minsnap.backends import ACTIVE_SET, available_qp_solvers, is_registered
from optplan.minsnap.basis import check_structure

__all__ = ["ALLOCATIONS", "MinsnapSettings"]

ALLOCATIONS = ("retimed", "trapezoid")
"""Names of the time allocations of :class:`MinsnapSettings`."""



@dataclass(frozen=True)
class MinsnapSettings:
    """Settings of the minimum-snap stage."""

    degree: int = 7
    """Polynomial degree per segment and axis."""
    continuity: int = 4
    """Highest derivative continuous at interior waypoints (4: snap)."""
    boundary_order: int = 3
    """Highest derivative held at zero at start and goal (3: at rest, no acceleration or jerk)."""
    qp_solver: str = ACTIVE_SET
    """QP solver (see :func:`~optplan.minsnap.backends.available_qp_solvers`): ``"ACTIVE-SET"`` (banded KKT, the
    default), ``"OSQP"`` (the osqp package directly, warm-started), ``"PIQP"`` (sparse interior point, directly) or
    a cvxpy solver name such as ``"CLARABEL"``; when it stops short, CLARABEL and then the active set are tried."""
    constrained: bool = True
    """Solve the QP with corridor and limits; False: the equality-only direct KKT solve, then time scaling."""
    samples_per_segment: int = 6
    """Sampled times per segment at which the QP's inequalities are imposed."""
    polygon_sides: int = 8
    """Sides of the inner polygon approximating the horizontal speed and acceleration discs."""
    limit_jerk: bool = True
    """Bound jerk in the QP (per-axis box inside the jerk ball)."""
    waypoint_tolerance_m: float = 0.25
    """Ramer-Douglas-Peucker tolerance, m (chords must also keep the clearance, by exact geometry)."""
    bounds_margin_m: float = 0.05
    """The QP keeps the sampled positions this far inside the flight bounds (or as far as the nearest waypoint
    allows), m: room between samples."""
    corridor_planes: int = 6
    """Nearest boxes per segment that get a corridor half-space."""
    corridor_reach_m: float = 3.0
    """Boxes farther than clearance + this from a segment get no half-space, m."""
    allocation: str = "retimed"
    """Time allocation: ``"retimed"`` (a speed profile along the path, then retiming to the limits:
    :mod:`optplan.minsnap.allocation`) or ``"trapezoid"`` (the earlier allocation: a rest-to-rest trapezoid per
    segment at ``speed_fraction`` and ``accel_fraction``)."""
    limit_usage: float = 0.95
    """Fraction of every limit that the retimed allocation aims each segment's peaks at, and that a feasible
    trajectory is compressed to (dimensionless, 0..1]: the trade-off between flight time (1) and margin."""
    retime_iterations: int = 10
    """Iterations of the local retiming (equality-only solves)."""
    max_chord_m: float | None = None
    """Chords between waypoints longer than this get path points as extra waypoints, m; None: the vehicle's
    distance to reach full horizontal speed, ``v_xy^2 / (2 a_xy)``, at least 4 m."""
    speed_fraction: float = 0.6
    """Fraction of the direction's speed limit used by the trapezoid allocation (dimensionless, 0..1]."""
    accel_fraction: float = 0.5
    """Fraction of the direction's acceleration limit used by the trapezoid allocation (dimensionless, 0..1]."""
    min_segment_s: float = 0.1
    """Shortest segment duration, s."""
    infeasible_time_scale: float = 1.5
    """Factor on all durations when the QP is (primal) infeasible (dimensionless, > 1); a solver that stops short
    (iteration or time limit, cycling) is followed by another solver instead, not by a slow-down."""
    time_margin: float = 1.02
    """Extra factor on an exact time scaling that removes a dynamics violation (dimensionless, >= 1)."""
    max_iterations: int = 8
    """Iterations of the feasibility loop (QP solve, dense check, fix)."""
    check_dt_s: float = 0.01
    """Sample spacing of the dense feasibility check, s."""
    solver_options: tuple = ()
    """Extra keyword arguments for the solver as ``(name, value)`` pairs (direct OSQP: merged over
    ``DEFAULTS`` of ``optplan/minsnap/backends/osqp_direct.py``; PIQP: its settings; ACTIVE-SET: ``tol``,
    ``max_iter``; a cvxpy solver: ``Problem.solve``'s keywords)."""

    def __post_init__(self) -> None:
        check_structure(self.degree, self.continuity, self.boundary_order)
        for check in (_check_solver, _check_choices, _check_integers, _check_numbers):
            check(self)


def _fail(key: str, value, expected: str) -> None:
    raise InputError("MinsnapSettings", key, value, expected)


def _check_solver(s: MinsnapSettings) -> None:
    if not isinstance(s.qp_solver, str):
        _fail("qp_solver", s.qp_solver, "expected a solver name")
    if not is_registered(s.qp_solver) and s.qp_solver not in available_qp_solvers():
        _fail("qp_solver", s.qp_solver, f"not an installed QP solver (available: {', '.join(available_qp_solvers())})")
    if not isinstance(s.solver_options, tuple) or not all(isinstance(o, tuple) and len(o) == 2
                                                          for o in s.solver_options):
        _fail("solver_options", s.solver_options, "expected a tuple of (name, value) pairs")


def _check_choices(s: MinsnapSettings) -> None:
    if s.allocation not in ALLOCATIONS:
        _fail("allocation", s.allocation, f"expected one of {', '.join(ALLOCATIONS)}")
    for key in ("constrained", "limit_jerk"):
        if not isinstance(getattr(s, key), bool):
            _fail(key, getattr(s, key), "expected True or False")


def _check_integers(s: MinsnapSettings) -> None:
    for key, lo in (("samples_per_segment", 1), ("polygon_sides", 4), ("corridor_planes", 0), ("max_iterations", 1),
                    ("retime_iterations", 0)):
        v = getattr(s, key)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            _fail(key, v, f"expected an integer >= {lo}")


def _number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


def _check_numbers(s: MinsnapSettings) -> None:
    if not (_number(s.limit_usage) and 0 < s.limit_usage <= 1):
        _fail("limit_usage", s.limit_usage, "expected a number in (0, 1]")
    if s.max_chord_m is not None and not (_number(s.max_chord_m) and s.max_chord_m > 0):
        _fail("max_chord_m", s.max_chord_m, "expected a length > 0 m, or None")
    if not (_number(s.bounds_margin_m) and s.bounds_margin_m >= 0):
        _fail("bounds_margin_m", s.bounds_margin_m, "expected a finite number >= 0")
    for key in ("waypoint_tolerance_m", "corridor_reach_m", "speed_fraction", "accel_fraction", "min_segment_s",
                "check_dt_s"):
        if not (_number(getattr(s, key)) and getattr(s, key) > 0):
            _fail(key, getattr(s, key), "expected a finite number > 0")
    if not (_number(s.infeasible_time_scale) and s.infeasible_time_scale > 1):
        _fail("infeasible_time_scale", s.infeasible_time_scale, "expected > 1")
    if not (_number(s.time_margin) and s.time_margin >= 1):
        _fail("time_margin", s.time_margin, "expected >= 1")
