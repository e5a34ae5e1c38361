"""Dense feasibility check of a trajectory: exact clearance, workspace bounds and the vehicle model by flatness."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import apf
import apf.judge
from optplan.errors import InputError
from optplan.limits import LIMIT_TOLERANCE, Motion, applicable, flat_outputs
from optplan.trajectory import Trajectory
from optplan.vehicle import VehicleProfile

__all__ = ["FeasibilityReport", "check_feasibility", "flat_outputs"]

_TOL = LIMIT_TOLERANCE


@dataclass(frozen=True)
class FeasibilityReport:
    """What a trajectory asks of the vehicle and how close it comes to the obstacles, from dense samples."""

    feasible: bool
    """True when no violation was found (clearance, bounds and every vehicle limit kept)."""
    violations: tuple[str, ...]
    """One sentence per broken limit, e.g. ``"horizontal acceleration 6.1 > 5 m/s^2 at t=3.20 s"``
    (:meth:`optplan.limits.Limit.sentence`)."""
    duration_s: float
    """Trajectory duration, s."""
    min_clearance_m: float
    """Certified lower bound of the distance to any obstacle, m: exact clearance of the sampled polyline
    (x-y only in 2-D) minus the chord error bound ``a_max dt^2 / 8``."""
    min_clearance_t_s: float
    """Time of the closest sample, s."""
    inside_bounds: bool
    """Every sample inside the workspace bounds and the polyline through them above the flight band but in the climb
    and descent columns (:func:`apf.judge.bounds_problem`; the first sample outside: :attr:`bounds_exit_t_s`)."""
    max_speed_mps: float
    """Peak speed (3-D norm), m/s."""
    max_speed_xy_mps: float
    """Peak horizontal speed, m/s."""
    max_speed_up_mps: float
    """Peak climb rate, m/s (0 if never climbing)."""
    max_speed_down_mps: float
    """Peak descent rate, m/s, positive (0 if never descending)."""
    max_accel_mps2: float
    """Peak acceleration (3-D norm), m/s^2."""
    max_accel_xy_mps2: float
    """Peak horizontal acceleration, m/s^2."""
    max_accel_up_mps2: float
    """Peak upward acceleration, m/s^2."""
    max_accel_down_mps2: float
    """Peak downward acceleration, m/s^2, positive."""
    max_jerk_mps3: float
    """Peak jerk (3-D norm), m/s^3."""
    min_thrust: float
    """Lowest collective thrust, normalised 0..1 (``hover_thrust |a + g e_z| / g``)."""
    max_thrust: float
    """Highest collective thrust, normalised."""
    max_tilt_deg: float
    """Peak tilt of the thrust axis from the vertical, degrees."""
    max_body_rate_deg: float
    """Peak roll/pitch body rate by differential flatness, deg/s."""
    max_yaw_rate_deg: float
    """Peak yaw rate if yaw follows the horizontal velocity (where it exceeds 0.5 m/s), deg/s; informative only:
    the setpoints stage chooses and rate-limits yaw."""
    worst_time_s: dict[str, float]
    """Time of the worst sample of each checked quantity, s (keys as in :attr:`ratios`)."""
    ratios: dict[str, float]
    """Peak over limit for each dynamic quantity (> 1 means broken): speed_xy, speed_up, speed_down, accel_xy,
    accel_up, accel_down, jerk, thrust_max, thrust_min (limit over value), tilt, body_rate."""
    bounds_exit_t_s: float | None = None
    """Time of the first sample outside the workspace bounds, s; None when every sample is inside."""

    def summary(self) -> dict[str, Any]:
        """The figures of the ``trajectory`` entry of ``summary.json`` that come from this check.

        Returns
        -------
        dict
            ``duration_s``, ``max_speed_mps``, ``max_accel_mps2``, ``min_clearance_m``, ``feasible`` and
            ``violations`` (a list of sentences), plain Python types.
        """
        return {"duration_s": float(self.duration_s), "max_speed_mps": float(self.max_speed_mps),
                "max_accel_mps2": float(self.max_accel_mps2), "min_clearance_m": float(self.min_clearance_m),
                "feasible": bool(self.feasible), "violations": list(self.violations)}


def check_feasibility(traj: Trajectory, scene: apf.Scene, vehicle: VehicleProfile,
                      dt: float = 0.01) -> FeasibilityReport:
    """Check a trajectory densely against the scene (exact geometry) and the vehicle limits.

    Parameters
    ----------
    traj : Trajectory
    scene : apf.Scene
        Clearance is judged on x-y only for 2-D scenes (their boxes are 2-D).
    vehicle : VehicleProfile
    dt : float
        Sample spacing, s (> 0); the end time is always included.
    """
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise InputError("check_feasibility", "dt", dt, "expected a finite sample spacing > 0 s")
    n = max(int(math.ceil(traj.duration / dt)), 1) + 1
    t = np.linspace(0.0, traj.duration, n)
    step = traj.duration / (n - 1)
    x, v, a, j = traj.derivatives(t, (0, 1, 2, 3))
    d = scene.dimension
    vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
    a_x, a_y, a_z = a[:, 0], a[:, 1], a[:, 2]
    speed_xy2, acc_xy2 = vx * vx + vy * vy, a_x * a_x + a_y * a_y
    speed_xy, acc_xy = np.sqrt(speed_xy2), np.sqrt(acc_xy2)
    acc_norm = np.sqrt(acc_xy2 + a_z * a_z)
    pts = x[:, :d]
    if scene.obstacles:
        nearest, i_min = apf.effective_clearance(scene, pts)
        chord_err = float(np.max(acc_norm if d == 3 else acc_xy)) * step ** 2 / 8
        clearance = nearest - chord_err
        t_clear = float(t[i_min])
    else:
        clearance, t_clear = math.inf, 0.0
    low, high = scene.bounds_min, scene.bounds_max
    broken = apf.judge.bounds_problem(scene, pts)       # the judge's bounds and ground (the climb columns)
    inside = broken is None
    t_exit: float | None = None
    exit_note = ""
    if broken is not None:
        i_out, problem, detail = broken
        t_exit = float(t[i_out])
        if problem is apf.judge.Problem.BOUNDS:
            over = np.maximum(pts[i_out] - high, low - pts[i_out])      # > 0: outside along that axis
            ax = int(np.argmax(over))
            side = ">" if pts[i_out, ax] > high[ax] else "<"
            edge = high[ax] if side == ">" else low[ax]
            exit_note = f" at t={t_exit:.2f} s ({'xyz'[ax]} {pts[i_out, ax]:.4f} {side} {edge:.4g} m)"
        else:
            exit_note = f" at t={t_exit:.2f} s ({problem}: {detail})"

    motion = Motion(v, a, j, vehicle.hover_thrust)
    ratios, worst, violations = {}, {}, []
    for lim in applicable(motion):                   # the one limits table (no yaw here: see max_yaw_rate_deg)
        val, bound = lim.value(motion), lim.bound(vehicle)
        i = lim.worst(val)
        ratios[lim.key], worst[lim.key] = lim.ratio(float(val[i]), bound), float(t[i])
        if lim.broken(val[i:i + 1], bound)[0]:
            violations.append(lim.sentence(float(val[i]), bound, float(t[i])))
    flat, jn = motion.flat, np.linalg.norm(j, axis=1)
    if clearance < scene.clearance - _TOL:
        violations.insert(0, f"clearance {clearance:.3f} < {scene.clearance:.3f} m at t={t_clear:.2f} s")
    if not inside:
        violations.insert(0, "leaves the workspace bounds" + exit_note)
    moving = speed_xy > 0.5
    yaw_rate = np.zeros(1)
    if np.any(moving):
        cross = vx[moving] * a_y[moving] - vy[moving] * a_x[moving]
        yaw_rate = np.degrees(np.abs(cross) / speed_xy2[moving])
    return FeasibilityReport(
        feasible=not violations, violations=tuple(violations), duration_s=traj.duration,
        min_clearance_m=clearance, min_clearance_t_s=t_clear, inside_bounds=inside,
        max_speed_mps=float(np.sqrt(np.max(speed_xy2 + vz * vz))), max_speed_xy_mps=float(speed_xy.max()),
        max_speed_up_mps=float(max(vz.max(), 0)), max_speed_down_mps=float(max(-vz.min(), 0)),
        max_accel_mps2=float(acc_norm.max()), max_accel_xy_mps2=float(acc_xy.max()),
        max_accel_up_mps2=float(max(a_z.max(), 0)), max_accel_down_mps2=float(max(-a_z.min(), 0)),
        max_jerk_mps3=float(jn.max()), min_thrust=float(flat["thrust"].min()),
        max_thrust=float(flat["thrust"].max()), max_tilt_deg=float(flat["tilt_deg"].max()),
        max_body_rate_deg=float(flat["body_rate_deg"].max()), max_yaw_rate_deg=float(yaw_rate.max()),
        worst_time_s=worst, ratios=ratios, bounds_exit_t_s=t_exit)
