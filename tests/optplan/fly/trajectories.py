"""Short test trajectories built directly with :class:`optplan.trajectory.Trajectory`."""

from __future__ import annotations

import numpy as np

from optplan.trajectory import Trajectory

# rest-to-rest degree-7 profile: position, velocity, acceleration and jerk zero at both ends
_REST_TO_REST = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])


def rest_to_rest(a, b, duration: float) -> Trajectory:
    """Straight line from ``a`` to ``b`` (3-D, m) in ``duration`` seconds, at rest at both ends."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    coeffs = np.zeros((1, 3, 8))
    coeffs[0, :, 0] = a
    coeffs[0] += (b - a)[:, None] * _REST_TO_REST[None, :]
    return Trajectory([duration], coeffs)


def curve(duration: float = 3.0) -> Trajectory:
    """A turning path: x rest to rest over 4 m, y a cubic (the heading changes along the way), z constant 1 m."""
    coeffs = np.zeros((1, 3, 8))
    coeffs[0, 0] = 4.0 * _REST_TO_REST
    coeffs[0, 1, 2], coeffs[0, 1, 3] = 3.0, -2.0      # y = 3 tau^2 - 2 tau^3: 0 -> 1 m
    coeffs[0, 2, 0] = 1.0
    return Trajectory([duration], coeffs)
