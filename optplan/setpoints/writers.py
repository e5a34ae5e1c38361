"""Write setpoints as CSV or JSON, and the atomic-write helper every writer of this package uses.

Every writer checks the setpoints against the vehicle limits first (nothing is written when one fails) and writes
the file completely or not at all: into a temporary file in the destination folder, then ``os.replace``.
"""

from __future__ import annotations

import io
import json
import logging
from pathlib import Path
from typing import IO, Any

import numpy as np

from optplan._io import atomic_write
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.sampling import Setpoints

__all__ = ["write_setpoints_csv", "write_setpoints_json", "read_setpoints_csv", "CSV_COLUMNS", "atomic_write"]

log = logging.getLogger(__name__)

CSV_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "yaw", "yaw_rate")
"""Columns of ``setpoints.csv``: time (s), ENU position (m), velocity (m/s), acceleration (m/s²), jerk (m/s³),
yaw (rad, from east, counter-clockwise) and yaw rate (rad/s)."""


def _table(sp: Setpoints) -> np.ndarray:
    return np.column_stack([sp.t, sp.position, sp.velocity, sp.acceleration, sp.jerk, sp.yaw, sp.yaw_rate])


def write_setpoints_csv(setpoints: Setpoints, path: str | Path, vehicle: Any = None) -> Path:
    """Write ``setpoints.csv`` (columns :data:`CSV_COLUMNS`, ENU, SI units, 12 significant digits).

    Parameters
    ----------
    setpoints : Setpoints
    path : str or Path
        Destination file; its folder must exist.
    vehicle
        Limits to check first (see :func:`check_setpoints`); ``None``: the profile the setpoints were sampled for.

    Raises
    ------
    SetpointLimitError
        A setpoint breaks a limit; nothing is written.
    """
    check_setpoints(setpoints, vehicle)
    table = _table(setpoints)

    def write(f: IO[str]) -> None:
        buf = io.StringIO()
        np.savetxt(buf, table, fmt="%.12g", delimiter=",", header=",".join(CSV_COLUMNS), comments="")
        f.write(buf.getvalue())

    return atomic_write(path, write)


def read_setpoints_csv(path: str | Path, rate_hz: float | None = None) -> Setpoints:
    """Read a ``setpoints.csv`` written by :func:`write_setpoints_csv` (columns :data:`CSV_COLUMNS`).

    ``rate_hz`` defaults to the inverse of the median time step. Raises :class:`optplan.errors.InputError` when
    the header or the values are wrong.
    """
    from optplan.errors import InputError

    path = Path(path)
    try:
        with path.open(encoding="utf-8") as f:
            header = f.readline().strip()
            data = np.loadtxt(f, delimiter=",", ndmin=2)
    except OSError as e:
        raise InputError(str(path), "<file>", str(path), f"cannot be read ({e.strerror or e})") from e
    except ValueError as e:
        raise InputError(str(path), "<values>", str(e), "expected comma-separated numbers") from e
    if tuple(header.split(",")) != CSV_COLUMNS:
        raise InputError(str(path), "<header>", header, f"expected {','.join(CSV_COLUMNS)}")
    if data.shape[0] == 0:
        raise InputError(str(path), "<rows>", 0, "no setpoints in the file")
    t = data[:, 0]
    if rate_hz is None:
        rate_hz = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else 1.0
    return Setpoints(t=t, position=data[:, 1:4], velocity=data[:, 4:7], acceleration=data[:, 7:10],
                     jerk=data[:, 10:13], yaw=data[:, 13], yaw_rate=data[:, 14], rate_hz=rate_hz)


def write_setpoints_json(setpoints: Setpoints, path: str | Path, vehicle: Any = None) -> Path:
    """Write the setpoints as JSON::

        {"format": "optplan-setpoints", "version": 1, "frame": "ENU", "yaw": "rad from east, counter-clockwise",
         "rate_hz": 50.0, "count": n, "duration_s": T,
         "t": [...], "position": [[x, y, z], ...], "velocity": [...], "acceleration": [...], "jerk": [...],
         "yaw_rad": [...], "yaw_rate_rad_s": [...]}

    Limits are checked first, as in :func:`write_setpoints_csv`.
    """
    check_setpoints(setpoints, vehicle)
    sp = setpoints
    doc = {"format": "optplan-setpoints", "version": 1, "frame": "ENU", "yaw": "rad from east, counter-clockwise",
           "units": {"t": "s", "position": "m", "velocity": "m/s", "acceleration": "m/s^2", "jerk": "m/s^3",
                     "yaw_rad": "rad", "yaw_rate_rad_s": "rad/s"},
           "rate_hz": sp.rate_hz, "count": len(sp), "duration_s": sp.duration,
           "t": sp.t.tolist(), "position": sp.position.tolist(), "velocity": sp.velocity.tolist(),
           "acceleration": sp.acceleration.tolist(), "jerk": sp.jerk.tolist(), "yaw_rad": sp.yaw.tolist(),
           "yaw_rate_rad_s": sp.yaw_rate.tolist()}
    return atomic_write(path, lambda f: json.dump(doc, f))
