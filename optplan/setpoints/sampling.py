"""Setpoints sampled in time from a trajectory, with a yaw profile.

Everything here is ENU (x east, y north, z up), SI units, yaw in radians from east, counter-clockwise; the
conversion to PX4's NED frame happens only in :mod:`optplan.setpoints.frames`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from optplan.errors import InputError
from optplan.setpoints.frames import wrap_angle
from optplan.vehicle import load_vehicle

__all__ = ["Setpoints", "YawSettings", "sample_setpoints"]

log = logging.getLogger(__name__)

YawMode = Literal["fixed", "velocity", "look-at"]
YAW_MODES: tuple[str, ...] = ("fixed", "velocity", "look-at")

# below this horizontal distance (m) from the look-at target the bearing is undefined and the heading is held
_LOOK_AT_MIN_DISTANCE_M = 1e-3


@dataclass(frozen=True)
class YawSettings:
    """How the heading is chosen along the trajectory.

    The desired heading is followed exactly wherever the yaw-rate limit allows it; elsewhere the yaw turns
    towards it at the limit rate (never faster), so the yaw is continuous and its rate bounded.
    """

    mode: YawMode = "velocity"
    """``"fixed"``: constant ``fixed_yaw_rad``; ``"velocity"``: heading along the horizontal velocity; while
    nearly hovering (below ``hover_speed_mps``) the heading the vehicle will leave in is held (the last one
    after the last move), so turns at a stop happen while stopped; ``"look-at"``: heading towards ``target``
    (e.g. a camera on an outcrop face), held while right above or below it."""
    fixed_yaw_rad: float = 0.0
    """Heading for ``"fixed"``, and for ``"velocity"`` when the vehicle never moves, rad (ENU: from east,
    counter-clockwise)."""
    target: tuple[float, ...] | None = None
    """Point to look at for ``"look-at"``: ``(x, y)`` or ``(x, y, z)``, m, ENU (only x and y set the heading)."""
    hover_speed_mps: float = 0.3
    """Horizontal speed below which ``"velocity"`` holds its last heading, m/s."""
    max_yaw_rate_rad_s: float | None = None
    """Yaw-rate limit, rad/s; ``None``: the vehicle's ``max_yaw_rate_deg``."""

    def __post_init__(self):
        src = "yaw settings"
        if self.mode not in YAW_MODES:
            raise InputError(src, "mode", self.mode, f"expected one of {', '.join(YAW_MODES)}")
        if not math.isfinite(self.fixed_yaw_rad):
            raise InputError(src, "fixed_yaw_rad", self.fixed_yaw_rad, "must be a finite angle in radians")
        if not (math.isfinite(self.hover_speed_mps) and self.hover_speed_mps >= 0):
            raise InputError(src, "hover_speed_mps", self.hover_speed_mps, "must be a finite speed >= 0 m/s")
        if self.max_yaw_rate_rad_s is not None and not (math.isfinite(self.max_yaw_rate_rad_s)
                                                        and self.max_yaw_rate_rad_s > 0):
            raise InputError(src, "max_yaw_rate_rad_s", self.max_yaw_rate_rad_s, "must be a finite rate > 0 rad/s")
        if self.target is not None:
            tgt = tuple(float(v) for v in self.target)
            if len(tgt) not in (2, 3) or not all(math.isfinite(v) for v in tgt):
                raise InputError(src, "target", self.target, "expected 2 or 3 finite coordinates (x, y[, z]) in m")
            object.__setattr__(self, "target", tgt)
        if self.mode == "look-at" and self.target is None:
            raise InputError(src, "target", None, "look-at yaw needs a target point (x, y[, z]), e.g. --look-at 5,8,2")


