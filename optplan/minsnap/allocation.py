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
   waypoints are read off this profile: no stop at a waypoint unless the path turns sharply there.
2. **Local retiming** (:func:`retime`), a fixed point: solve the equality-only minimum-snap problem at ``T``
   (:func:`~optplan.minsnap.basis.solve_unconstrained`, a banded KKT solve), measure per segment the factor
   ``k_i = max(r_v, r_a^(1/2), r_j^(1/3))`` with ``r`` each peak over its limit (at dense samples), which would bring
   the segment's peaks onto the limits under an exact time scaling, and set ``T_i <- T_i k_i^beta`` (``beta = 0.7``,
   ``k_i`` clipped to ``[1/2, 2]``). Every iterate scaled uniformly by ``max_i k_i`` keeps the sampled limits; the
   shortest of them is returned. Segments whose limits are slack get shorter, those over their limits longer: at
   the fixed point every segment reaches one of its limits, the necessary condition of least time when each
   duration's own peaks bound it.

The trade-off between time and margin is ``limit_usage`` (``MinsnapSettings.limit_usage``, ``optplan plan
--limit-usage``): 1 aims every segment's peak at the QP's limits (fastest), smaller values leave that fraction of
every limit unused (smoother, more room for tracking). Step 2 works on the equality-only problem: the corridor
and the limits are then imposed by the QP at the allocated durations, and the feasibility loop
(:func:`~optplan.minsnap.solve.minimum_snap`) scales time exactly where a dense check still finds a violation.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from optplan.minsnap.basis import solve_unconstrained
from optplan.minsnap.qp import jerk_split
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
    return np.maximum(np.diff(t[np.asarray(idx)]), min_duration)


def segment_time_factors(traj: Trajectory, limits: Limits, samples: int = _SAMPLES) -> np.ndarray:
    """Per segment, the exact time scaling ``k_i`` that would bring its sampled peaks onto ``limits``.

    ``k = max(r_v, sqrt(r_a), cbrt(r_j))`` over the horizontal and vertical parts, ``r`` a peak over its limit at
    ``samples`` times inside the segment: ``k < 1`` where the segment's limits are slack. Shape ``(S,)``.
    """
    C = traj.coeffs
    n = C.shape[2]
    tau = (np.arange(samples) + 0.5) / samples
    j = np.arange(n)
    lim = ((limits.speed_xy, limits.speed_up, limits.speed_down), (limits.accel_xy, limits.accel_up,
            limits.accel_down), (limits.jerk_xy, limits.jerk_z, limits.jerk_z))
    k = np.zeros(traj.n_segments)
    for order, (l_xy, l_up, l_down) in zip((1, 2, 3), lim, strict=True):
        B = np.where(j >= order, derivative_factors(n, order) * tau[:, None] ** np.maximum(j - order, 0), 0.0)
        D = np.einsum("san,mn->sma", C, B) / traj.durations[:, None, None] ** order     # (S, samples, 3)
        r = np.maximum.reduce([np.linalg.norm(D[..., :2], axis=2).max(axis=1) / l_xy,
                               np.maximum(D[..., 2], 0).max(axis=1) / l_up,
                               np.maximum(-D[..., 2], 0).max(axis=1) / l_down])
        k = np.maximum(k, r ** (1.0 / order))
    return k


def retime(w3: np.ndarray, T0: np.ndarray, limits: Limits, *, degree: int, continuity: int, boundary_order: int,
           iterations: int, min_duration: float) -> tuple[np.ndarray, list[float]]:
    """Durations from ``T0`` by local retiming (step 2 of the module's method).

    Each step moves ``log T`` along ``log k`` (the segments' own time factors) and is kept only when the feasible
    total ``sum(T) max(k)`` falls; otherwise the step is halved. Returns the durations, scaled so that their
    sampled peaks keep ``limits``, and the feasible total of every accepted iterate (s).
    """
    def feasible_total(T: np.ndarray) -> tuple[float, np.ndarray]:
        k = segment_time_factors(solve_unconstrained(w3, T, degree, continuity, boundary_order), limits)
        return float(T.sum() * max(float(k.max()), 1e-9)), k

    T = np.maximum(np.asarray(T0, dtype=float), min_duration)
    total, k = feasible_total(T)
    totals, step = [total], _BETA
    for _ in range(iterations):
        if float(np.max(np.log(k.max() / np.maximum(k, 1e-12)))) < 0.02 or step < 0.05:
            break   # every segment within 2 % of its limits (a fixed point), or no step helps
        candidate = np.maximum(T * np.clip(k / k.max(), *_CLIP) ** step, min_duration)
        c_total, c_k = feasible_total(candidate)
        if c_total < total:
            T, total, k = candidate, c_total, c_k
            totals.append(total)
        else:
            step /= 2
    return np.maximum(T * k.max(), min_duration), totals
