"""Vehicle profiles: the limits a reference trajectory must keep (PX4 parameters, SI units, degrees by name).

Built-ins (:data:`BUILTIN_VEHICLES`):

``px4-default``
    PX4 multicopter defaults: MPC_XY_VEL_MAX 12, MPC_Z_VEL_MAX_UP 3, MPC_Z_VEL_MAX_DN 1.5, MPC_ACC_HOR_MAX 5,
    MPC_ACC_UP_MAX 4, MPC_ACC_DOWN_MAX 3, MPC_JERK_MAX 8, MPC_TILTMAX_AIR 45, MC_YAWRATE_MAX 200,
    MPC_THR_HOVER 0.5, thrust between MPC_THR_MIN 0.12 and MPC_THR_MAX 1.0. ``max_body_rate_deg`` is 220 deg/s,
    PX4's MC_ROLLRATE_MAX / MC_PITCHRATE_MAX default. Mass 1.5 kg (a typical 450-class frame; only used for
    reporting thrust in newtons).
``intel-aero``
    An Intel Aero RTF (about 1.4 kg, hover thrust 0.5) flown as a survey platform near rock: 3 m/s horizontal,
    1.5 m/s up, 1 m/s down, 2.5 m/s^2 horizontal, 2 m/s^2 up, 1.5 m/s^2 down, jerk 4 m/s^3, tilt 25 deg,
    yaw rate 60 deg/s, body rates 90 deg/s: gentle enough for a steady camera and for a position controller
    that tracks well within its authority.

A custom profile is a mapping (or a YAML file holding one) with every key of :class:`VehicleProfile` except the
optional ``name``, ``min_thrust`` and ``max_thrust``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from apf.plugins import Registry
from apf.scene import load_document
from optplan.errors import InputError

__all__ = ["VehicleProfile", "load_vehicle", "BUILTIN_VEHICLES", "DEFAULT_VEHICLE", "GRAVITY"]

GRAVITY = 9.80665
"""Standard gravity, m/s^2."""
DEFAULT_VEHICLE = "px4-default"
"""Name of the profile used when none is given."""


# the range each limit may take, (low, high, unit): beyond it a profile is a typo, and a limit near zero stretches
# the trajectory without bound
_PLAUSIBLE = {
    "mass": (0.01, 200.0, "kg"),
    **{k: (0.05, 100.0, "m/s") for k in ("max_speed_xy", "max_speed_up", "max_speed_down")},
    **{k: (0.05, 100.0, "m/s^2") for k in ("max_accel_xy", "max_accel_up", "max_accel_down")},
    "max_jerk": (0.05, 10_000.0, "m/s^3"),
    "max_tilt_deg": (1.0, 89.0, "degrees"),
    "max_yaw_rate_deg": (1.0, 3600.0, "deg/s"),
    "max_body_rate_deg": (1.0, 3600.0, "deg/s"),
}


@dataclass(frozen=True)
class VehicleProfile:
    """Limits of a multicopter as PX4 applies them (horizontal and vertical apart)."""

    name: str
    """Profile name."""
    mass: float
    """Take-off mass, kg."""
    hover_thrust: float
    """Collective thrust at hover, normalised 0..1 (PX4 MPC_THR_HOVER)."""
    max_speed_xy: float
    """Horizontal speed limit, m/s (MPC_XY_VEL_MAX)."""
    max_speed_up: float
    """Climb rate limit, m/s (MPC_Z_VEL_MAX_UP)."""
    max_speed_down: float
    """Descent rate limit, m/s, positive (MPC_Z_VEL_MAX_DN)."""
    max_accel_xy: float
    """Horizontal acceleration limit, m/s^2 (MPC_ACC_HOR_MAX)."""
    max_accel_up: float
    """Upward acceleration limit, m/s^2 (MPC_ACC_UP_MAX)."""
    max_accel_down: float
    """Downward acceleration limit, m/s^2, positive (MPC_ACC_DOWN_MAX)."""
    max_jerk: float
    """Jerk limit (Euclidean norm), m/s^3 (MPC_JERK_MAX)."""
    max_tilt_deg: float
    """Tilt limit from the vertical, degrees (MPC_TILTMAX_AIR)."""
    max_yaw_rate_deg: float
    """Yaw rate limit, deg/s (MC_YAWRATE_MAX)."""
    max_body_rate_deg: float
    """Roll/pitch body-rate limit, deg/s (MC_ROLLRATE_MAX)."""
    min_thrust: float = 0.12
    """Lowest collective thrust the trajectory may ask for, normalised 0..1 (MPC_THR_MIN)."""
    max_thrust: float = 1.0
    """Highest collective thrust the trajectory may ask for, normalised 0..1 (MPC_THR_MAX)."""

    def __post_init__(self) -> None:
        source = f"vehicle {self.name!r}"
        for f in fields(self):
            if f.name == "name":
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise InputError(source, f.name, v, "expected a finite number > 0")
        for key in ("hover_thrust", "min_thrust", "max_thrust"):
            if getattr(self, key) > 1:
                raise InputError(source, key, getattr(self, key), "normalised thrust must be in (0, 1]")
        if not self.min_thrust < self.hover_thrust < self.max_thrust:
            raise InputError(source, "hover_thrust", self.hover_thrust,
                             f"must lie between min_thrust {self.min_thrust} and max_thrust {self.max_thrust}")
        if self.max_tilt_deg >= 90:
            raise InputError(source, "max_tilt_deg", self.max_tilt_deg, "expected a tilt below 90 degrees")
        for key, (low, high, unit) in _PLAUSIBLE.items():
            v = getattr(self, key)
            if not low <= v <= high:
                raise InputError(source, key, v, f"outside the range of a multicopter, {low:g}..{high:g} {unit} "
                                 "(a limit near zero would ask for a trajectory that never ends)")

    def to_dict(self) -> dict[str, Any]:
        """The profile as a mapping in the vehicle-file format."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


