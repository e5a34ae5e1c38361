"""Time allocation: segment durations that use the vehicle, found before the constrained QP is solved.

Problem. Given the waypoints ``w_0 .. w_S`` (a subset of a dense path), choose the durations ``T_i`` of the
segments so that the total ``sum_i T_i`` is small while the minimum-snap trajectory through the waypoints at those
times keeps the limits the QP imposes (:class:`~optplan.minsnap.qp.SnapQP`: horizontal speed, acceleration and
jerk inside their ``m``-gons, vertical limits apart), each used up to the fraction ``limit_usage``.

Method, in two steps:

1. **A speed profile along the path** (:func:`profile_durations`), the classic forward-backward pass of
   time-optimal path following on a polyline: at every path point the speed is capped by the direction's speed
   limit (:func:`~optplan.minsnap.waypoints.direction_limits`) and by the lateral acceleration the turn needs
   (``v^2 kappa <= a``, ``kappa`` the turning angle over the mean length of the two adjacent segments); a forward
   pass from rest and a backward pass to rest bound the change of ``v^2`` by ``2 a ds``. The durations between
   waypoints are read off this profile: no stop at a waypoint unless the path turns sharply there. The
   rest-to-rest trapezoid per segment (:func:`~optplan.minsnap.waypoints.allocate_times`) is the other start;
   the retiming begins from the better of the two (on a zigzag of short segments the profile is too cautious).
2. **Retiming** (:func:`retime`). The objective is the feasible total ``F(T) = sum(T) max_i k_i(T)``: the
   equality-only minimum-snap problem is solved at ``T`` (:class:`~optplan.minsnap.basis.SnapKKT`, one banded KKT
   built once and re-solved), and per segment ``k_i = max(r_v, r_a^(1/2), r_j^(1/3))``, ``r`` each sampled peak
   over its limit, is the exact time scaling that would bring the segment's peaks onto its limits; ``T`` scaled
   uniformly by ``max k`` keeps every sampled limit. (a) Local steps: ``T_i <- T_i (k_i / max k)^beta``
   (``beta = 0.7``, clipped to ``[1/2, 2]``) shortens the segments whose limits are slack; a step is kept only
   when ``F`` falls, otherwise ``beta`` is halved. (b) Up to :data:`GRADIENT_MAX_SEGMENTS` segments, steepest
   descent on ``log sum(T) + log softmax_16(k)`` in ``log T`` with a finite-difference gradient (a solve a segment,
   all of them in one block-diagonal factorisation: :meth:`~optplan.minsnap.basis.SnapKKT.solve_many`) and
   backtracking, which also moves the segments coupled to the critical one. The iterate with the
   least ``F`` is returned, scaled by its ``max k``.

The trade-off between time and margin is ``limit_usage`` (``MinsnapSettings.limit_usage``, ``optplan plan
--limit-usage``): 1 aims every segment's peak at the QP's limits (fastest), smaller values leave that fraction of
every limit unused (smoother, more room for tracking). Step 2 works on the equality-only problem: the corridor
and the limits are then imposed by the QP at the allocated durations, and the feasibility loop
(:func:`~optplan.minsnap.solve.minimum_snap`) scales time exactly where a dense check still finds a violation.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from optplan.minsnap.basis import SnapKKT
from optplan.minsnap.qp import SnapShape, jerk_split
from optplan.minsnap.waypoints import direction_limits
from optplan.trajectory import Trajectory, derivative_factors
from optplan.vehicle import VehicleProfile

__all__ = ["Limits", "profile_durations", "segment_time_factors", "retime"]

log = logging.getLogger(__name__)

_BETA = 0.7
"""Damping exponent of the retiming step (dimensionless)."""
_CLIP = (0.5, 2.0)
"""Bounds of one step's factor on a duration (dimensionless)."""
_SAMPLES = 16
"""Samples per segment at which the retiming measures the peaks."""
_SOFTMAX_P = 16
"""Exponent of the smooth maximum of the segments' time factors in the gradient steps."""
_FD_STEP = 1e-3
"""Finite-difference step on ``log T`` of the gradient steps."""
_Factors = Callable[[np.ndarray], np.ndarray]
"""Per segment, the time factors (:func:`segment_time_factors`) of the trajectory at durations ``T``; given rows of
durations ``(m, S)``, those of each row ``(m, S)`` (one batched solve)."""
GRADIENT_MAX_SEGMENTS = 24
"""Up to this many segments the local steps are followed by gradient steps (a solve a segment each)."""


