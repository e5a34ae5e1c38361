"""The result of a simulated flight."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

__all__ = ["FlightStatus", "FlightResult"]


class FlightStatus(StrEnum):
    """How a simulated flight ended."""

    OK = "ok"
    COLLISION = "collision: the flown path came closer to an obstacle than the clearance minus the tracking bound"
    POOR_TRACKING = "poor tracking: the vehicle did not follow the trajectory within the stated tracking bound"
    DIVERGED = "diverged: the simulator stopped the flight because the vehicle went out of control"
    NOT_INSTALLED = "rotorpy is not installed: pip install 'optplan[sim]'"


def _empty() -> np.ndarray:
    return np.zeros((0, 3))


@dataclass(frozen=True)
class FlightResult:
    """What a RotorPy flight of a trajectory did.

    Attributes
    ----------
    status : FlightStatus
        How it ended; ``reason`` says it in detail (e.g. which obstacle, when).
    reason : str
        A sentence with the detail of ``status`` (``"ok"`` on success).
    exit : str
        Why the simulation stopped (:class:`optplan.fly.simulators.SimExit`'s text, e.g. ``"complete: hovering at
        the last setpoint"``), ``""`` when it did not run.
    collision : bool
        True when the flown path came closer than ``collision_margin_m`` to an obstacle (exact geometry at the
        flown samples and the segments between them), or RotorPy reported a collision.
    rotorpy_collision : bool
        RotorPy's own collision check stopped the flight (within its ``safety_margin`` of a block, or out of its
        world bounds; the ``casadi`` simulator applies the same check).
    tracking_error_mean_m, tracking_error_max_m : float
        Mean and largest distance between flown and planned positions over the trajectory's duration, m.
    tracking_bound_m : float
        The stated bound on the tracking error the flight is judged with, m.
    collision_margin_m : float
        The distance to obstacles judged as a collision (the scene's clearance minus the bound), m.
    clearance_m : float
        The scene's required clearance, m.
    min_clearance_m : float
        Exact minimum distance of the flown path to any box, m (x-y only for 2-D scenes; negative: inside).
    peak_speed_mps, peak_accel_mps2 : float
        Largest speed and acceleration actually flown, m/s and m/s^2.
    peak_tilt_deg : float
        Largest tilt of the body z axis from the vertical, degrees.
    peak_thrust : float
        Largest collective thrust reached, normalised like PX4 (hover = the profile's ``hover_thrust``).
    peak_body_rate_deg : float
        Largest roll/pitch body rate, deg/s.
    limits_exceeded : tuple of str
        Profile limits the flight went beyond, by their keys in :data:`optplan.limits.LIMITS` (``"tilt"``,
        ``"thrust_max"``, ``"speed_xy"`` ...), for information.
    t : array, shape (n,)
        Simulation times, s.
    flown, planned : array, shape (n, 3)
        Flown and planned positions at ``t``, m, ENU.
    tracking_error : array, shape (n,)
        ``|flown - planned|`` at ``t``, m.
    build_time_s, solve_time_s : float
        Setting the simulation up (vehicle model, world, trajectory wrapper), and running it, s.
    vehicle : str
        Name of the vehicle profile flown.
    model : str
        The RotorPy parameter set the model was scaled from.
    simulator : str
        The simulator that flew it (:data:`optplan.fly.simulators.REGISTRY`).
    """

    status: FlightStatus
    reason: str = ""
    exit: str = ""
    collision: bool = False
    rotorpy_collision: bool = False
    tracking_error_mean_m: float = float("nan")
    tracking_error_max_m: float = float("nan")
    tracking_bound_m: float = float("nan")
    collision_margin_m: float = float("nan")
    clearance_m: float = float("nan")
    min_clearance_m: float = float("nan")
    peak_speed_mps: float = float("nan")
    peak_accel_mps2: float = float("nan")
    peak_tilt_deg: float = float("nan")
    peak_thrust: float = float("nan")
    peak_body_rate_deg: float = float("nan")
    limits_exceeded: tuple[str, ...] = ()
    t: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    flown: np.ndarray = field(default_factory=_empty, repr=False)
    planned: np.ndarray = field(default_factory=_empty, repr=False)
    tracking_error: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    build_time_s: float = 0.0
    solve_time_s: float = 0.0
    vehicle: str = ""
    model: str = ""
    simulator: str = ""

    @property
    def success(self) -> bool:
        """True when the flight kept the clearance minus the bound and tracked within the bound."""
        return self.status is FlightStatus.OK

    def summary(self) -> dict[str, Any]:
        """Machine-readable figures (the ``flight`` entry of ``summary.json``); floats rounded, NaN as ``None``."""

        def num(x: float, digits: int = 4) -> float | None:
            return None if not np.isfinite(x) else round(float(x), digits)

        return {
            "success": self.success, "status": self.status.value, "reason": self.reason, "exit": self.exit,
            "collision": self.collision, "rotorpy_collision": self.rotorpy_collision,
            "tracking_error_mean_m": num(self.tracking_error_mean_m),
            "tracking_error_max_m": num(self.tracking_error_max_m),
            "tracking_bound_m": num(self.tracking_bound_m),
            "min_clearance_m": num(self.min_clearance_m),
            "clearance_m": num(self.clearance_m), "collision_margin_m": num(self.collision_margin_m),
            "peak_speed_mps": num(self.peak_speed_mps), "peak_accel_mps2": num(self.peak_accel_mps2),
            "peak_tilt_deg": num(self.peak_tilt_deg, 2), "peak_thrust": num(self.peak_thrust),
            "peak_body_rate_deg": num(self.peak_body_rate_deg, 2),
            "limits_exceeded": list(self.limits_exceeded),
            "duration_s": num(float(self.t[-1]) if self.t.size else float("nan"), 3),
            "vehicle": self.vehicle, "model": self.model, "simulator": self.simulator,
            "timings_s": {"build": num(self.build_time_s), "solve": num(self.solve_time_s)},
        }
