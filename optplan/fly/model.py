"""What RotorPy is given: a vehicle model from a profile, a world from a scene, a trajectory it can follow.

Vehicle model (:func:`rotorpy_params`)
    RotorPy's own parameter set (``hummingbird_params``, 0.5 kg, or ``crazyflie_params``, 30 g) scaled to the
    profile's mass as a dynamically similar vehicle: with ``r = mass / base mass`` and ``s = r ** (1/3)``,
    lengths (rotor positions, the yaw-moment arm ``k_m / k_eta``) scale by ``s``, inertia by ``r s^2``, and
    every force coefficient (``k_eta``, frame drag ``c_D*``, rotor drag ``k_d``, ``k_z``, ``k_h``, ``k_flap``
    times ``s``) by ``r``, so at the same rotor speed every force per unit weight is the base vehicle's.
    From the profile: ``mass``, and the thrust range: the rotor speed limits are set so that the collective
    thrust spans ``mass g min_thrust / hover_thrust`` .. ``mass g max_thrust / hover_thrust`` (PX4's
    normalised thrust taken as proportional to force, hover at ``hover_thrust``). From RotorPy: the shape of the
    inertia, motor time constant ``tau_m``, rotor layout and the attitude gains. The profile's tilt, speed,
    acceleration and rate limits are not actuator limits in RotorPy: the flight reports what was reached
    against them.
World (:func:`rotorpy_world`)
    Each obstacle's blocks (boxes inside it, :meth:`apf.obstacles.base.Obstacle.blocks`) as RotorPy blocks; 2-D
    scenes extrude every block from the ground (z = 0) to
    ``altitude + extrude_height_m``. The world's bounds are the scene's grown by ``bounds_margin_m``.
Trajectory (:class:`RotorpyTrajectory`)
    The setpoints PX4 is sent (positions, velocity and acceleration feed-forward, yaw and yaw rate), interpolated,
    under RotorPy's interface ``update(t)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from apf import Scene
from optplan.errors import InputError, OptplanError
from optplan.fly.settings import BASE_MODELS, FlightSettings
from optplan.vehicle import VehicleProfile

__all__ = ["RotorpyTrajectory", "rotorpy_params", "rotorpy_world", "RotorpyMissing", "import_rotorpy"]

INSTALL_HINT = "pip install 'optplan[sim]'"


class RotorpyMissing(OptplanError, ImportError):
    """RotorPy (the ``sim`` extra) cannot be imported."""


def import_rotorpy() -> Any:
    """Import and return the :mod:`rotorpy` package, or raise :class:`RotorpyMissing` with the install hint."""
    try:
        import rotorpy
        import rotorpy.controllers.quadrotor_control
        import rotorpy.environments
        import rotorpy.vehicles.multirotor
        import rotorpy.world
    except ImportError as e:
        raise RotorpyMissing(f"rotorpy is not installed ({e}): {INSTALL_HINT}") from e
    return rotorpy


def _base_params(base: str) -> dict[str, Any]:
    if base not in BASE_MODELS:
        raise InputError("rotorpy_params", "base", base, f"expected one of {', '.join(BASE_MODELS)}")
    import importlib

    try:
        module = importlib.import_module(f"rotorpy.vehicles.{base}_params")
    except ImportError as e:
        raise RotorpyMissing(f"rotorpy is not installed ({e}): {INSTALL_HINT}") from e
    return dict(module.quad_params)


def rotorpy_params(vehicle: VehicleProfile, base: str = "hummingbird") -> dict[str, Any]:
    """RotorPy ``quad_params`` for a vehicle profile (see the module notes for what comes from where).

    Parameters
    ----------
    vehicle : VehicleProfile
        Gives the mass and the thrust range (``min_thrust``, ``hover_thrust``, ``max_thrust``).
    base : str
        RotorPy parameter set to scale: ``"hummingbird"`` or ``"crazyflie"``.

    Returns
    -------
    dict
        A fresh parameter dictionary for ``Multirotor`` and ``SE3Control``.
    """
    p = _base_params(base)
    r = vehicle.mass / p["mass"]
    s = r ** (1.0 / 3.0)
    p["mass"] = vehicle.mass
    for key in ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz"):
        p[key] = p[key] * r * s * s
    p["rotor_pos"] = {k: np.asarray(v, dtype=float) * s for k, v in p["rotor_pos"].items()}
    if "rotor_radius" in p:
        p["rotor_radius"] = p["rotor_radius"] * s
    for key in ("c_Dx", "c_Dy", "c_Dz", "k_d", "k_z", "k_h"):
        if key in p:
            p[key] = p[key] * r
    if "k_flap" in p:
        p["k_flap"] = p["k_flap"] * r * s
    p["k_eta"] = p["k_eta"] * r
    p["k_m"] = p["k_m"] * r * s
    g = 9.81  # RotorPy's own gravity
    n = p["num_rotors"]
    hover_force = vehicle.mass * g / n
    p["rotor_speed_min"] = math.sqrt(hover_force * vehicle.min_thrust / vehicle.hover_thrust / p["k_eta"])
    p["rotor_speed_max"] = math.sqrt(hover_force * vehicle.max_thrust / vehicle.hover_thrust / p["k_eta"])
    p["motor_noise_std"] = 0.0
    return p


def hover_rotor_speed(params: dict[str, Any]) -> float:
    """Rotor speed at hover, rad/s."""
    return math.sqrt(params["mass"] * 9.81 / params["num_rotors"] / params["k_eta"])


def hover_state(reference: RotorpyTrajectory, params: dict[str, Any]) -> np.ndarray:
    """A hover at the first setpoint, with its velocity and yaw: ``x, v, q (x y z w), w, rotor speeds`` (17,)."""
    start = reference.update(0.0)
    half_yaw = 0.5 * float(start["yaw"])
    q = [0.0, 0.0, math.sin(half_yaw), math.cos(half_yaw)]
    return np.concatenate([start["x"], start["x_dot"], q, np.zeros(3),
                           np.full(int(params["num_rotors"]), hover_rotor_speed(params))])


def world_dict(scene: Scene, settings: FlightSettings | None = None) -> dict[str, Any]:
    """The RotorPy world map of a scene: ``{"bounds": {"extents": [...]}, "blocks": [{"extents": ...}]}``."""
    settings = settings or FlightSettings()
    m = settings.bounds_margin_m
    if scene.dimension == 3:
        lo_b, hi_b = scene.bounds_min, scene.bounds_max
        blocks = [block for o in scene.obstacles for block in o.blocks()]
    else:
        top = scene.altitude + settings.extrude_height_m
        lo_b = np.array([scene.bounds_min[0], scene.bounds_min[1], min(0.0, scene.altitude)])
        hi_b = np.array([scene.bounds_max[0], scene.bounds_max[1], top])
        blocks = [(np.array([lo[0], lo[1], 0.0]), np.array([hi[0], hi[1], top]))
                  for o in scene.obstacles for lo, hi in o.blocks()]

    def extents(lo: np.ndarray, hi: np.ndarray) -> list[float]:
        return [float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2])]

    return {"bounds": {"extents": extents(lo_b - m, hi_b + m)},
            "blocks": [{"extents": extents(lo, hi), "color": [1, 0, 0]} for lo, hi in blocks]}


def rotorpy_world(scene: Scene, settings: FlightSettings | None = None) -> Any:
    """A RotorPy ``World`` holding the scene's boxes (2-D scenes extruded; see the module notes)."""
    import_rotorpy()
    from rotorpy.world import World

    return World(world_dict(scene, settings))