@dataclass(frozen=True)
class Limits:
    """The limits the QP imposes, as the allocation measures them (speeds m/s, accelerations m/s^2, jerk m/s^3).

    Horizontal limits are the apothem of the QP's ``m``-gon (the largest disc inside it), times ``usage``.
    """

    speed_xy: float
    speed_up: float
    speed_down: float
    accel_xy: float
    accel_up: float
    accel_down: float
    jerk_xy: float
    jerk_z: float

    @classmethod
    def of(cls, vehicle: VehicleProfile, polygon_sides: int, dimension: int, usage: float) -> Limits:
        shrink = math.cos(math.pi / polygon_sides)
        j_xy, j_z = jerk_split(vehicle.max_jerk, dimension)
        return cls(vehicle.max_speed_xy * shrink * usage, vehicle.max_speed_up * usage,
                   vehicle.max_speed_down * usage, vehicle.max_accel_xy * shrink * usage,
                   vehicle.max_accel_up * usage, vehicle.max_accel_down * usage, j_xy * shrink * usage,
                   max(j_z * usage, 1e-9))


def profile_durations(path3: np.ndarray, idx: np.ndarray, vehicle: VehicleProfile, usage: float,
                      min_duration: float) -> np.ndarray:
    """Durations between the waypoints ``path3[idx]`` from a speed profile along the whole path (step 1), s.

    Parameters
    ----------
    path3 : array, shape (n, 3)
        The dense path, no two consecutive points equal.
    idx : int array, shape (S + 1,)
        Indices of the waypoints in ``path3`` (increasing, first 0 and last ``n - 1``).
    vehicle : VehicleProfile
    usage : float
        Fraction of the speed and acceleration limits the profile uses.
    min_duration : float
        Shortest duration of a segment, s.
    """
    d = np.diff(path3, axis=0)
    L = np.linalg.norm(d, axis=1)
    u = d / np.maximum(L, 1e-12)[:, None]
    v_dir, a_dir = direction_limits(u, vehicle)
    v_dir, a_dir = v_dir * usage, a_dir * usage
    cap = np.minimum(np.concatenate([v_dir, [0.0]]), np.concatenate([[0.0], v_dir]))   # rest at both ends
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0))
    kappa = turn / np.maximum(0.5 * (L[:-1] + L[1:]), 1e-12)
    a_lat = np.minimum(a_dir[:-1], a_dir[1:])
    with np.errstate(divide="ignore"):
        cap[1:-1] = np.minimum(cap[1:-1], np.sqrt(a_lat / kappa))
    v2 = cap ** 2
    for j in range(len(L)):                       # from rest: v^2 grows at most by 2 a ds
        v2[j + 1] = min(v2[j + 1], v2[j] + 2 * a_dir[j] * L[j])
    for j in range(len(L) - 1, -1, -1):           # to rest
        v2[j] = min(v2[j], v2[j + 1] + 2 * a_dir[j] * L[j])
    v = np.sqrt(v2)
    t = np.concatenate([[0.0], np.cumsum(2 * L / np.maximum(v[:-1] + v[1:], 1e-9))])
    durations: np.ndarray = np.maximum(np.diff(t[np.asarray(idx)]), min_duration)
    return durations


@functools.lru_cache(maxsize=16)
def _sample_bases(n: int, samples: int) -> np.ndarray:
    """Rows of the 1st, 2nd and 3rd derivatives of ``tau^0 .. tau^(n-1)`` at the ``samples`` midpoints of
    :func:`segment_time_factors`, stacked by order: ``(3 samples, n)``, read-only (cached: the retiming asks
    hundreds of times)."""
    tau = (np.arange(samples) + 0.5) / samples
    j = np.arange(n)
    B = np.concatenate([np.where(j >= order, derivative_factors(n, order) * tau[:, None] ** np.maximum(j - order, 0),
                                 0.0) for order in (1, 2, 3)])
    B.setflags(write=False)
    return B


def segment_time_factors(traj: Trajectory, limits: Limits, samples: int = _SAMPLES) -> np.ndarray:
    """Per segment, the exact time scaling ``k_i`` that would bring its sampled peaks onto ``limits``.

    ``k = max(r_v, sqrt(r_a), cbrt(r_j))`` over the horizontal and vertical parts, ``r`` a peak over its limit at
    ``samples`` times inside the segment: ``k < 1`` where the segment's limits are slack. Shape ``(S,)``.
    """
    return _time_factors(traj.coeffs, traj.durations, limits, samples)


