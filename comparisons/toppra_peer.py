"""TOPP-RA as the time-optimal peer: the shortest duration along a given geometric path under the same limits.

TOPP-RA (Pham and Pham, "A new approach to time-optimal path parameterization based on reachability analysis",
IEEE T-RO 2018; the ``toppra`` package, in the ``peers`` extra) retimes a fixed path ``p(s)`` so that the duration
is the least one for which the speed and acceleration stay inside the limits, starting and ending at rest. The
path here is a cubic spline through the given points, parametrised by their cumulative chord length (not-a-knot
ends); the limits are the vehicle's as :func:`optplan.minsnap.check_feasibility` holds them: the horizontal speed
and acceleration in discs (``|v_xy| <= max_speed_xy``, ``|a_xy| <= max_accel_xy``), the vertical ones in
``[-down, up]``.

The speed disc is exact: the velocity ``p'(s) ds/dt`` runs along the tangent, so at each grid point the disc is
the box ``|v_x| <= v_xy |u_x|, |v_y| <= v_xy |u_y|`` of the horizontal unit tangent ``u`` (TOPP-RA's varying
velocity box). The acceleration disc is the polygon of :data:`DISC_SIDES` sides tangent to it, which holds the
whole disc and a little more (``1 / cos(pi / sides)``: 0.12 % at 64 sides). So, up to TOPP-RA's discretisation,
the duration is the least the vehicle can fly along that path within its speed and acceleration limits, whatever
the path's heading. The limits hold at TOPP-RA's grid points (every 2 cm, at most 8,000); between them its pieces
of constant path acceleration pass the acceleration disc by 10 % at most, briefly, on the smoothed paths of the
minimum-snap table (28 % on a 25 cm grid, whose durations were up to 1 % shorter), which only makes the peer
faster. Jerk, thrust, tilt and body rates are not limited.

Earlier versions of this peer held the box inscribed in the discs (``|v_x|, |v_y| <= v_xy / sqrt(2)``: exact on a
diagonal, 0.71 of the speed and acceleration along an axis) on a spline with clamped ends (``p'(0) = 0``: 17 %
slower on a straight line of 20 points, 146 times slower on a quarter circle of 50), both in TOPP-RA's
disfavour, so the ratios against them were too low.

What the jerk limit alone costs is known in closed form on a straight line (:func:`jerk_limited_line_duration`):
the time-optimal rest-to-rest motion under speed, acceleration and jerk bounds, the yardstick TOPP-RA lacks. Its
value at a scene's horizontal distance from start to goal bounds every flight of that scene from below
(:func:`jerk_bound`).
"""

from __future__ import annotations

import logging
import math

import numpy as np

__all__ = ["DISC_SIDES", "jerk_bound", "jerk_limited_line_duration", "jerk_limited_line_position", "line_duration",
           "toppra_duration", "toppra_trajectory"]

DISC_SIDES = 64
"""Sides of the polygon round the horizontal acceleration disc in :func:`toppra_duration` (tangent to the disc)."""

log = logging.getLogger(__name__)


