"""The one place where optplan's ENU frame meets PX4's NED local frame.

optplan works in ENU everywhere: x east, y north, z up; yaw is measured from east, counter-clockwise (the
mathematical angle of the heading in the x-y plane). PX4's local frame (``MAV_FRAME_LOCAL_NED``) is NED: x north,
y east, z down; its yaw is measured from north, clockwise.

For vectors (positions, velocities, accelerations, jerks) the change of frame swaps the first two components and
negates the third; it is its own inverse. For yaw, ``yaw_ned = pi/2 - yaw_enu`` and back
``yaw_enu = pi/2 - yaw_ned``, wrapped to ``[-pi, pi)``; a yaw *rate* changes sign.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optplan.errors import InputError

__all__ = ["enu_to_ned", "ned_to_enu", "yaw_enu_to_ned", "yaw_ned_to_enu", "wrap_angle"]

# the change of basis between ENU and NED; symmetric and orthogonal, so it is its own inverse
_SWAP: NDArray[np.float64] = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles (rad) to ``[-pi, pi)``; arrays keep their shape."""
    a: NDArray[np.float64] = np.asarray(angle, dtype=float)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _vectors(v: ArrayLike, name: str) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=float)
    if a.shape[-1:] != (3,):
        raise InputError(name, "shape", a.shape, "expected 3-vectors (an array whose last axis has length 3)")
    return a


def enu_to_ned(v: ArrayLike) -> NDArray[np.float64]:
    """ENU vectors ``(..., 3)`` (x east, y north, z up) to NED (x north, y east, z down).

    Works for positions, velocities, accelerations and jerks alike (the frames share their origin).
    """
    return _vectors(v, "enu_to_ned") @ _SWAP.T


def ned_to_enu(v: ArrayLike) -> NDArray[np.float64]:
    """NED vectors ``(..., 3)`` (x north, y east, z down) to ENU (x east, y north, z up); inverse of
    :func:`enu_to_ned`."""
    return _vectors(v, "ned_to_enu") @ _SWAP.T


def yaw_enu_to_ned(yaw_enu: ArrayLike) -> NDArray[np.float64]:
    """ENU yaw (rad, from east, counter-clockwise) to PX4 yaw (rad, from north, clockwise), wrapped to
    ``[-pi, pi)``. A yaw rate converts by a change of sign."""
    return wrap_angle(np.pi / 2.0 - np.asarray(yaw_enu, dtype=float))


def yaw_ned_to_enu(yaw_ned: ArrayLike) -> NDArray[np.float64]:
    """PX4 yaw (rad, from north, clockwise) to ENU yaw (rad, from east, counter-clockwise), wrapped to
    ``[-pi, pi)``; inverse of :func:`yaw_enu_to_ned`."""
    return wrap_angle(np.pi / 2.0 - np.asarray(yaw_ned, dtype=float))