def _time_factors(C: np.ndarray, durations: np.ndarray, limits: Limits, samples: int = _SAMPLES) -> np.ndarray:
    """:func:`segment_time_factors` of the segments of coefficients ``C`` ``(S, 3, n)`` and ``durations`` ``(S,)``:
    each segment's factor is its own, so the segments of many trajectories are measured in one call."""
    lim = ((limits.speed_xy, limits.speed_up, limits.speed_down), (limits.accel_xy, limits.accel_up,
            limits.accel_down), (limits.jerk_xy, limits.jerk_z, limits.jerk_z))
    D = np.einsum("san,mn->sma", C, _sample_bases(C.shape[2], samples))         # (S, 3 samples, 3)
    k = np.zeros(len(durations))
    for order, (l_xy, l_up, l_down) in zip((1, 2, 3), lim, strict=True):
        Do = D[:, (order - 1) * samples:order * samples] / durations[:, None, None] ** order
        vz = Do[..., 2]
        r = np.maximum(np.maximum(np.sqrt(Do[..., 0] ** 2 + Do[..., 1] ** 2).max(axis=1) / l_xy,
                                  np.maximum(vz, 0).max(axis=1) / l_up), np.maximum(-vz, 0).max(axis=1) / l_down)
        k = np.maximum(k, r ** (1.0 / order))
    return k


def _local_steps(factors: _Factors, T: np.ndarray, iterations: int,
                 min_duration: float) -> tuple[np.ndarray, list[float]]:
    """Step 2a: move ``log T`` along ``log(k / max k)``, keep a step when ``sum(T) max(k)`` falls, else halve it."""
    k = factors(T)
    total, totals, step = float(T.sum() * k.max()), [], _BETA
    totals.append(total)
    for _ in range(iterations):
        if float(np.max(np.log(k.max() / np.maximum(k, 1e-12)))) < 0.02 or step < 0.05:
            break   # every segment within 2 % of its limits (a fixed point), or no step helps
        candidate = np.maximum(T * np.clip(k / k.max(), *_CLIP) ** step, min_duration)
        c_k = factors(candidate)
        c_total = float(candidate.sum() * c_k.max())
        if c_total < total:
            T, total, k = candidate, c_total, c_k
            totals.append(total)
        else:
            step /= 2
    return T, totals


def _gradient_steps(factors: _Factors, T: np.ndarray, iterations: int,
                    min_duration: float) -> tuple[np.ndarray, list[float]]:
    """Step 2b: steepest descent on ``log sum(T) + log softmax_p(k)`` in ``log T`` (finite differences, the
    segments' perturbations solved in one batch), backtracking; returns the iterate with the least
    ``sum(T) max(k)``."""
    def durations(x: np.ndarray) -> np.ndarray:
        T: np.ndarray = np.maximum(np.exp(x), min_duration)
        return T

    def merit(T: np.ndarray, k: np.ndarray) -> tuple[float, float]:
        km = float(k.max())
        return (math.log(T.sum()) + math.log(km) + math.log(np.sum((k / km) ** _SOFTMAX_P)) / _SOFTMAX_P,
                float(T.sum()) * km)

    x = np.log(T)
    T0 = durations(x)
    g0, best_total = merit(T0, factors(T0))
    best, totals, step = x, [best_total], 0.3
    for _ in range(iterations):
        Tp = durations(x + _FD_STEP * np.eye(x.size))          # row i: segment i's duration perturbed
        grad = np.array([(merit(t, k)[0] - g0) / _FD_STEP for t, k in zip(Tp, factors(Tp), strict=True)])
        d = -grad / max(float(np.abs(grad).max()), 1e-12)
        while step > 1e-3:
            T1 = durations(x + step * d)
            g1, total = merit(T1, factors(T1))
            if g1 < g0:
                x, g0 = x + step * d, g1
                if total < best_total:
                    best, best_total = x, total
                    totals.append(total)
                step *= 1.5
                break
            step /= 2
        else:
            break
    return durations(best), totals


def retime(w3: np.ndarray, starts: Sequence[np.ndarray], limits: Limits, shape: SnapShape, *, iterations: int,
           min_duration: float) -> tuple[np.ndarray, list[float]]:
    """Durations by retiming (step 2 of the module's method) from the best of ``starts``, for the polynomials of
    ``shape`` (its degree, continuity and boundary order).

    Returns the durations, scaled so that their sampled peaks keep ``limits``, and the feasible total
    ``sum(T) max(k)`` of every accepted iterate (s).
    """
    kkt = SnapKKT(w3, shape.degree, shape.continuity, shape.boundary_order)

    def factors(T: np.ndarray) -> np.ndarray:
        if T.ndim == 1:
            return segment_time_factors(kkt.solve(T), limits)
        C = kkt.solve_many(T)                                         # (m, S, 3, n)
        return _time_factors(C.reshape(-1, *C.shape[2:]), T.reshape(-1), limits).reshape(T.shape)

    starts = [np.maximum(np.asarray(T, dtype=float), min_duration) for T in starts]
    T0 = min(starts, key=lambda T: float(T.sum() * factors(T).max()))
    T, totals = _local_steps(factors, T0, iterations, min_duration)
    if kkt.S <= GRADIENT_MAX_SEGMENTS:
        T, more = _gradient_steps(factors, T, iterations, min_duration)
        totals += more[1:]
    return np.maximum(T * float(factors(T).max()), min_duration), totals