class RotorpyTrajectory:
    """Setpoints, as PX4 is sent them, under RotorPy's trajectory interface.

    ``update(t)`` gives the flat outputs ``x, x_dot, x_ddot, x_dddot, x_ddddot`` (shape (3,), ENU, SI) of the quintic
    Hermite interpolant of the setpoints: on each step the polynomial of degree 5 whose position, velocity and
    acceleration are the two samples' (``p``, ``v``, ``a``), so at every sample the flight is given exactly the
    position, velocity and acceleration feed-forward PX4 receives (C2 between samples; jerk and snap are its
    derivatives). ``yaw, yaw_dot, yaw_ddot`` (rad, rad/s, rad/s^2) are the cubic Hermite spline through the
    setpoints' ``yaw`` (unwrapped) with their ``yaw_rate`` as its slopes. Before 0 and after the end the
    trajectory holds its end state (RotorPy asks for ``t = inf`` to find the end).

    Parameters
    ----------
    setpoints : optplan.setpoints.Setpoints
        What is flown (a folder's ``setpoints.csv``, or a trajectory sampled by
        :func:`optplan.setpoints.sample_setpoints`), at least two samples.
    """

    def __init__(self, setpoints: Any):
        from scipy.interpolate import CubicHermiteSpline

        from optplan.setpoints import Setpoints

        if not isinstance(setpoints, Setpoints) or len(setpoints) < 2:
            raise InputError("RotorpyTrajectory", "setpoints", type(setpoints).__name__,
                             "expected the Setpoints to fly (optplan.setpoints.Setpoints, at least two samples)")
        self.setpoints = setpoints
        self.duration = setpoints.duration
        t, p, v, a = setpoints.t, setpoints.position, setpoints.velocity, setpoints.acceleration
        h = np.diff(t)[:, None, None]
        dp, v0, v1, a0, a1 = (p[1:] - p[:-1])[:, None], v[:-1, None], v[1:, None], a[:-1, None], a[1:, None]
        hv0, hv1, ha0, ha1 = h * v0, h * v1, h * h * a0, h * h * a1
        # coefficients of tau^0..5, tau = (t - t_k) / h_k, shape (n - 1, 6, 3)
        self._coeffs = np.concatenate([
            p[:-1, None], hv0, 0.5 * ha0,
            10 * dp - 6 * hv0 - 4 * hv1 - 1.5 * ha0 + 0.5 * ha1,
            -15 * dp + 8 * hv0 + 7 * hv1 + 1.5 * ha0 - ha1,
            6 * dp - 3 * hv0 - 3 * hv1 - 0.5 * ha0 + 0.5 * ha1], axis=1)
        self._spline = CubicHermiteSpline(t, np.unwrap(setpoints.yaw), setpoints.yaw_rate)

    def evaluate(self, t: Any, order: int = 0) -> np.ndarray:
        """Derivative ``order`` (0..5) of the interpolated position at times ``t`` (clipped to the setpoints'
        span), shape (n, 3), ENU, SI."""
        sp = self.setpoints
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        k = np.clip(np.searchsorted(sp.t, t, side="right") - 1, 0, len(sp) - 2)
        h = sp.t[k + 1] - sp.t[k]
        tau = (t - sp.t[k]) / h
        out = np.zeros((len(t), 3))
        for m in range(order, 6):
            factor = math.perm(m, order)
            out += (factor * tau ** (m - order) / h ** order)[:, None] * self._coeffs[k, m]
        return out

    def yaw(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Yaw, yaw rate and yaw acceleration at times ``t`` (clipped to the setpoints' span), each shape (n,)."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        return self._spline(t), self._spline(t, 1), self._spline(t, 2)

    def update(self, t: float) -> dict[str, Any]:
        """RotorPy's flat outputs at time ``t``, seconds (``inf`` gives the end state)."""
        t = float(min(max(t, 0.0), self.duration))
        names = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")
        out: dict[str, Any] = {name: self.evaluate(t, k)[0] for k, name in enumerate(names)}
        yaw, yaw_dot, yaw_ddot = self.yaw(t)
        out.update(yaw=float(yaw[0]), yaw_dot=float(yaw_dot[0]), yaw_ddot=float(yaw_ddot[0]))
        return out
