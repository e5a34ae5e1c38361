"""TOPP-RA as the time-optimal peer: the shortest duration along a given geometric path under the same limits.

TOPP-RA (Pham and Pham, "A new approach to time-optimal path parameterization based on reachability analysis",
IEEE T-RO 2018; the ``toppra`` package, in the ``peers`` extra) retimes a fixed path ``p(s)`` so that the duration
is the least one for which the speed and acceleration stay inside the limits, starting and ending at rest. The
path here is a cubic spline through the given points, parametrised by their cumulative chord length; the limits
are the vehicle's as axis boxes: ``|v_x|, |v_y| <= v_xy / sqrt(2)`` (the box inscribed in PX4's horizontal disc),
``-v_down <= v_z <= v_up`` and the same for acceleration. Jerk, thrust, tilt and body rates are not limited: the
duration is a lower bound of what the vehicle can fly along that path within its horizontal disc only where the
path runs diagonally, and a fair yardstick elsewhere.
"""

from __future__ import annotations

import logging
import math

import numpy as np

__all__ = ["toppra_duration"]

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
