"""Settings of the smoothing stage (frozen, validated at construction)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from optplan.errors import InputError

__all__ = ["MAX_FIELD_SAMPLES", "MAX_ITER", "MAX_POINTS", "MAX_TIME_S", "MAX_WEIGHT", "SmootherSettings"]

MAX_POINTS = 1000
"""Most points of a smoothed path. Measured with IPOPT on paper-3d (a 10.9 m path, default settings): N = 200 builds
in 0.26 s and solves in 0.30 s (17 iterations, 105 MB peak), N = 400 in 0.37 s + 0.53 s (114 MB), N = 1000 in
1.0 s + 7.8 s (100 iterations, 0.08 s each, 131 MB), N = 2000 in 1.9 s + 19 s (0.19 s an iteration, 186 MB); at
1,000 and 2,000 the points lie 1 cm and 5 mm apart and IPOPT no longer converges. N = 1,000,000 ran 39 s into a
CasADi internal error."""
MAX_FIELD_SAMPLES = 10_000
"""Most field constraints of the last densification round, ``(N - 2) + k_last (N - 1)`` with ``k_last = 2^max_densify
(samples_per_segment + 1) - 1``: the program's build time, iteration time and memory grow with it (N = 1000 with
k = 7, 8,000 samples: build 2.0 s, 0.5 s an IPOPT iteration, 176 MB; with k = 31, 32,000 samples: build 13 s, 4.2 s
an iteration, 734 MB). The defaults at N = 1000 (k = 1, two rounds of densification) reach 7,991."""
MAX_ITER = 5000
"""Highest iteration limit of the NLP solver (the time cap bounds a solve anyway)."""
MAX_TIME_S = 600.0
"""Highest time cap of one smoothing, s."""
MAX_WEIGHT = 1e6
"""Largest weight of a cost term (dimensionless): beyond it the program's scaling, not the path, decides."""


