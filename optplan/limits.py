"""The vehicle's limits, one table: each limit one object (its key, label, unit, the profile's bound and how the
quantity follows from the flat outputs), used by minimum snap's dense check
(:func:`optplan.minsnap.check_feasibility`), the check of the setpoints (:func:`optplan.setpoints.check_setpoints`)
and the flight's report of what was reached (:func:`optplan.fly.fly`).

The quantities of a multicopter following a smooth trajectory come from its velocity, acceleration and jerk
(differential flatness, :func:`flat_outputs`): horizontal speed and acceleration (norms), climb and descent speed,
upward and downward acceleration, jerk (norm), collective thrust (highest and lowest), tilt of the thrust axis,
roll/pitch body rate and, where a yaw is given, the yaw rate.

>>> from optplan.limits import LIMITS
>>> [lim.key for lim in LIMITS][:3]
['speed_xy', 'speed_up', 'speed_down']
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from optplan.vehicle import GRAVITY, VehicleProfile

__all__ = ["Limit", "Motion", "LIMITS", "LIMIT_TOLERANCE", "limit", "applicable", "flat_outputs"]

LIMIT_TOLERANCE = 1e-6
"""Relative tolerance on every limit (round-off of sampled polynomials), dimensionless."""


def flat_outputs(acc: np.ndarray, jerk: np.ndarray, hover_thrust: float) -> dict[str, np.ndarray]:
    """Thrust, tilt and roll/pitch body rate of a multicopter following ``acc``, ``jerk`` (differential flatness).

    With the mass-normalised thrust vector ``f = a + g e_z`` and body axis ``z_b = f / |f|``: collective thrust
    ``hover_thrust |f| / g`` (thrust proportional to the normalised command, hover at ``hover_thrust``), tilt
    ``arccos(z_b . e_z)``, and the body rate about the x and y body axes of magnitude
    ``|j - (z_b . j) z_b| / |f|`` (Mellinger & Kumar), independent of yaw.

    Returns ``thrust`` (normalised), ``tilt_deg`` and ``body_rate_deg`` (deg/s), each ``(n,)``.
    """
    acc = np.asarray(acc, dtype=float)
    j = np.asarray(jerk, dtype=float)
    fx, fy, fz = acc[:, 0], acc[:, 1], acc[:, 2] + GRAVITY
    fn = np.sqrt(fx * fx + fy * fy + fz * fz)
    safe = np.maximum(fn, 1e-9)
    zx, zy, zz = fx / safe, fy / safe, fz / safe
    jx, jy, jz = j[:, 0], j[:, 1], j[:, 2]
    dot = zx * jx + zy * jy + zz * jz
    hx, hy, hz = jx - dot * zx, jy - dot * zy, jz - dot * zz
    return {"thrust": hover_thrust * fn / GRAVITY,
            "tilt_deg": np.degrees(np.arccos(np.clip(zz, -1.0, 1.0))),
            "body_rate_deg": np.degrees(np.sqrt(hx * hx + hy * hy + hz * hz) / safe)}


@dataclass(frozen=True)
class Motion:
    """What a multicopter does at a series of samples (ENU): velocity, acceleration and jerk ``(n, 3)``; the yaw
    rate ``(n,)``, rad/s, where a yaw is flown (``None``: no yaw, not checked); the profile's hover thrust."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    hover_thrust: float
    yaw_rate: np.ndarray | None = None

    @functools.cached_property
    def flat(self) -> dict[str, np.ndarray]:
        """:func:`flat_outputs` of the motion (thrust, tilt, body rate)."""
        return flat_outputs(self.acceleration, self.jerk, self.hover_thrust)


