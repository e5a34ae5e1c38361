"""Setpoints sampled in time from a trajectory, with a yaw profile.

Everything here is ENU (x east, y north, z up), SI units, yaw in radians from east, counter-clockwise; the
conversion to PX4's NED frame happens only in :mod:`optplan.setpoints.frames`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from apf.plugins import canonical
from optplan.errors import InputError
from optplan.setpoints.frames import wrap_angle
from optplan.vehicle import load_vehicle

__all__ = ["Setpoints", "YawSettings", "sample_setpoints"]

log = logging.getLogger(__name__)

YawMode = Literal["fixed", "velocity", "look-at"]
YAW_MODES: tuple[str, ...] = ("fixed", "velocity", "look-at")

MIN_RATE_HZ = 2.0
"""Setpoint rates must be above this, Hz: PX4 leaves OFFBOARD when setpoints come slower than 2 Hz."""
MAX_RATE_HZ = 1000.0
"""Highest setpoint rate, Hz: beyond any autopilot's position loop."""
MAX_SAMPLES = 1_000_000
"""Most setpoints one trajectory is sampled into (5.5 h at 50 Hz): bounded memory whatever the rate."""

DEFAULT_YAW_RATE_DEG_S = 45.0
"""Default yaw-rate limit of the heading profile, deg/s (capped by the vehicle's ``max_yaw_rate_deg``): a gentle
camera pan, of the order PX4 itself allows the heading in its auto modes (``MPC_YAWRAUTO_MAX``)."""
DEFAULT_YAW_ACCEL_DEG_S2 = 60.0
"""Default yaw-acceleration limit of the heading profile, deg/s² (PX4's ``MPC_YAWRAUTO_ACC`` is of this order)."""

# horizontal distance (m) below which a heading is undefined and the neighbouring one is held: the look-at target
# right above or below, or the chord ahead of the last move
_MIN_BEARING_DISTANCE_M = 0.05


@dataclass(frozen=True)
class YawSettings:
    """How the heading is chosen along the trajectory.

    The yaw is the heading closest to what the mode asks for (:func:`desired_yaw`) within the rate limit and
    the acceleration limit, at rest at both ends (:func:`yaw_profile`): both limits hold sample by sample, the yaw
    is continuous, and ``yaw_rate`` is its derivative.
    """

    mode: YawMode = "velocity"
    """``"fixed"``: constant ``fixed_yaw_rad``; ``"velocity"``: the direction of travel ``look_ahead_m`` ahead
    along the horizontal path (so the heading depends on where the vehicle is on the path, not on how fast it
    goes: where it slows down or stops the heading holds, and it turns into a corner before reaching it);
    ``"look-at"``: towards ``target`` (e.g. a camera on an outcrop face), held while right above or below it."""
    fixed_yaw_rad: float = 0.0
    """Heading for ``"fixed"``, and for ``"velocity"`` when the vehicle never moves horizontally, rad (ENU: from
    east, counter-clockwise)."""
    target: tuple[float, ...] | None = None
    """Point to look at for ``"look-at"``: ``(x, y)`` or ``(x, y, z)``, m, ENU (only x and y set the heading)."""
    look_ahead_m: float = 1.0
    """``"velocity"``: horizontal path distance ahead whose direction sets the heading, m."""
    max_yaw_rate_rad_s: float | None = None
    """Yaw-rate limit, rad/s; ``None``: :data:`DEFAULT_YAW_RATE_DEG_S`, capped by the vehicle's
    ``max_yaw_rate_deg``."""
    max_yaw_accel_rad_s2: float = math.radians(DEFAULT_YAW_ACCEL_DEG_S2)
    """Yaw-acceleration limit, rad/s²."""

    def __post_init__(self) -> None:
        src = "yaw settings"
        object.__setattr__(self, "mode", canonical(self.mode, YAW_MODES))
        if self.mode not in YAW_MODES:
            raise InputError(src, "mode", self.mode, f"expected one of {', '.join(YAW_MODES)}")
        for key, low in (("fixed_yaw_rad", None), ("look_ahead_m", 0.0), ("max_yaw_rate_rad_s", 0.0),
                         ("max_yaw_accel_rad_s2", 0.0)):
            v = getattr(self, key)
            if v is None and key == "max_yaw_rate_rad_s":
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or (
                    low is not None and v <= low):
                raise InputError(src, key, v, "must be a finite number" + (" > 0" if low is not None else ""))
        if self.target is not None:
            tgt = tuple(float(v) for v in self.target)
            if len(tgt) not in (2, 3) or not all(math.isfinite(v) for v in tgt):
                raise InputError(src, "target", self.target, "expected 2 or 3 finite coordinates (x, y[, z]) in m")
            object.__setattr__(self, "target", tgt)
        if self.mode == "look-at" and self.target is None:
            raise InputError(src, "target", None, "look-at yaw needs a target point (x, y[, z]), e.g. --look-at 5,8,2")

    def rate_limit(self, vehicle: Any) -> float:
        """The yaw-rate limit in force for ``vehicle`` (a :class:`~optplan.vehicle.VehicleProfile`), rad/s."""
        cap = math.radians(float(vehicle.max_yaw_rate_deg))
        return min(self.max_yaw_rate_rad_s if self.max_yaw_rate_rad_s is not None
                   else math.radians(DEFAULT_YAW_RATE_DEG_S), cap)

    def summary(self, vehicle: Any) -> dict[str, Any]:
        """What ``summary.json`` records of the yaw (mode, look-at point, limits in force)."""
        return {"mode": self.mode, "look_at": list(self.target) if self.target else None,
                "fixed_yaw_rad": self.fixed_yaw_rad, "look_ahead_m": self.look_ahead_m,
                "max_yaw_rate_rad_s": self.rate_limit(vehicle), "max_yaw_accel_rad_s2": self.max_yaw_accel_rad_s2}


