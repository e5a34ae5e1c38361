"""Settings of a simulated flight (:func:`optplan.fly.fly`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from optplan.errors import InputError

__all__ = ["FlightSettings", "BASE_MODELS"]

BASE_MODELS: tuple[str, ...] = ("hummingbird", "crazyflie")
"""RotorPy parameter sets a vehicle model can be scaled from."""


@dataclass(frozen=True)
class FlightSettings:
    """How a trajectory is flown (RotorPy's vehicle model and controller) and how the flight is judged.

    The acceptance of a flight (issue 8): the flown path keeps at least ``clearance - tracking_bound_m`` from
    every obstacle (exact geometry), the tracking error never exceeds ``tracking_bound_m`` and its mean stays
    below ``max_mean_tracking_error_m``.
    """

    tracking_bound_m: float = 0.10
    """Stated bound on the position tracking error, m: the largest distance from the planned position the
    flight may have. The flown path is judged against the scene's clearance minus this bound. It is a property of
    the simulated controller (RotorPy's ``SE3Control``, default gains, drag off): the setpoints optplan marks
    feasible, their yaw included, stay within about 0.06 m on the shipped scenes and RotorPy worlds
    (``comparisons/results/flight.md``), so the default leaves a margin of more than 1.5."""
    max_mean_tracking_error_m: float = 0.10
    """Largest acceptable mean tracking error over the trajectory's duration, m."""
    collision_margin_m: float | None = None
    """Distance to an obstacle below which the flown path counts as a collision, m; ``None``: the scene's
    clearance minus ``tracking_bound_m`` (never below 0). It is also RotorPy's ``safety_margin``, so RotorPy's
    own collision check stops the flight at the same distance."""
    simulator: str = "casadi"
    """Which simulator flies it (:data:`optplan.fly.simulators.REGISTRY`): ``"casadi"``, RotorPy's model and
    ``SE3Control`` written in CasADi and rolled out at once (hundreds of times faster than real time), or
    ``"rotorpy"``, RotorPy's own loop (about real time); the two agree within micrometres."""
    sim_rate_hz: float = 100.0
    """Rate of the simulation and control loop, Hz."""
    settle_time_s: float = 2.0
    """Extra flight time after the trajectory's end to come to a hover at its end point, s."""
    base_model: Literal["hummingbird", "crazyflie"] = "hummingbird"
    """RotorPy parameter set the vehicle model is scaled from (see :func:`optplan.fly.rotorpy_params`)."""
    aero: bool = False
    """Let RotorPy compute the frame and rotor drag forces. Off by default: RotorPy's ``SE3Control`` has no
    integral action and no drag feed-forward, so with drag on it lags by about ``drag / kp_pos`` (about 0.1 m at
    3 m/s with the scaled hummingbird's rotor drag), an error PX4's velocity integrator removes in flight; the
    default judges the trajectory, not the missing integrator. Turn it on to see the flight with drag."""
    bounds_margin_m: float = 1.0
    """How much RotorPy's world bounds extend beyond the scene's bounds, m (RotorPy counts leaving them as a
    collision)."""
    extrude_height_m: float = 10.0
    """2-D scenes: height above the flight altitude up to which the obstacles are extruded from the ground, m."""

    def __post_init__(self) -> None:
        src = "flight settings"
        positive = ("tracking_bound_m", "max_mean_tracking_error_m", "sim_rate_hz", "extrude_height_m")
        for key in positive:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise InputError(src, key, v, "expected a finite number > 0")
        for key in ("settle_time_s", "bounds_margin_m"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise InputError(src, key, v, "expected a finite number >= 0")
        if self.collision_margin_m is not None:
            v = self.collision_margin_m
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise InputError(src, "collision_margin_m", v, "expected a finite distance >= 0 m, or None")
        from optplan.fly.simulators import REGISTRY

        name = REGISTRY.resolve(self.simulator, lambda problem: InputError(src, "simulator", self.simulator, problem))
        object.__setattr__(self, "simulator", name)
        if self.base_model not in BASE_MODELS:
            raise InputError(src, "base_model", self.base_model, f"expected one of {', '.join(BASE_MODELS)}")
        if self.sim_rate_hz < 50:
            raise InputError(src, "sim_rate_hz", self.sim_rate_hz, "expected at least 50 Hz for a stable SE(3) loop")
