"""TOPP-RA as the time-optimal peer: the shortest duration along a given geometric path under the same limits.

TOPP-RA (Pham and Pham, "A new approach to time-optimal path parameterization based on reachability analysis",
IEEE T-RO 2018; the ``toppra`` package, in the ``peers`` extra) retimes a fixed path ``p(s)`` so that the duration
is the least one for which the speed and acceleration stay inside the limits, starting and ending at rest. The
path here is a cubic spline through the given points, parametrised by their cumulative chord length; the limits
are the vehicle's as axis boxes: ``|v_x|, |v_y| <= v_xy / sqrt(2)`` (the box inscribed in PX4's horizontal disc),
``-v_down <= v_z <= v_up`` and the same for acceleration. Jerk, thrust, tilt and body rates are not limited: the
duration is a lower bound of what the vehicle can fly along that path within its horizontal disc only where the
path runs diagonally, and a fair yardstick elsewhere.

What the jerk limit alone costs is known in closed form on a straight line (:func:`jerk_limited_line_duration`):
the time-optimal rest-to-rest motion under speed, acceleration and jerk bounds, the yardstick TOPP-RA lacks.
"""

from __future__ import annotations

import logging
import math

import numpy as np

__all__ = ["toppra_duration", "jerk_limited_line_duration", "jerk_limited_line_position"]

log = logging.getLogger(__name__)


def toppra_duration(points: np.ndarray, vehicle, grid_spacing_m: float = 0.25, max_grid: int = 4000) -> float:
    """Time-optimal duration along the spline through ``points`` (n, 3) under ``vehicle``'s limits, s.

    Parameters
    ----------
    points : array, shape (n, 3)
        The geometric path (e.g. the smoothed path handed to minimum snap, lifted to 3-D).
    vehicle : optplan.VehicleProfile
    grid_spacing_m : float
        Spacing of TOPP-RA's grid along the path, m (at least 100 and at most ``max_grid`` grid points).

    Returns
    -------
    float
        The duration, s; ``nan`` when TOPP-RA finds no parametrisation (reported, never raised).
    """
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    p = np.asarray(points, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-6])
    p = p[keep]
    if len(p) < 2:
        return 0.0
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    path = ta.SplineInterpolator(s, p, bc_type="clamped") if len(p) > 2 else ta.SplineInterpolator(s, p)
    h = vehicle.max_speed_xy / math.sqrt(2)
    vlim = np.array([[-h, h], [-h, h], [-vehicle.max_speed_down, vehicle.max_speed_up]])
    h = vehicle.max_accel_xy / math.sqrt(2)
    alim = np.array([[-h, h], [-h, h], [-vehicle.max_accel_down, vehicle.max_accel_up]])
    n = int(min(max_grid, max(100, math.ceil(s[-1] / grid_spacing_m))))
    grid = np.linspace(0.0, s[-1], n + 1)
    instance = algo.TOPPRA([constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim)],
                           path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    traj = instance.compute_trajectory(0.0, 0.0)
    if traj is None:
        log.warning("TOPP-RA found no parametrisation of the path (%d points, %.1f m)", len(p), s[-1])
        return math.nan
    return float(traj.duration)


def _bang_bang(length_m: float, speed: float, accel: float, jerk: float) -> tuple[float, list[tuple[float, float]]]:
    """The time-optimal rest-to-rest motion of :func:`jerk_limited_line_duration`: its duration and its phases
    ``(duration, jerk)``."""
    L, v, a, j = (float(x) for x in (length_m, speed, accel, jerk))
    if min(v, a, j) <= 0 or L < 0:
        raise ValueError(f"expected a length >= 0 and positive bounds, got {L}, {v}, {a}, {j}")

    def ramp(vp: float) -> tuple[float, float]:     # time to reach vp from rest, and the peak acceleration
        return (vp / a + a / j, a) if vp >= a * a / j else (2.0 * math.sqrt(vp / j), math.sqrt(vp * j))

    t_a, _ = ramp(v)
    if v * t_a <= L:                                                    # 2 d_a = v T_a: the speed is reached
        vp, cruise = v, (L - v * t_a) / v
    else:
        vp = 0.5 * a * (math.sqrt((a / j) ** 2 + 4 * L / a) - a / j)    # v^2 / a + v a / j = L
        if vp < a * a / j:
            vp = (0.25 * L * L * j) ** (1.0 / 3.0)                      # 2 v sqrt(v / j) = L
        cruise = 0.0
    if vp <= 0:
        return 0.0, []
    t_a, a_p = ramp(vp)
    t_j = a_p / j
    up = [(t_j, j), (t_a - 2 * t_j, 0.0), (t_j, -j)]
    phases = up + [(cruise, 0.0)] + [(t, -jj) for t, jj in up]
    return sum(t for t, _ in phases), phases


def jerk_limited_line_duration(length_m: float, speed: float, accel: float, jerk: float) -> float:
    """The least time to move ``length_m`` along a straight line from rest to rest, starting and ending with zero
    acceleration, with ``|v| <= speed``, ``|a| <= accel`` and ``|j| <= jerk`` along it, s.

    The optimum is bang-bang in jerk (seven phases at most: +j, 0, -j, cruise, -j, 0, +j). Speeding up to a peak
    ``v_p`` takes ``T_a = v_p / a + a / j`` over ``d_a = v_p T_a / 2`` when ``v_p >= a^2 / j`` (the acceleration
    reaches its bound), else ``T_a = 2 sqrt(v_p / j)`` over ``d_a = v_p T_a / 2``. With ``2 d_a(speed) <= L`` the
    peak is the speed bound and the rest is cruise, ``T = 2 T_a + (L - 2 d_a) / speed``; otherwise the peak solves
    ``2 d_a(v_p) = L`` and ``T = 2 L / v_p``. On a straight line the vehicle's horizontal disc and jerk ball are
    these bounds along the line.
    """
    return _bang_bang(length_m, speed, accel, jerk)[0]


def jerk_limited_line_position(t: np.ndarray, length_m: float, speed: float, accel: float,
                               jerk: float) -> np.ndarray:
    """Distance along the line at times ``t`` (s, clipped to the motion) of the time-optimal motion of
    :func:`jerk_limited_line_duration`: its phases integrated exactly (a cubic in time on each)."""
    T, phases = _bang_bang(length_m, speed, accel, jerk)
    t = np.clip(np.asarray(t, dtype=float), 0.0, T)
    x, v, a, t0 = 0.0, 0.0, 0.0, 0.0
    out = np.zeros_like(t)
    for dt, jj in phases:
        inside = (t >= t0) & (t <= t0 + dt)
        s = t[inside] - t0
        out[inside] = x + v * s + a * s ** 2 / 2 + jj * s ** 3 / 6
        x, v, a = x + v * dt + a * dt ** 2 / 2 + jj * dt ** 3 / 6, v + a * dt + jj * dt ** 2 / 2, a + jj * dt
        t0 += dt
    out[t >= T] = x
    return out