_REQUIRED = tuple(f.name for f in fields(VehicleProfile) if f.name not in ("name", "min_thrust", "max_thrust"))
_OPTIONAL = ("name", "min_thrust", "max_thrust")

BUILTIN_VEHICLES: Registry[VehicleProfile] = Registry("vehicle", {
    "px4-default": VehicleProfile(
        name="px4-default", mass=1.5, hover_thrust=0.5, max_speed_xy=12.0, max_speed_up=3.0, max_speed_down=1.5,
        max_accel_xy=5.0, max_accel_up=4.0, max_accel_down=3.0, max_jerk=8.0, max_tilt_deg=45.0,
        max_yaw_rate_deg=200.0, max_body_rate_deg=220.0),
    "intel-aero": VehicleProfile(
        name="intel-aero", mass=1.4, hover_thrust=0.5, max_speed_xy=3.0, max_speed_up=1.5, max_speed_down=1.0,
        max_accel_xy=2.5, max_accel_up=2.0, max_accel_down=1.5, max_jerk=4.0, max_tilt_deg=25.0,
        max_yaw_rate_deg=60.0, max_body_rate_deg=90.0),
})
"""The built-in profiles by name, read in any case (see the module docstring for where each number comes from; a
profile of one's own: ``BUILTIN_VEHICLES.register(name, VehicleProfile(...))``, or a YAML file)."""


def load_vehicle(spec: str | Mapping[str, Any] | Path | VehicleProfile | None,
                 source: str = "<vehicle>") -> VehicleProfile:
    """Resolve a vehicle profile.

    Parameters
    ----------
    spec : str, Path, Mapping, VehicleProfile or None
        ``None`` gives ``px4-default``; a built-in name; a path to a YAML file holding a mapping; a mapping with
        every key of :class:`VehicleProfile` (``name``, ``min_thrust``, ``max_thrust`` optional).
    source : str
        Where the spec came from, for messages (a file path replaces it).

    Raises
    ------
    InputError
        Unknown name, unreadable file, unknown or missing keys, non-numeric, non-positive or non-finite
        values; the message names the source, key and value.
    """
    if spec is None:
        return BUILTIN_VEHICLES[DEFAULT_VEHICLE]
    if isinstance(spec, VehicleProfile):
        return spec
    if isinstance(spec, str) and spec in BUILTIN_VEHICLES:
        return BUILTIN_VEHICLES[spec]
    if isinstance(spec, str | Path):
        path = Path(spec)
        if not (isinstance(spec, Path) or path.suffix.lower() in (".yaml", ".yml", ".json") or path.exists()):
            raise InputError(source, "vehicle", str(spec),
                             f"unknown vehicle (built-ins: {', '.join(BUILTIN_VEHICLES)}; or a YAML file)")
        data = load_document(path, fmt="yaml", error=InputError)
        return _from_mapping(data, str(path), default_name=path.stem)
    if isinstance(spec, Mapping):
        return _from_mapping(spec, source, default_name="custom")
    raise InputError(source, "vehicle", spec, "expected a profile name, a YAML file or a mapping")


def _from_mapping(data: Any, source: str, default_name: str) -> VehicleProfile:
    if not isinstance(data, Mapping):
        raise InputError(source, "<top level>", type(data).__name__, "a vehicle profile must be a mapping")
    allowed = set(_REQUIRED) | set(_OPTIONAL)
    unknown = sorted((k for k in data if k not in allowed), key=str)
    if unknown:
        raise InputError(source, str(unknown[0]), data[unknown[0]],
                         f"unknown key in a vehicle profile (allowed: {', '.join(sorted(allowed))})")
    name = data.get("name", default_name)
    if not isinstance(name, str | int | float) or not str(name).isprintable() or len(str(name)) > 200:
        raise InputError(source, "name", name, "expected a name of at most 200 printable characters")
    values: dict[str, Any] = {"name": str(name)}
    for key in _REQUIRED + ("min_thrust", "max_thrust"):
        if key not in data:
            if key in _REQUIRED:
                raise InputError(source, key, None, "is required in a vehicle profile")
            continue
        values[key] = _positive(data[key], source, key)
    try:
        return VehicleProfile(**values)
    except InputError as e:
        raise InputError(source, e.key, e.value, e.problem) from e


def _positive(value: Any, source: str, key: str) -> float:
    """A finite number > 0 as a float (an integer beyond the float range is not finite)."""
    try:
        x = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else math.nan
    except OverflowError:
        x = math.inf
    if not math.isfinite(x) or x <= 0:
        raise InputError(source, key, value, "expected a finite number > 0")
    return x
