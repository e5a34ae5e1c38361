"""Settings of the smoothing stage (frozen, validated at construction)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from optplan.errors import InputError

__all__ = ["SmootherSettings"]


@dataclass(frozen=True)
class SmootherSettings:
    """How the smoother builds and solves its nonlinear program.

    Attributes
    ----------
    points : int
        N, the number of points of the smoothed path, endpoints included (>= 3).
    solver : str
        The NLP method, one of :func:`optplan.smoother.available_solvers` (``"ipopt"`` by default).
    weight_smoothness : float
        Weight of the bending energy ``sum |p_{i+1} - 2 p_i + p_{i-1}|^2 / h^3`` (1/m, about the integral of the
        squared curvature), dimensionless weight >= 0.
    weight_length : float
        Weight of the length term ``(N - 1) sum |p_{i+1} - p_i|^2 / L_0`` (m; equals the length when the points
        are evenly spaced), dimensionless weight >= 0.
    weight_field : float
        Weight of the field term ``h sum U(p_i) / u_safe`` (m, the integral of the normalised field along the
        path), dimensionless weight >= 0; 0 leaves the field to the constraints alone.
    max_spacing_m : float or None
        Largest distance between consecutive points, metres; ``None`` means ``spacing_factor`` times the
        initial path's even spacing ``L_0 / (N - 1)``.
    spacing_factor : float
        Used when ``max_spacing_m`` is ``None``: the bound as a multiple of the even spacing (> 1).
    samples_per_segment : int
        Field constraint samples strictly between consecutive points (1 = the midpoints), first round.
    max_densify : int
        Extra rounds allowed when exact geometry finds clearance lost between samples; each round doubles the
        samples per segment (plus one) and solves again from the previous solution.
    endpoint_segments : int
        Number of segments next to the start and to the goal whose field bound is relaxed to
        ``max(u_safe, U(endpoint), U(initial sample))``: the endpoints are validated by exact geometry only and may
        sit in the (more conservative) unsafe zone.
    max_iter : int
        Iteration limit of the NLP solver (default 100: IPOPT's successes on the standard suite and the path kinds
        take 11-31 iterations; a solve that will fail no longer spends 300 iterations, 1.9 s on window-3d-s1).
    tolerance : float
        Convergence tolerance of the NLP solver (IPOPT ``tol``; SQP primal and dual tolerances), dimensionless.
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
    tolerance: float = 1e-6
    expand: bool = False
    jit: bool = False

    def __post_init__(self) -> None:
        src = "SmootherSettings"

        def integer(key: str, lo: int) -> None:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InputError(src, key, v, f"expected an integer >= {lo}")

        def number(key: str, lo: float, strict: bool = False) -> None:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < lo or (strict and v == lo):
                raise InputError(src, key, v, f"expected a finite number {'>' if strict else '>='} {lo}")

        integer("points", 3)
        integer("samples_per_segment", 0)
        integer("max_densify", 0)
        integer("endpoint_segments", 0)
        integer("max_iter", 1)
        for key in ("weight_smoothness", "weight_length", "weight_field"):
            number(key, 0.0)
        if self.weight_smoothness + self.weight_length + self.weight_field <= 0:
            raise InputError(src, "weight_smoothness", self.weight_smoothness, "at least one weight must be > 0")
        number("tolerance", 0.0, strict=True)
        number("spacing_factor", 1.0, strict=True)
        if self.max_spacing_m is not None:
            number("max_spacing_m", 0.0, strict=True)
        if not isinstance(self.solver, str):
            raise InputError(src, "solver", self.solver, "expected a solver name (see available_solvers())")
        for key in ("expand", "jit"):
            if not isinstance(getattr(self, key), bool):
                raise InputError(src, key, getattr(self, key), "expected true or false")