@dataclass(frozen=True)
class Limit:
    """One limit of the vehicle: the quantity ``value(motion)`` at each sample may not exceed the profile's
    ``bound(profile)`` (``lower``: may not fall below it), within :data:`LIMIT_TOLERANCE`."""

    key: str
    """Its name in reports (``FeasibilityReport.ratios``), e.g. ``"speed_xy"``."""
    label: str
    """How messages name it, e.g. ``"horizontal speed"``."""
    unit: str
    bound: Callable[[VehicleProfile], float]
    value: Callable[[Motion], np.ndarray]
    lower: bool = False

    def broken(self, values: np.ndarray, bound: float) -> np.ndarray:
        """Where ``values`` break ``bound`` (boolean mask)."""
        if self.lower:
            return values < bound * (1.0 - LIMIT_TOLERANCE) - 1e-12
        return values > bound * (1.0 + LIMIT_TOLERANCE) + 1e-12

    def worst(self, values: np.ndarray) -> int:
        """Index of the sample closest to (or farthest beyond) the bound."""
        return int(np.argmin(values) if self.lower else np.argmax(values))

    def ratio(self, value: float, bound: float) -> float:
        """How much of the bound ``value`` uses (above 1: broken); for a lower bound, ``bound / value``."""
        return bound / max(value, 1e-12) if self.lower else value / bound

    def sentence(self, value: float, bound: float, t: float) -> str:
        """``"horizontal speed 6.1 > 5 m/s at t=3.20 s"``."""
        return f"{self.label} {value:.3g} {'<' if self.lower else '>'} {bound:.3g} {self.unit} at t={t:.2f} s".replace(
            "  ", " ")


def _xy(x: NDArray[np.float64]) -> np.ndarray:
    return np.hypot(x[:, 0], x[:, 1])


def _yaw_rate_deg(m: Motion) -> np.ndarray:
    assert m.yaw_rate is not None  # the yaw rate is checked only where a yaw is given (applicable)
    deg: np.ndarray = np.degrees(np.abs(m.yaw_rate))
    return deg


LIMITS: tuple[Limit, ...] = (
    Limit("speed_xy", "horizontal speed", "m/s", lambda p: p.max_speed_xy, lambda m: _xy(m.velocity)),
    Limit("speed_up", "climb speed", "m/s", lambda p: p.max_speed_up, lambda m: np.maximum(m.velocity[:, 2], 0.0)),
    Limit("speed_down", "descent speed", "m/s", lambda p: p.max_speed_down,
          lambda m: np.maximum(-m.velocity[:, 2], 0.0)),
    Limit("accel_xy", "horizontal acceleration", "m/s^2", lambda p: p.max_accel_xy, lambda m: _xy(m.acceleration)),
    Limit("accel_up", "upward acceleration", "m/s^2", lambda p: p.max_accel_up,
          lambda m: np.maximum(m.acceleration[:, 2], 0.0)),
    Limit("accel_down", "downward acceleration", "m/s^2", lambda p: p.max_accel_down,
          lambda m: np.maximum(-m.acceleration[:, 2], 0.0)),
    Limit("tilt", "tilt", "deg", lambda p: p.max_tilt_deg, lambda m: m.flat["tilt_deg"]),
    Limit("jerk", "jerk", "m/s^3", lambda p: p.max_jerk, lambda m: np.linalg.norm(m.jerk, axis=1)),
    Limit("thrust_max", "thrust", "", lambda p: p.max_thrust, lambda m: m.flat["thrust"]),
    Limit("thrust_min", "thrust", "", lambda p: p.min_thrust, lambda m: m.flat["thrust"], lower=True),
    Limit("body_rate", "body rate", "deg/s", lambda p: p.max_body_rate_deg, lambda m: m.flat["body_rate_deg"]),
    Limit("yaw_rate", "yaw rate", "deg/s", lambda p: p.max_yaw_rate_deg, _yaw_rate_deg),
)
"""Every limit of a :class:`~optplan.vehicle.VehicleProfile`, in the order messages list them."""

_BY_KEY = {lim.key: lim for lim in LIMITS}


def limit(key: str) -> Limit:
    """The limit named ``key`` (one of :data:`LIMITS`' keys)."""
    return _BY_KEY[key]


def applicable(motion: Motion) -> tuple[Limit, ...]:
    """The limits ``motion`` can be checked against (the yaw rate only where a yaw is given)."""
    return tuple(lim for lim in LIMITS if lim.key != "yaw_rate" or motion.yaw_rate is not None)