def _array(value, shape_tail: tuple[int, ...], n: int | None, name: str) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail or (n is not None and a.shape[0] != n):
        want = f"({n if n is not None else 'n'}{''.join(', ' + str(s) for s in shape_tail)})"
        raise InputError("setpoints", name, a.shape, f"expected an array of shape {want}")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a.reshape(len(a), -1)))[0, 0])
        raise InputError("setpoints", name, a[k].tolist(), f"non-finite value at sample {k}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Setpoints:
    """Setpoints sampled in time, ENU, SI units.

    Arrays are read-only copies. ``vehicle`` is the profile the setpoints were sampled for (used by the writers
    to check the limits when no other profile is given), or ``None``.
    """

    t: np.ndarray
    """Sample times, s from the start, shape ``(n,)``, strictly increasing."""
    position: np.ndarray
    """Positions, m, ENU, shape ``(n, 3)``."""
    velocity: np.ndarray
    """Velocities, m/s, ENU, shape ``(n, 3)``."""
    acceleration: np.ndarray
    """Accelerations, m/s², ENU, shape ``(n, 3)``."""
    jerk: np.ndarray
    """Jerks, m/s³, ENU, shape ``(n, 3)``."""
    yaw: np.ndarray
    """Headings, rad, ENU (from east, counter-clockwise), wrapped to ``[-pi, pi)``, shape ``(n,)``."""
    yaw_rate: np.ndarray
    """Yaw rates, rad/s, ENU (counter-clockwise positive), shape ``(n,)``."""
    rate_hz: float
    """Nominal sampling rate, Hz (samples at ``k / rate_hz``, the last one exactly at the end)."""
    vehicle: Any = field(default=None, repr=False)
    """The vehicle profile the setpoints were sampled for, or ``None``."""

    def __post_init__(self):
        t = _array(self.t, (), None, "t")
        n = len(t)
        if n < 1:
            raise InputError("setpoints", "t", [], "need at least one sample")
        if n > 1 and not np.all(np.diff(t) > 0):
            k = int(np.argmin(np.diff(t) > 0))
            raise InputError("setpoints", "t", t[k:k + 2].tolist(), f"times must increase strictly (sample {k})")
        object.__setattr__(self, "t", t)
        for name in ("position", "velocity", "acceleration", "jerk"):
            object.__setattr__(self, name, _array(getattr(self, name), (3,), n, name))
        for name in ("yaw", "yaw_rate"):
            object.__setattr__(self, name, _array(getattr(self, name), (), n, name))
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InputError("setpoints", "rate_hz", self.rate_hz, "must be a finite rate > 0 Hz")

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Time of the last sample, s."""
        return float(self.t[-1])


def sample_times(duration: float, rate_hz: float) -> np.ndarray:
    """``floor(duration * rate_hz) + 1`` sample times: ``k / rate_hz``, the last one exactly at ``duration``
    (at least the two ends when the trajectory is shorter than one sample period)."""
    m = max(int(math.floor(duration * rate_hz + 1e-9)), 1)
    t = np.arange(m + 1, dtype=float) / rate_hz
    t[-1] = duration
    return t


def _fill(heading: np.ndarray, valid: np.ndarray, fallback: float, ahead: bool) -> np.ndarray:
    """Replace invalid headings by a valid neighbour: the next valid one when ``ahead`` (the last one after the
    last valid sample), else the previous valid one (the first one before the first valid sample)."""
    if not valid.any():
        return np.full_like(heading, fallback)
    n = len(heading)
    prev = np.maximum.accumulate(np.where(valid, np.arange(n), -1))
    prev[prev < 0] = int(np.argmax(valid))
    if not ahead:
        return heading[prev]
    nxt = np.minimum.accumulate(np.where(valid, np.arange(n), n)[::-1])[::-1]
    return heading[np.where(nxt < n, nxt, prev)]


def desired_yaw(settings: YawSettings, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """The heading each yaw mode asks for at each sample, unwrapped (continuous), rad, ENU; before any limit."""
    n = len(position)
    if settings.mode == "fixed":
        return np.full(n, float(wrap_angle(settings.fixed_yaw_rad)))
    if settings.mode == "velocity":
        vec = velocity[:, :2]
        valid = np.hypot(vec[:, 0], vec[:, 1]) >= max(settings.hover_speed_mps, 1e-9)
    else:  # look-at
        vec = np.asarray(settings.target[:2]) - position[:, :2]
        valid = np.hypot(vec[:, 0], vec[:, 1]) >= _LOOK_AT_MIN_DISTANCE_M
    heading = _fill(np.arctan2(vec[:, 1], vec[:, 0]), valid, float(wrap_angle(settings.fixed_yaw_rad)),
                    ahead=settings.mode == "velocity")
    return np.unwrap(heading)


def rate_limited_yaw(t: np.ndarray, desired: np.ndarray, max_rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Follow ``desired`` (unwrapped, rad) as closely as a yaw rate of at most ``max_rate`` (rad/s) allows.

    Each step moves towards the desired heading by at most ``max_rate * dt``, so wherever the desired heading is
    reachable it is matched exactly. The yaw rate is the derivative of the yaw samples (second-order differences,
    :func:`numpy.gradient`), a weighted mean of neighbouring step slopes, hence also within ``max_rate``.

    Returns
    -------
    yaw, yaw_rate : numpy.ndarray
        Unwrapped yaw (rad) and yaw rate (rad/s), shape ``(n,)``.
    """
    yaw = np.empty_like(desired)
    yaw[0] = desired[0]
    steps = np.diff(t) * max_rate
    for k in range(1, len(desired)):
        yaw[k] = yaw[k - 1] + min(max(desired[k] - yaw[k - 1], -steps[k - 1]), steps[k - 1])
    rate = np.gradient(yaw, t) if len(t) > 1 else np.zeros(1)
    return yaw, rate


def sample_setpoints(trajectory, rate_hz: float = 50.0, yaw: YawSettings = YawSettings(),  # noqa: B008
                     vehicle: Any = None) -> Setpoints:
    """Sample a trajectory into setpoints.

    Parameters
    ----------
    trajectory
        An :class:`optplan.trajectory.Trajectory` (or any object with ``duration`` in s and
        ``evaluate(t, order) -> (n, 3)`` in ENU, SI units).
    rate_hz : float
        Sampling rate, Hz; ``floor(duration * rate_hz) + 1`` samples at ``k / rate_hz``, the last exactly at the
        end. PX4 offboard needs more than 2 Hz; 50 Hz is usual.
    yaw : YawSettings
        The yaw mode and its limit (the vehicle's yaw-rate limit when ``yaw.max_yaw_rate_rad_s`` is ``None``).
    vehicle
        :class:`optplan.vehicle.VehicleProfile`, built-in name, YAML path or mapping (see
        :func:`optplan.vehicle.load_vehicle`); ``None``: ``px4-default``.

    Returns
    -------
    Setpoints
        The samples; limits are not checked here (see :func:`optplan.setpoints.check_setpoints`; the writers
        check them).
    """
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise InputError("sample_setpoints", "rate_hz", rate_hz, "must be a finite rate > 0 Hz (e.g. 50)")
    duration = float(trajectory.duration)
    if not (math.isfinite(duration) and duration > 0):
        raise InputError("sample_setpoints", "trajectory.duration", duration, "must be a finite time > 0 s")
    profile = load_vehicle(vehicle)
    max_rate = yaw.max_yaw_rate_rad_s
    if max_rate is None:
        max_rate = math.radians(float(profile.max_yaw_rate_deg))
    t = sample_times(duration, float(rate_hz))
    p, v, a, j = (np.asarray(trajectory.evaluate(t, order=k), dtype=float) for k in range(4))
    heading, heading_rate = rate_limited_yaw(t, desired_yaw(yaw, p, v), max_rate)
    log.debug("sampled %d setpoints over %.3f s at %g Hz, yaw %s (limit %.3f rad/s)", len(t), duration, rate_hz,
              yaw.mode, max_rate)
    return Setpoints(t=t, position=p, velocity=v, acceleration=a, jerk=j, yaw=wrap_angle(heading),
                     yaw_rate=heading_rate, rate_hz=float(rate_hz), vehicle=profile)
