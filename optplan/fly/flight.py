"""Fly setpoints in RotorPy's vehicle model under its SE(3) geometric controller and judge the flight by exact
geometry."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from apf import Scene
from optplan.errors import InputError
from optplan.fly.model import RotorpyTrajectory, hover_state, rotorpy_params, world_dict
from optplan.fly.result import FlightResult, FlightStatus
from optplan.fly.settings import FlightSettings
from optplan.fly.simulators import REGISTRY as SIMULATORS
from optplan.fly.simulators import SimExit, SimProblem, SimRun
from optplan.limits import limit
from optplan.setpoints import Setpoints, YawSettings, sample_setpoints
from optplan.trajectory import Trajectory
from optplan.vehicle import DEFAULT_VEHICLE, VehicleProfile, load_vehicle

__all__ = ["fly"]

log = logging.getLogger(__name__)

# relative tolerance before a reached value counts as beyond a profile limit (informational)
_LIMIT_TOLERANCE = 0.05


@dataclass(frozen=True)
class _Setup:
    """What a flight was set up with, for judging it (:func:`_judge`).

    Attributes
    ----------
    reference : RotorpyTrajectory
        What is flown: the setpoints, interpolated (3-D ENU, m, s).
    scene : apf.Scene
        The obstacles and the clearance.
    profile : VehicleProfile
        The vehicle flown: its mass and hover thrust, and the limits the peaks reached are compared with.
    params : dict
        RotorPy's parameter set of the vehicle (:func:`optplan.fly.rotorpy_params`).
    settings : FlightSettings
    margin : float
        The collision margin, m: a flown path closer than this to an obstacle is a collision.
    common : dict
        The figures every :class:`FlightResult` of this flight carries (bound, margin, clearance, vehicle, model).
    """

    reference: RotorpyTrajectory
    scene: Scene
    profile: VehicleProfile
    params: dict[str, Any]
    settings: FlightSettings
    margin: float
    common: dict[str, Any]


def _resolve_vehicle(vehicle: VehicleProfile | str | Mapping[str, Any] | None, scene: Scene) -> VehicleProfile:
    if isinstance(vehicle, VehicleProfile):
        return vehicle
    if vehicle is None:
        vehicle = scene.vehicle if scene.vehicle is not None else DEFAULT_VEHICLE
    return load_vehicle(vehicle)


def _to_fly(trajectory: Trajectory | Setpoints | None, setpoints: Setpoints | None,
            profile: VehicleProfile) -> Setpoints:
    """The setpoints a flight flies: ``setpoints``, else ``trajectory`` if it is setpoints, else the trajectory
    sampled as ``optplan plan`` samples it by default."""
    if setpoints is None and isinstance(trajectory, Setpoints):
        setpoints = trajectory
    if setpoints is not None:
        if not isinstance(setpoints, Setpoints) or len(setpoints) < 2:
            raise InputError("fly", "setpoints", type(setpoints).__name__,
                             "expected optplan.setpoints.Setpoints (at least two samples) or None")
        return setpoints
    if not isinstance(trajectory, Trajectory):
        raise InputError("fly", "trajectory", type(trajectory).__name__,
                         "expected an optplan.trajectory.Trajectory or optplan.setpoints.Setpoints")
    return sample_setpoints(trajectory, 50.0, YawSettings(), profile)


def fly(trajectory: Trajectory | Setpoints | None, scene: Scene, vehicle: VehicleProfile | str | None = None,
        settings: FlightSettings | None = None, *, setpoints: Setpoints | None = None) -> FlightResult:
    """Fly setpoints among the scene's obstacles, as PX4 is sent them, in RotorPy's vehicle model under its
    ``SE3Control``, and report how it went.

    What is flown is always setpoints: ``setpoints`` when given (a folder's ``setpoints.csv``: what ``optplan
    stream`` sends), else ``trajectory`` sampled as ``optplan plan`` samples it by default. They are interpolated
    (:class:`optplan.fly.RotorpyTrajectory`: at every sample their position, velocity, acceleration, yaw and yaw
    rate exactly) and given to ``SE3Control`` as feed-forward. The vehicle model is RotorPy's parameter set
    scaled to the profile (mass, thrust range; see :func:`optplan.fly.rotorpy_params`), simulated at
    ``settings.sim_rate_hz`` from a hover at the first setpoint until it hovers at the last (at most
    ``settle_time_s`` after the setpoints' duration) by ``settings.simulator`` (:mod:`optplan.fly.simulators`:
    the model in CasADi by default, RotorPy's own loop with ``"rotorpy"``).

    The flight is judged on the flown positions: the tracking error ``|x_flown(t) - x_setpoint(t)|`` over the
    setpoints' duration, and the exact minimum distance of the flown polyline to the boxes (x-y only for 2-D
    scenes) against the collision margin ``clearance - tracking_bound_m``. It succeeds when the simulator kept the
    vehicle under control, nothing came closer than the margin, the tracking error stayed within
    ``tracking_bound_m`` and its mean below ``max_mean_tracking_error_m``.

    Parameters
    ----------
    trajectory : Trajectory or Setpoints or None
        The trajectory to sample and fly (3-D ENU; 2-D scenes are flown at their altitude) when no ``setpoints``
        are given, or the setpoints themselves; ignored when ``setpoints`` are given.
    scene : apf.Scene
        The obstacles, the clearance, and the bounds.
    vehicle : VehicleProfile or str, optional
        A profile or a profile name / YAML file; default the scene's, else ``px4-default``.
    settings : FlightSettings, optional
    setpoints : Setpoints, optional
        What PX4 is sent, flown as they are (positions, feed-forward, yaw), so the flight is judged on the reference
        the autopilot receives.

    Returns
    -------
    FlightResult
        Status ``NOT_INSTALLED`` (and no figures) when RotorPy cannot be imported.
    """
    if not isinstance(scene, Scene):
        raise InputError("fly", "scene", type(scene).__name__, "expected an apf.Scene (apf.load_scene(path))")
    if settings is None:
        settings = FlightSettings()
    elif not isinstance(settings, FlightSettings):
        raise InputError("fly", "settings", type(settings).__name__, "expected FlightSettings or None")
    profile = _resolve_vehicle(vehicle, scene)
    setpoints = _to_fly(trajectory, setpoints, profile)
    bound = settings.tracking_bound_m
    margin = (max(scene.clearance - bound, 0.0) if settings.collision_margin_m is None
              else settings.collision_margin_m)
    common: dict[str, Any] = dict(tracking_bound_m=bound, collision_margin_m=margin, clearance_m=scene.clearance,
                                  vehicle=profile.name, model=settings.base_model,
                                  simulator=settings.simulator)
    t0 = time.perf_counter()
    try:
        params = rotorpy_params(profile, settings.base_model)
        simulate = SIMULATORS[settings.simulator]
    except ImportError as e:                                  # RotorpyMissing: RotorPy's parameters or loop
        log.warning("%s", e)
        return FlightResult(FlightStatus.NOT_INSTALLED, reason=str(e), **common)
    reference = RotorpyTrajectory(setpoints)
    problem = SimProblem(params, reference, hover_state(reference, params), world_dict(scene, settings), margin,
                         settings.sim_rate_hz, reference.duration + settings.settle_time_s, settings.aero)
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        run = simulate(problem)
    except (ValueError, FloatingPointError, ArithmeticError, np.linalg.LinAlgError) as e:
        solve = time.perf_counter() - t1
        log.warning("the %s simulator failed during the flight: %s", settings.simulator, e)
        return FlightResult(FlightStatus.DIVERGED, reason=f"diverged: the simulator failed during the flight ({e})",
                            exit=f"error: {e}", build_time_s=build, solve_time_s=solve, **common)
    solve = time.perf_counter() - t1
    return _judge(run, _Setup(reference, scene, profile, params, settings, margin, common), build, solve)


def _judge(run: SimRun, setup: _Setup, build: float, solve: float) -> FlightResult:
    """The result of a flight: the simulated states ``run`` judged against ``setup`` (tracking, clearance as flown,
    limits reached); ``build`` and ``solve`` are its set-up and simulation times, s."""
    from scipy.spatial.transform import Rotation

    trajectory, scene, profile, params = setup.reference, setup.scene, setup.profile, setup.params
    settings, margin, common = setup.settings, setup.margin, setup.common
    t, flown, exit_status = run.t, run.x, run.exit
    exit_text = exit_status.value
    planned = trajectory.evaluate(t, 0)
    error = np.linalg.norm(flown - planned, axis=1)
    finite = bool(np.all(np.isfinite(flown)))
    T = trajectory.duration
    during = t <= T + 1e-9
    err_mean = float(np.mean(error[during])) if finite else float("inf")
    err_max = float(np.max(error[during])) if finite else float("inf")

    # peaks actually reached
    v = run.v
    speed_xy = np.hypot(v[:, 0], v[:, 1])
    accel = np.gradient(v, t, axis=0) if len(t) > 2 else np.zeros_like(v)
    accel_xy = np.hypot(accel[:, 0], accel[:, 1])
    z_body = Rotation.from_quat(run.q).as_matrix()[:, :, 2]
    tilt = np.degrees(np.arccos(np.clip(z_body[:, 2], -1.0, 1.0)))
    thrust_n = params["k_eta"] * np.sum(run.rotor_speeds ** 2, axis=1)
    thrust = thrust_n / (profile.mass * 9.81) * profile.hover_thrust
    body_rate = np.degrees(np.hypot(run.w[:, 0], run.w[:, 1]))

    def peak(a: np.ndarray) -> float:
        return float(np.nanmax(a)) if a.size and finite else float("nan")

    flown_values = {"speed_xy": speed_xy, "speed_up": v[:, 2], "speed_down": -v[:, 2], "accel_xy": accel_xy,
                    "accel_up": accel[:, 2], "accel_down": -accel[:, 2], "tilt": tilt, "thrust_max": thrust,
                    "body_rate": body_rate}
    exceeded = tuple(key for key, values in flown_values.items()          # the keys and bounds of the one table
                     if np.isfinite(got := peak(values)) and got > limit(key).bound(profile) * (1 + _LIMIT_TOLERANCE)
                     - (0.01 if key == "thrust_max" else 0.0))

    # clearance as flown, exact
    d = scene.dimension
    pts = flown[:, :d] if finite else flown[np.all(np.isfinite(flown), axis=1), :d]
    # the least distance by branch and bound (exact where it may be least); every segment only for a collision
    min_clear = scene.geometry.path_clearance(pts) if len(pts) else float("inf")
    rotorpy_collision = exit_status is SimExit.COLLISION
    geometric_collision = min_clear < margin
    collision = geometric_collision or rotorpy_collision

    figures = dict(exit=exit_text, collision=collision, rotorpy_collision=rotorpy_collision,
                   tracking_error_mean_m=err_mean, tracking_error_max_m=err_max, min_clearance_m=min_clear,
                   peak_speed_mps=peak(np.linalg.norm(v, axis=1)), peak_accel_mps2=peak(np.linalg.norm(accel, axis=1)),
                   peak_tilt_deg=peak(tilt), peak_thrust=peak(thrust), peak_body_rate_deg=peak(body_rate),
                   limits_exceeded=exceeded, t=t, flown=flown, planned=planned, tracking_error=error,
                   build_time_s=build, solve_time_s=solve, **common)

    bound = settings.tracking_bound_m
    if exit_status in (SimExit.NON_FINITE, SimExit.OVER_SPEED, SimExit.OVER_SPIN) or not finite:
        t_stop = float(t[-1]) if len(t) else 0.0
        status, reason = FlightStatus.DIVERGED, f"diverged: {exit_text} (at t={t_stop:.2f} s)"
    elif collision:
        status, reason = FlightStatus.COLLISION, _collision_reason(pts, t, scene, margin, exit_text,
                                                                   geometric_collision)
    elif err_max > bound or err_mean >= settings.max_mean_tracking_error_m:
        k = int(np.argmax(np.where(during, error, -np.inf)))
        status = FlightStatus.POOR_TRACKING
        reason = (f"poor tracking: mean error {err_mean:.3f} m (limit {settings.max_mean_tracking_error_m} m), "
                  f"max {err_max:.3f} m at t={t[k]:.2f} s (bound {bound} m), {_doing(trajectory, t[k], flown[k])}")
    else:
        status, reason = FlightStatus.OK, "ok"
    log.info("flight of %s in %s: %s; tracking mean %.3f m, max %.3f m; clearance as flown %.3f m (margin %.3f m)",
             profile.name, scene.name, reason, err_mean, err_max, min_clear, margin)
    return FlightResult(status, reason=reason, **figures)


def _doing(trajectory: RotorpyTrajectory, t: float, flown: np.ndarray) -> str:
    """Where the vehicle was at ``t`` and what the setpoints asked of it there, for a failure message."""
    p, v, a = (trajectory.evaluate([t], order=k)[0] for k in range(3))
    x, y, z = flown
    return (f"flown at ({x:.2f}, {y:.2f}, {z:.2f}) m instead of ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m while the "
            f"setpoints asked {np.linalg.norm(v):.2f} m/s and {np.linalg.norm(a):.2f} m/s²")


def _collision_reason(pts: np.ndarray, t: np.ndarray, scene: Scene, margin: float, exit_text: str,
                      geometric: bool) -> str:
    """Where the flown path first came closer than ``margin`` (exact, every segment), for the failure message."""
    if not geometric:
        return f"collision: the simulator stopped the flight at t={t[-1]:.2f} s ({exit_text})"
    seg_clear = scene.geometry.polyline_clearance(pts)
    i = 0 if len(pts) == 1 else int(np.argmax(seg_clear < margin))
    dist = float(seg_clear[i])
    _, which = scene.geometry.nearest(pts[i] if len(pts) == 1 else 0.5 * (pts[i] + pts[i + 1]))
    when = float(t[min(i, len(t) - 1)])
    if math.isfinite(dist) and dist < 0:
        return f"collision: flown path entered obstacles[{which}] at t={when:.2f} s"
    return (f"collision: flown path came {dist:.3f} m from obstacles[{which}] at t={when:.2f} s "
            f"(margin {margin:.3f} m = clearance {scene.clearance} m - tracking bound)")