def toppra_duration(points: np.ndarray, vehicle, grid_spacing_m: float = 0.02, max_grid: int = 8000) -> float:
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
        The duration, s; 0 for a path of one point; ``nan`` when TOPP-RA finds no parametrisation (reported, never
        raised).
    """
    traj = toppra_trajectory(points, vehicle, grid_spacing_m, max_grid)
    if traj is None:
        return 0.0 if len(_distinct(points)) < 2 else math.nan
    return float(traj.duration)


def toppra_trajectory(points: np.ndarray, vehicle, grid_spacing_m: float = 0.02, max_grid: int = 8000):
    """TOPP-RA's time-optimal trajectory of :func:`toppra_duration` (``traj(t, order)``, ``traj.duration``), or
    ``None`` for a path of one point or when TOPP-RA finds none."""
    import toppra as ta
    import toppra.algorithm as algo

    ta.setup_logging("WARNING")
    p = _distinct(points)
    if len(p) < 2:
        return None
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    # not-a-knot ends: the spline keeps the chord-length speed there (clamped ends, p'(0) = 0, made TOPP-RA 17 %
    # slower on a straight line of 20 points and 146 times slower on a quarter circle of 50)
    path = ta.SplineInterpolator(s, p, bc_type="not-a-knot") if len(p) > 2 else ta.SplineInterpolator(s, p)
    n = int(min(max_grid, max(100, math.ceil(s[-1] / grid_spacing_m))))
    grid = np.linspace(0.0, s[-1], n + 1)
    instance = algo.TOPPRA([_speed_disc(path, vehicle), _accel_disc(vehicle)], path, gridpoints=grid,
                           parametrizer="ParametrizeConstAccel")
    traj = instance.compute_trajectory(0.0, 0.0)
    if traj is None:
        log.warning("TOPP-RA found no parametrisation of the path (%d points, %.1f m)", len(p), s[-1])
    return traj


def _distinct(points: np.ndarray) -> np.ndarray:
    """``points`` without the repeats of the point before (a spline needs increasing chord lengths)."""
    p = np.asarray(points, dtype=float)
    return p[np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-6])]


def _speed_disc(path, vehicle):
    """The horizontal speed disc and the vertical bounds as TOPP-RA's velocity box varying along ``path``: at ``s``
    the box ``|v_x| <= v_xy |u_x|``, ``|v_y| <= v_xy |u_y|`` of the horizontal unit tangent ``u`` (the velocity runs
    along the tangent, so there the box holds exactly the disc's velocities)."""
    import toppra.constraint as constraint

    V = vehicle.max_speed_xy

    def limits(s: float) -> np.ndarray:
        d = np.asarray(path(s, 1), dtype=float)
        norm = math.hypot(d[0], d[1])
        u = np.abs(d[:2]) / norm if norm > 1e-12 else np.ones(2)     # vertical: no horizontal speed to bound
        h = V * np.maximum(u, 1e-9)                                   # TOPP-RA wants lower < upper
        return np.array([[-h[0], h[0]], [-h[1], h[1]], [-vehicle.max_speed_down, vehicle.max_speed_up]])

    return constraint.JointVelocityConstraintVarying(limits)


def _accel_disc(vehicle, sides: int = DISC_SIDES):
    """The horizontal acceleration disc as the polygon of ``sides`` sides tangent to it, and the vertical bounds:
    ``F a <= g`` on the path's acceleration ``a`` (TOPP-RA's second-order constraint with ``w = a``)."""
    import toppra.constraint as constraint

    theta = 2 * math.pi * np.arange(sides) / sides
    F = np.vstack([np.column_stack([np.cos(theta), np.sin(theta), np.zeros(sides)]), [[0, 0, 1], [0, 0, -1]]])
    g = np.concatenate([np.full(sides, vehicle.max_accel_xy), [vehicle.max_accel_up, vehicle.max_accel_down]])
    return constraint.SecondOrderConstraint(lambda q, qd, qdd, *_: np.asarray(qdd, dtype=float),
                                            lambda q, *_: F, lambda q, *_: g, dof=3)


def jerk_bound(start: np.ndarray, goal: np.ndarray, vehicle) -> float:
    """A duration that no flight from rest at ``start`` to rest at ``goal`` (zero velocity and acceleration at both,
    as minimum snap starts and ends) within ``vehicle``'s horizontal speed and acceleration discs and its jerk ball
    can beat, whatever its path, s.

    The flight's position along the horizontal unit vector ``e`` from start to goal, ``x(t) = e . p(t)``, covers
    their horizontal distance ``D`` from rest to rest with ``|x'| <= |v_xy|``, ``|x''| <= |a_xy|`` and
    ``|x'''| <= |j|``: a motion of the line, which takes at least :func:`jerk_limited_line_duration` of ``D`` (0
    when the two are one above the other).
    """
    d = np.asarray(goal, dtype=float)[:2] - np.asarray(start, dtype=float)[:2]
    D = float(np.hypot(d[0], d[1]))
    return jerk_limited_line_duration(D, vehicle.max_speed_xy, vehicle.max_accel_xy, vehicle.max_jerk) if D else 0.0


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


def line_duration(length_m: float, speed: float, accel: float) -> float:
    """The least time to move ``length_m`` along a straight line from rest to rest with ``|v| <= speed`` and
    ``|a| <= accel`` (jerk free: the trapezoid, or the triangle when the speed bound is not reached), s: what
    :func:`toppra_duration` gives on a straight horizontal line."""
    return 2 * math.sqrt(length_m / accel) if length_m <= speed * speed / accel else length_m / speed + speed / accel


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
