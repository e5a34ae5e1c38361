"""Settings of the minimum-snap stage (``optplan/minsnap/solve.py``), validated at construction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from apf.plugins import canonical
from optplan.errors import InputError
from optplan.minsnap.backends import ACTIVE_SET, REGISTRY, available_qp_solvers, is_registered
from optplan.minsnap.basis import check_structure

if TYPE_CHECKING:
    from optplan.minsnap.qp import SnapShape

__all__ = ["ALLOCATIONS", "MAX_SLOWDOWN", "MIN_LIMIT_USAGE", "MinsnapSettings"]

ALLOCATIONS = ("retimed", "trapezoid")
"""Names of the time allocations of :class:`MinsnapSettings`."""

MIN_LIMIT_USAGE = 0.1
"""Smallest ``limit_usage`` (and ``speed_fraction``, ``accel_fraction``): the flight time grows as ``1 / usage``
and with it every stage that samples the trajectory (the dense check every ``check_dt_s``, the setpoints, the
plots). Measured with ``plan(scene, PlanSettings(minsnap=MinsnapSettings(limit_usage=u)))``: paper-3d flies 4.4 s
at 0.95, 15.2 s at 0.1, 152 s at 0.01 (15,000 check samples); hills-3arcsec (a 1.8 km hop) 295 s at 0.95 (5.4 s to
plan, 218 MB peak), 2,531 s at 0.1 (8.7 s, 600 MB), 5,062 s at 0.05 (23 s, 1.0 GB); 1e-9 asked for 1.6 TiB. For a
slower flight than a tenth of the limits, give a vehicle profile with lower limits."""
MAX_SLOWDOWN = 100.0
"""Largest ``infeasible_time_scale ** max_iterations``: the most an infeasible QP's slow-downs may stretch the
flight (the default 1.5 ** 8 is 25.6)."""
_MAX_DEGREE = 13
"""Highest polynomial degree (the normalised-time basis loses precision beyond it)."""


@dataclass(frozen=True)
class MinsnapSettings:
    """Settings of the minimum-snap stage."""

    degree: int = 7
    """Polynomial degree per segment and axis (at most 13)."""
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
    """Sampled times per segment at which the QP's inequalities are imposed (1..50)."""
    polygon_sides: int = 8
    """Sides of the inner polygon approximating the horizontal speed and acceleration discs (4..64)."""
    limit_jerk: bool = True
    """Bound jerk in the QP (per-axis box inside the jerk ball)."""
    waypoint_tolerance_m: float = 0.25
    """Ramer-Douglas-Peucker tolerance, m (chords must also keep the clearance, by exact geometry), 0 < tol <= 100."""
    bounds_margin_m: float = 0.05
    """The QP keeps the sampled positions this far inside the flight bounds (or as far as the nearest waypoint
    allows), m: room between samples (0..10)."""
    corridor_planes: int = 6
    """Nearest boxes per segment that get a corridor half-space (0..32)."""
    corridor_reach_m: float = 3.0
    """Boxes farther than clearance + this from a segment get no half-space, m (0 < reach <= 100)."""
    allocation: str = "retimed"
    """Time allocation: ``"retimed"`` (a speed profile along the path, then retiming to the limits:
    :mod:`optplan.minsnap.allocation`) or ``"trapezoid"`` (the earlier allocation: a rest-to-rest trapezoid per
    segment at ``speed_fraction`` and ``accel_fraction``)."""
    limit_usage: float = 0.95
    """Fraction of every limit that the retimed allocation aims each segment's peaks at, and that a feasible
    trajectory is compressed to (dimensionless, :data:`MIN_LIMIT_USAGE` .. 1): the trade-off between flight time (1)
    and margin."""
    retime_iterations: int = 10
    """Iterations of the local retiming (equality-only solves), 0..100."""
    max_chord_m: float | None = None
    """Chords between waypoints longer than this get path points as extra waypoints, m (2 .. 10,000: every chord
    of a path's length L gives up to L / max_chord_m waypoints); None: the vehicle's distance to reach full
    horizontal speed, ``v_xy^2 / (2 a_xy)``, at least 4 m."""
    speed_fraction: float = 0.6
    """Fraction of the direction's speed limit used by the trapezoid allocation (dimensionless,
    :data:`MIN_LIMIT_USAGE` .. 100; above 1 the allocation is too fast and is scaled to the limits)."""
    accel_fraction: float = 0.5
    """Fraction of the direction's acceleration limit used by the trapezoid allocation (dimensionless,
    :data:`MIN_LIMIT_USAGE` .. 100, as ``speed_fraction``)."""
    min_segment_s: float = 0.1
    """Shortest segment duration, s (0 < duration <= 1)."""
    infeasible_time_scale: float = 1.5
    """Factor on all durations when the QP is (primal) infeasible (dimensionless, > 1, with
    ``infeasible_time_scale ** max_iterations`` at most :data:`MAX_SLOWDOWN`); a solver that stops short
    (iteration or time limit, cycling) is followed by another solver instead, not by a slow-down."""
    time_margin: float = 1.02
    """Extra factor on an exact time scaling that removes a dynamics violation (dimensionless, 1..1.5)."""
    max_iterations: int = 8
    """Iterations of the feasibility loop (QP solve, dense check, fix), 1..50."""
    check_dt_s: float = 0.01
    """Sample spacing of the dense feasibility check, s (0.001..0.05: coarser would miss a peak between samples,
    finer multiplies the work)."""
    free_knots: int = 1
    """Pieces each segment of a feasible trajectory is cut into, their joins free (not waypoints), for a faster
    trajectory through the same waypoints (``optplan/minsnap/solve.py``, ``_free_knots``); 1: none (1..8)."""
    knot_bisections: int = 5
    """QP solves of the free knots' search for the least time scale (1..20)."""
    solver_options: tuple[tuple[str, Any], ...] = ()
    """Extra keyword arguments for the solver as ``(name, value)`` pairs (direct OSQP: merged over
    ``DEFAULTS`` of ``optplan/minsnap/backends/osqp_direct.py``; PIQP: its settings; ACTIVE-SET: ``tol``,
    ``max_iter``; a cvxpy solver: ``Problem.solve``'s keywords)."""

    def __post_init__(self) -> None:
        if isinstance(self.degree, int) and not isinstance(self.degree, bool) and self.degree > _MAX_DEGREE:
            _fail("degree", self.degree, f"expected an integer of at most {_MAX_DEGREE}, e.g. 7 (the default)")
        check_structure(self.degree, self.continuity, self.boundary_order)
        for check in (_check_solver, _check_choices, _check_integers, _check_numbers):
            check(self)

    def shape(self) -> SnapShape:
        """The QP's shape (:class:`~optplan.minsnap.qp.SnapShape`): the fields of the same names."""
        from optplan.minsnap.qp import SnapShape  # here: the QP module loads SciPy, the settings need none

        return SnapShape(self.degree, self.continuity, self.boundary_order, self.samples_per_segment,
                         self.polygon_sides, self.limit_jerk)