@dataclass(frozen=True)
class SmootherSettings:
    """How the smoother builds and solves its nonlinear program.

    Attributes
    ----------
    points : int
        N, the number of points of the smoothed path, endpoints included (3 .. :data:`MAX_POINTS`).
    solver : str
        The NLP method, one of :func:`optplan.smoother.available_solvers` (``"ipopt"`` by default).
    weight_smoothness : float
        Weight of the bending energy ``sum |p_{i+1} - 2 p_i + p_{i-1}|^2 / h^3`` (1/m, about the integral of the
        squared curvature), dimensionless weight 0 .. :data:`MAX_WEIGHT` (as every weight).
    weight_length : float
        Weight of the length term ``(N - 1) sum |p_{i+1} - p_i|^2 / L_0`` (m; equals the length when the points
        are evenly spaced), dimensionless weight.
    weight_field : float
        Weight of the field term ``h sum U(p_i) / u_safe`` (m, the integral of the normalised field along the
        path), dimensionless weight; 0 leaves the field to the constraints alone.
    max_spacing_m : float or None
        Largest distance between consecutive points, metres; ``None`` means ``spacing_factor`` times the
        initial path's even spacing ``L_0 / (N - 1)``.
    spacing_factor : float
        Used when ``max_spacing_m`` is ``None``: the bound as a multiple of the even spacing (> 1, at most
        :data:`MAX_WEIGHT`).
    samples_per_segment : int
        Field constraint samples strictly between consecutive points (1 = the midpoints), first round.
    max_densify : int
        Extra rounds allowed when exact geometry finds clearance lost between samples; each round doubles the
        samples per segment (plus one) and solves again from the previous solution. The last round's field
        constraints are at most :data:`MAX_FIELD_SAMPLES`.
    endpoint_segments : int
        Number of segments next to the start and to the goal whose field bound is relaxed to
        ``max(u_safe, U(endpoint), U(initial sample))``: the endpoints are validated by exact geometry only and may
        sit in the (more conservative) unsafe zone.
    max_iter : int
        Iteration limit of the NLP solver (default 100: IPOPT's successes on the standard suite and the path kinds
        take 11-31 iterations; a solve that will fail no longer spends 300 iterations, 1.9 s on window-3d-s1),
        at most :data:`MAX_ITER`.
    max_time_s : float
        Time cap of one smoothing, all its rounds together, s (wall clock; 0 < cap <= :data:`MAX_TIME_S`): each
        solve stops at its first iteration past it (:mod:`optplan.smoother.solvers`), and then the planner's path is
        kept. IPOPT smooths every shipped scene in under 2 s at the default N.
    tolerance : float
        Convergence tolerance of the NLP solver (IPOPT ``tol``; SQP primal and dual tolerances), dimensionless,
        in (0, 0.1].
    expand : bool
        Expand the whole MX program into one SX graph and let CasADi differentiate it (the build then costs
        time in proportion to N x samples x boxes: 0.3 s at N = 100 among 3 boxes, 1.2 s among 12). ``False``
        (default) keeps the program in MX around the small per-point field functions and gives the solver the
        Lagrangian's exact Hessian by its block structure (:mod:`optplan.smoother.problem`).
    jit : bool
        JIT-compile the program's functions with the system C compiler (falls back to the plain program when
        compilation fails).
    """

    points: int = 100
    solver: str = "ipopt"
    weight_smoothness: float = 1.0
    weight_length: float = 1.0
    weight_field: float = 0.0
    max_spacing_m: float | None = None
    spacing_factor: float = 2.0
    samples_per_segment: int = 1
    max_densify: int = 2
    endpoint_segments: int = 2
    max_iter: int = 100
    max_time_s: float = 30.0
    tolerance: float = 1e-6
    expand: bool = False
    jit: bool = False

    def __post_init__(self) -> None:
        src = "SmootherSettings"

        def integer(key: str, lo: int, hi: int, example: str) -> None:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InputError(src, key, v, f"expected an integer in {lo}..{hi}, e.g. {example}")

        def number(key: str, lo: float, hi: float = math.inf, strict: bool = False) -> None:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or not lo <= v <= hi or (strict and v == lo):
                bound = f"{'>' if strict else '>='} {lo:g}" + (f" and <= {hi:g}" if hi < math.inf else "")
                raise InputError(src, key, v, f"expected a finite number {bound}")

        integer("points", 3, MAX_POINTS, "100 (the default)")
        integer("samples_per_segment", 0, MAX_FIELD_SAMPLES, "1 (the default)")
        integer("max_densify", 0, 10, "2 (the default)")
        integer("endpoint_segments", 0, self.points, "2 (the default)")
        integer("max_iter", 1, MAX_ITER, "100 (the default)")
        for key in ("weight_smoothness", "weight_length", "weight_field"):
            number(key, 0.0, MAX_WEIGHT)
        if self.weight_smoothness + self.weight_length + self.weight_field <= 0:
            raise InputError(src, "weight_smoothness", self.weight_smoothness, "at least one weight must be > 0")
        number("tolerance", 0.0, 0.1, strict=True)
        number("spacing_factor", 1.0, MAX_WEIGHT, strict=True)
        number("max_time_s", 0.0, MAX_TIME_S, strict=True)
        if self.max_spacing_m is not None:
            number("max_spacing_m", 0.0, strict=True)
        self._check_samples(src)
        if not isinstance(self.solver, str):
            raise InputError(src, "solver", self.solver, "expected a solver name (see available_solvers())")
        from optplan.smoother.solvers import SOLVERS  # the registry only: no CasADi loaded

        object.__setattr__(self, "solver", SOLVERS.canonical(self.solver))       # any case: "IPOPT"
        for key in ("expand", "jit"):
            if not isinstance(getattr(self, key), bool):
                raise InputError(src, key, getattr(self, key), "expected true or false")

    @property
    def last_samples(self) -> int:
        """Field constraints of the last densification round, ``(N - 2) + k_last (N - 1)``."""
        k_last: int = 2 ** self.max_densify * (self.samples_per_segment + 1) - 1
        return (self.points - 2) + k_last * (self.points - 1)

    def _check_samples(self, src: str) -> None:
        if self.last_samples > MAX_FIELD_SAMPLES:
            raise InputError(src, "points", self.points,
                             f"with samples_per_segment = {self.samples_per_segment} and max_densify = "
                             f"{self.max_densify} the last round would hold {self.last_samples} field constraints, "
                             f"more than the {MAX_FIELD_SAMPLES} accepted: fewer points or samples (e.g. points 100)")
