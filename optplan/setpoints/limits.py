"""Check setpoints against a vehicle profile's limits (done by every writer and by the stream before anything
leaves the process)."""

from __future__ import annotations

from typing import Any

import numpy as np

from optplan.limits import LIMIT_TOLERANCE, Motion, applicable
from optplan.setpoints.errors import SetpointLimitError
from optplan.setpoints.sampling import Setpoints
from optplan.vehicle import load_vehicle

__all__ = ["check_setpoints", "LIMIT_TOLERANCE"]


def check_setpoints(setpoints: Setpoints, vehicle: Any = None) -> None:
    """Raise on the first (earliest) sample that breaks a vehicle limit.

    Checked at every sample: every limit of the one table, :data:`optplan.limits.LIMITS` (horizontal speed and
    acceleration, climb and descent speed, upward and downward acceleration, tilt of the thrust axis, jerk, the
    highest and lowest thrust and the roll/pitch body rate by flatness, the yaw rate), each within
    :data:`~optplan.limits.LIMIT_TOLERANCE`; at one sample, the first of the table is named.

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
    motion = Motion(setpoints.velocity, setpoints.acceleration, setpoints.jerk, profile.hover_thrust,
                    setpoints.yaw_rate)
    first = None
    for lim in applicable(motion):
        values, bound = lim.value(motion), lim.bound(profile)
        bad = np.flatnonzero(lim.broken(values, bound))
        if bad.size and (first is None or bad[0] < first[0]):
            first = (int(bad[0]), lim, float(values[bad[0]]), float(bound))
    if first is not None:
        k, lim, value, bound = first
        raise SetpointLimitError(float(setpoints.t[k]), lim.label, value, bound, lim.unit, lower=lim.lower)