def _array(value: object, shape_tail: tuple[int, ...], n: int | None, name: str) -> np.ndarray:
    """A read-only float copy of ``value``, of shape ``(n, *shape_tail)``, every entry a finite number; an
    :class:`InputError` naming the field and what is wrong otherwise (strings, ragged lists, ``None``, a wrong
    shape, NaN or infinity)."""
    want = f"({n if n is not None else 'n'}{''.join(', ' + str(s) for s in shape_tail)})"
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as e:        # ragged nesting
        raise InputError("setpoints", name, value, f"expected an array of numbers of shape {want} ({e})") from None
    if raw.dtype.kind not in "iuf":
        raise InputError("setpoints", name, value, f"expected numbers (SI units) of shape {want}, got numpy dtype "
                                                   f"{raw.dtype}")
    a = raw.astype(float)
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail or (n is not None and a.shape[0] != n):
        raise InputError("setpoints", name, a.shape, f"expected an array of shape {want}")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a.reshape(len(a), -1)))[0, 0])
        raise InputError("setpoints", name, a[k].tolist(), f"non-finite value at sample {k}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Setpoints:
    """Setpoints sampled in time, ENU, SI units.

    Arrays are read-only float copies. ``vehicle`` is the profile the setpoints were sampled for (used by the
    writers to check the limits when no other profile is given), or ``None``.

    Raises
    ------
    InputError
        Naming the field, when an array is not numbers (strings, ``None``, ragged lists), has another shape than
        ``(n,)`` or ``(n, 3)``, holds NaN or infinity, when the times do not increase strictly, or when ``rate_hz``
        is not a number in (0, :data:`MAX_RATE_HZ`] Hz.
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

    def __post_init__(self) -> None:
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
        r = self.rate_hz
        if isinstance(r, bool) or not isinstance(r, int | float | np.integer | np.floating) or not math.isfinite(r) \
                or not 0 < r <= MAX_RATE_HZ:
            raise InputError("setpoints", "rate_hz", r, f"must be a rate > 0 and at most {MAX_RATE_HZ:g} Hz")
        object.__setattr__(self, "rate_hz", float(r))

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


def _fill(heading: np.ndarray, valid: np.ndarray, fallback: float) -> np.ndarray:
    """Replace invalid headings by the previous valid one (the first valid one before it; ``fallback`` when none
    is valid)."""
    if not valid.any():
        return np.full_like(heading, fallback)
    prev = np.maximum.accumulate(np.where(valid, np.arange(len(heading)), -1))
    prev[prev < 0] = int(np.argmax(valid))
    return heading[prev]


def _ahead(xy: np.ndarray, distance_m: float) -> np.ndarray:
    """For each point of the polyline ``xy`` (n, 2), the point ``distance_m`` further along it (its end when less
    remains)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    s_unique, first = np.unique(s, return_index=True)      # stops repeat a path distance
    along = np.minimum(s + distance_m, s[-1])
    return np.column_stack([np.interp(along, s_unique, xy[first, k]) for k in range(2)])


def desired_yaw(settings: YawSettings, position: np.ndarray) -> np.ndarray:
    """The heading each yaw mode asks for at each sample, unwrapped (continuous), rad, ENU; before any limit."""
    n = len(position)
    fallback = float(wrap_angle(settings.fixed_yaw_rad))
    if settings.mode == "fixed":
        return np.full(n, fallback)
    xy = position[:, :2]
    if settings.mode == "velocity":
        vec = _ahead(xy, settings.look_ahead_m) - xy
    else:  # look-at
        assert settings.target is not None   # YawSettings refuses a look-at without a target
        vec = np.asarray(settings.target[:2]) - xy
    valid = np.hypot(vec[:, 0], vec[:, 1]) >= _MIN_BEARING_DISTANCE_M
    return np.unwrap(_fill(np.arctan2(vec[:, 1], vec[:, 0]), valid, fallback))


# weight of the yaw acceleration against the heading error in the yaw profile, s^4 (a little smoothness)
_YAW_ACCEL_WEIGHT_S4 = 0.01
# the limits are imposed this much tighter in the QP, so that its solver tolerance never breaks them
_YAW_LIMIT_MARGIN = 1e-5


def yaw_profile(t: np.ndarray, desired: np.ndarray, max_rate: float, max_accel: float) -> tuple[np.ndarray,
                                                                                                np.ndarray]:
    """The yaw closest to ``desired`` that a multicopter can follow: rate- and acceleration-limited, at rest at
    both ends.

    Solves the quadratic program over the samples ``y_k`` (rad, unwrapped), with ``w_k = (y_{k+1} - y_k) /
    dt_k`` the step rates and ``alpha_k = (w_k - w_{k-1}) / ((dt_{k-1} + dt_k) / 2)`` the accelerations::

        minimise    sum_k (y_k - desired_k)^2  +  0.01 s^4 * sum_k alpha_k^2
        subject to  |w_k| <= max_rate,  |alpha_k| <= max_accel,  w_0 = w_last = 0

    (the constant heading is feasible, so it always has a solution), with Clarabel's interior point method: about
    a dozen iterations whatever the length (a 270 s flight's 13,467 samples in 0.3 s, where OSQP took 3,450
    iterations and 1.7 s to reach the same objective). The rate is then the derivative
    of the samples (:func:`numpy.gradient`: central differences, one-sided at the ends, hence 0 there).

    Returns
    -------
    yaw, yaw_rate : numpy.ndarray
        Unwrapped yaw (rad) and yaw rate (rad/s), shape ``(n,)``.
    """
    import clarabel
    import scipy.sparse as sp

    n = len(t)
    if n < 3 or np.ptp(desired) < 1e-6:        # nothing to turn (or no room to): hold
        return np.full(n, desired[0]), np.zeros(n)
    dt = np.diff(t)
    D1 = sp.diags([-1.0 / dt, 1.0 / dt], [0, 1], shape=(n - 1, n))
    D2 = sp.diags(2.0 / (dt[:-1] + dt[1:])) @ sp.diags([-np.ones(n - 2), np.ones(n - 2)], [0, 1],
                                                      shape=(n - 2, n - 1)) @ D1
    P = 2.0 * (sp.identity(n) + _YAW_ACCEL_WEIGHT_S4 * (D2.T @ D2))
    rate = np.full(n - 1, max_rate * (1.0 - _YAW_LIMIT_MARGIN))
    rate[[0, -1]] = 0.0
    accel = np.full(n - 2, max_accel * (1.0 - _YAW_LIMIT_MARGIN))
    D = sp.vstack([D1, D2], format="csc")
    bound = np.concatenate([rate, accel])                 # -bound <= D y <= bound as D y <= bound, -D y <= bound
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solution = clarabel.DefaultSolver(sp.triu(P, format="csc"), -2.0 * desired, sp.vstack([D, -D], format="csc"),
                                      np.concatenate([bound, bound]), [clarabel.NonnegativeConeT(2 * len(bound))],
                                      settings).solve()
    y = np.asarray(solution.x, dtype=float)
    if solution.status != clarabel.SolverStatus.Solved or y.shape != (n,) or not np.all(np.isfinite(y)):
        log.warning("yaw profile QP: %s; holding the first heading", solution.status)   # convex, feasible: never
        y = np.full(n, desired[0])
    return y, np.gradient(y, t)


class _Sampled(Protocol):
    """What :func:`sample_setpoints` samples: a duration in s and ``evaluate(t, order) -> (n, 3)`` (ENU, SI)."""

    @property
    def duration(self) -> float: ...

    def evaluate(self, t: np.ndarray, order: int) -> np.ndarray: ...


def sample_setpoints(trajectory: _Sampled, rate_hz: float = 50.0, yaw: YawSettings = YawSettings(),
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
        The yaw mode and its limits (see :class:`YawSettings`).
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
    if duration * rate_hz > MAX_SAMPLES:
        raise InputError("sample_setpoints", "rate_hz", rate_hz, f"{duration:.1f} s at {rate_hz:g} Hz would be more "
                         f"than {MAX_SAMPLES:,} setpoints: lower the rate (50 Hz is usual)")
    profile = load_vehicle(vehicle)
    max_rate = yaw.rate_limit(profile)
    t = sample_times(duration, float(rate_hz))
    p, v, a, j = (np.asarray(trajectory.evaluate(t, order=k), dtype=float) for k in range(4))
    heading, heading_rate = yaw_profile(t, desired_yaw(yaw, p), max_rate, yaw.max_yaw_accel_rad_s2)
    log.debug("sampled %d setpoints over %.3f s at %g Hz, yaw %s (limit %.3f rad/s)", len(t), duration, rate_hz,
              yaw.mode, max_rate)
    return Setpoints(t=t, position=p, velocity=v, acceleration=a, jerk=j, yaw=wrap_angle(heading),
                     yaw_rate=heading_rate, rate_hz=float(rate_hz), vehicle=profile)
