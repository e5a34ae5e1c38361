"""The photos of a survey, in the order they are taken (apart from :mod:`~optplan.photogrammetry.result`, so that
what reads them, the mission and the georeferencing, need not import the result they are part of)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from optplan.errors import InputError

__all__ = ["Photos", "read_photo_rows", "PHOTO_COLUMNS"]

PHOTO_COLUMNS = ("t", "x", "y", "z", "yaw", "pitch")
"""The first columns of ``photos.csv`` (and all of ``kept.csv``): the time, the camera's position, the camera's
heading (rad, ENU: the vehicle's heading less the gimbal's yaw) and the gimbal's pitch (degrees); ``photos.csv``
then has the gimbal's yaw from the vehicle (``gimbal_yaw_deg``, :attr:`Photos.gimbal_yaw_deg`) and the
georeferenced columns."""


@dataclass(frozen=True)
class Photos:
    """The photos, in the order they are taken."""

    t: np.ndarray
    """``(k,)`` time on the setpoints' clock, s."""
    position: np.ndarray
    """``(k, 3)`` camera positions on the trajectory at ``t``, ENU, m."""
    yaw: np.ndarray
    """``(k,)`` the camera's heading, rad (ENU, counter-clockwise from east, as the yaw of ``setpoints.csv``): the
    vehicle's heading at ``t`` less the gimbal's yaw :attr:`gimbal_yaw_deg`."""
    pitch_deg: np.ndarray
    """``(k,)`` gimbal pitch, degrees."""
    lane: np.ndarray
    """``(k,)`` index of the lane each photo belongs to."""
    speed: np.ndarray
    """``(k,)`` speed at ``t``, m/s."""
    lane_t: np.ndarray
    """``(L, 2)`` when each lane's straight run starts and ends, s (the gimbal turns and the trigger stops there)."""
    gimbal_yaw_deg: np.ndarray
    """``(k,)`` the gimbal's yaw from the vehicle's heading, degrees, positive to the right (clockwise seen from
    above, as MAVLink's ``DO_GIMBAL_MANAGER_PITCHYAW``): convergent views (``nan`` for photos kept from before a
    resume, whose files do not record it)."""

    def __len__(self) -> int:
        return len(self.t)


def read_photo_rows(path: Path) -> np.ndarray:
    """The ``t,x,y,z,yaw,pitch`` (:data:`PHOTO_COLUMNS`) of each row of ``photos.csv`` or ``kept.csv``, ``(k, 6)``,
    checked to be finite numbers.

    Raises
    ------
    InputError
        A file that does not read, has no photo, or a row that is not six finite numbers at least.
    """
    n = len(PHOTO_COLUMNS)
    try:
        rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as e:
        raise InputError(str(path), "<rows>", None, f"not optplan survey's photos ({e}): re-run `optplan "
                         "survey`") from None
    if rows.shape[1] < n or len(rows) == 0 or not np.all(np.isfinite(rows)):
        raise InputError(str(path), "<rows>", rows.shape, "expected finite t,x,y,z,yaw,pitch in every row: re-run "
                         "`optplan survey`")
    return rows[:, :n]