def _fail(key: str, value: object, expected: str) -> None:
    raise InputError("MinsnapSettings", key, value, expected)


def _check_solver(s: MinsnapSettings) -> None:
    if not isinstance(s.qp_solver, str):
        _fail("qp_solver", s.qp_solver, "expected a solver name")
    object.__setattr__(s, "qp_solver", REGISTRY.canonical(s.qp_solver))
    if not is_registered(s.qp_solver):
        object.__setattr__(s, "qp_solver", canonical(s.qp_solver, available_qp_solvers()))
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
    for key, lo, hi in (("samples_per_segment", 1, 50), ("polygon_sides", 4, 64), ("corridor_planes", 0, 32),
                        ("max_iterations", 1, 50), ("retime_iterations", 0, 100), ("free_knots", 1, 8),
                        ("knot_bisections", 1, 20)):
        v = getattr(s, key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            _fail(key, v, f"expected an integer in {lo}..{hi}, e.g. {getattr(MinsnapSettings, key)} (the default)")


def _number(v: object) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


def _within(s: MinsnapSettings, key: str, lo: float, hi: float, strict: bool = False) -> None:
    """Refuse ``s.<key>`` unless it is a finite number in ``[lo, hi]`` (``(lo, hi]`` when ``strict``)."""
    v = getattr(s, key)
    if not (_number(v) and lo <= v <= hi and not (strict and v == lo)):
        _fail(key, v, f"expected a number {'>' if strict else '>='} {lo:g} and <= {hi:g}, e.g. "
                      f"{getattr(MinsnapSettings, key)} (the default)")


def _check_numbers(s: MinsnapSettings) -> None:
    if not (_number(s.limit_usage) and MIN_LIMIT_USAGE <= s.limit_usage <= 1):
        _fail("limit_usage", s.limit_usage, f"expected a fraction of the vehicle's limits from {MIN_LIMIT_USAGE:g} "
                                            f"to 1, e.g. 0.95 (the default; 1 flies fastest; below {MIN_LIMIT_USAGE:g} "
                                            "the flight and its checks grow without bound: give a vehicle with lower "
                                            "limits instead)")
    if s.max_chord_m is not None and not (_number(s.max_chord_m) and 2.0 <= s.max_chord_m <= 1e4):
        _fail("max_chord_m", s.max_chord_m, "expected a length of 2 to 10000 m, or None (the default)")
    for key, lo, hi, strict in (("speed_fraction", MIN_LIMIT_USAGE, 100.0, False),
                                ("accel_fraction", MIN_LIMIT_USAGE, 100.0, False),
                                ("bounds_margin_m", 0.0, 10.0, False), ("waypoint_tolerance_m", 0.0, 100.0, True),
                                ("corridor_reach_m", 0.0, 100.0, True), ("min_segment_s", 0.0, 1.0, True),
                                ("check_dt_s", 0.001, 0.05, False), ("infeasible_time_scale", 1.0, MAX_SLOWDOWN, True),
                                ("time_margin", 1.0, 1.5, False)):
        _within(s, key, lo, hi, strict)
    if s.infeasible_time_scale ** s.max_iterations > MAX_SLOWDOWN:
        _fail("infeasible_time_scale", s.infeasible_time_scale,
              f"with max_iterations = {s.max_iterations} the slow-downs could stretch the flight "
              f"{s.infeasible_time_scale ** s.max_iterations:.3g} times, more than {MAX_SLOWDOWN:g}: e.g. 1.5 (the "
              "default) with at most 11 iterations")
