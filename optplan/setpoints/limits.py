"""Check setpoints against a vehicle profile's limits (done by every writer and by the stream before anything
leaves the process)."""

from __future__ import annotations

from typing import Any

import numpy as np

from optplan.setpoints.errors import SetpointLimitError
from optplan.setpoints.sampling import Setpoints
from optplan.vehicle import GRAVITY, load_vehicle

__all__ = ["check_setpoints", "LIMIT_TOLERANCE"]

LIMIT_TOLERANCE = 1e-6
"""Relative tolerance on every limit (round-off of sampled polynomials), dimensionless."""


def _quantities(sp: Setpoints, vehicle) -> list[tuple[str, np.ndarray, float, str]]:
    v, a = sp.velocity, sp.acceleration
    a_xy = np.hypot(a[:, 0], a[:, 1])
    # tilt of the thrust vector needed to fly the acceleration: it points along a + g z_up
    tilt = np.degrees(np.arctan2(a_xy, a[:, 2] + GRAVITY))
    return [
        ("horizontal speed", np.hypot(v[:, 0], v[:, 1]), vehicle.max_speed_xy, "m/s"),
        ("climb speed", v[:, 2], vehicle.max_speed_up, "m/s"),
        ("descent speed", -v[:, 2], vehicle.max_speed_down, "m/s"),
        ("horizontal acceleration", a_xy, vehicle.max_accel_xy, "m/s^2"),
        ("upward acceleration", a[:, 2], vehicle.max_accel_up, "m/s^2"),
        ("downward acceleration", -a[:, 2], vehicle.max_accel_down, "m/s^2"),
        ("tilt", tilt, vehicle.max_tilt_deg, "deg"),
        ("jerk", np.linalg.norm(sp.jerk, axis=1), vehicle.max_jerk, "m/s^3"),
        ("yaw rate", np.degrees(np.abs(sp.yaw_rate)), vehicle.max_yaw_rate_deg, "deg/s"),
    ]


def check_setpoints(setpoints: Setpoints, vehicle: Any = None) -> None:
    """Raise on the first (earliest) sample that breaks a vehicle limit.

    Checked at every sample: horizontal speed (norm) against ``max_speed_xy``, climb and descent speed against
    ``max_speed_up`` / ``max_speed_down``, horizontal acceleration (norm) against ``max_accel_xy``, upward and
    downward acceleration against ``max_accel_up`` / ``max_accel_down``, tilt of the thrust vector
    ``atan(|a_xy| / (a_z + g))`` against ``max_tilt_deg``, jerk (norm) against ``max_jerk`` and yaw rate against
    ``max_yaw_rate_deg``; each with a relative tolerance :data:`LIMIT_TOLERANCE`.

    Parameters
    ----------
    setpoints : Setpoints
    vehicle
        Profile, built-in name, YAML path or mapping; ``None``: the profile the setpoints were sampled for, else
        ``px4-default``.

    Raises
    ------
    SetpointLimitError
        Naming the time, the quantity, its value and the limit of the first violation.
    """
    profile = load_vehicle(vehicle if vehicle is not None else setpoints.vehicle)
    first: tuple[int, str, float, float, str] | None = None
    for name, values, limit, unit in _quantities(setpoints, profile):
        bad = np.flatnonzero(values > limit * (1.0 + LIMIT_TOLERANCE) + 1e-12)
        if bad.size and (first is None or bad[0] < first[0]):
            first = (int(bad[0]), name, float(values[bad[0]]), float(limit), unit)
    if first is not None:
        k, name, value, limit, unit = first
        raise SetpointLimitError(float(setpoints.t[k]), name, value, limit, unit)
