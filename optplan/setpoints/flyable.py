"""The one check of what will be flown: ``optplan plan`` runs it on the setpoints it writes, and ``export``,
``stream`` and ``fly`` run it again on what they send, wherever it came from (a hand-edited ``setpoints.csv``
included).

Checked, in this order (the first failure is raised):

1. the vehicle limits at every sample (:func:`optplan.setpoints.check_setpoints`);
2. continuity between consecutive samples, by the mean value theorem on the limits just checked: with ``dt`` the
   step, ``|a_{k+1} - a_k| <= j_max dt``, ``|v_{k+1} - v_k| <= dt (max(|a_k|, |a_{k+1}|) + j_max dt / 2)``,
   ``|p_{k+1} - p_k| <= dt (max(|v_k|, |v_{k+1}|) + a_bound dt / 2)`` with ``a_bound`` the largest acceleration
   the step can hold, and ``|yaw_{k+1} - yaw_k| <= yaw_rate_max dt``: a jump between two samples (a teleport in
   a hand-edited file) is caught even where each sample is within the limits;
3. the feed-forward as PX4 flies it (:func:`feedforward_problem`): the positions must be the integral of the
   velocities and accelerations, the velocities the integral of the accelerations, the yaw the integral of the yaw
   rate, step by step, within what the jerk limit allows between two samples. PX4's position loop commands the
   velocity feed-forward plus ``K (p_setpoint - p)`` (``K``: ``MPC_XY_P`` 0.95 /s, ``MPC_Z_P`` 1 /s by default),
   so a velocity column that disagrees with the positions by ``e`` m/s for a while leaves the vehicle about
   ``e / K`` m from its setpoints (5 m/s: 5.3 m, into whatever is there). The check lets through at most
   ``j_max dt^2 / (18 sqrt 3) + 1e-6 m / dt`` of it on a step's average (8 m/s^3: 2.6 mm/s at 10 Hz, 0.15 mm/s
   at 50 Hz), so the drift it allows is at most that over ``K``: under 3 mm at every rate from 10 Hz to 1 kHz for
   jerk limits up to 8 m/s^3 (``POSITION_GAIN``);
4. the workspace: every position inside the scene's bounds, the polyline through them ``ground_clearance`` above
   the floor except in the climb column of a low start and the descent column of a low goal (the judge's rule,
   :func:`apf.judge.bounds_problem`), and for a 2-D scene at its altitude (``scene.altitude``, within
   :data:`ALTITUDE_TOLERANCE_M`: a 2-D plan flies level at it, and the scene describes nothing else);
5. the clearance: the exact distance of the polyline through the positions (x-y for a 2-D scene, whose boxes are
   columns) to every box, at least the scene's clearance (:func:`apf.path_min_clearance`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import apf
import apf.judge
from optplan.setpoints.errors import UnsafeSetpointsError
from optplan.setpoints.limits import LIMIT_TOLERANCE, check_setpoints
from optplan.setpoints.sampling import Setpoints
from optplan.vehicle import VehicleProfile, load_vehicle

__all__ = ["check_flyable", "scene_violation", "feedforward_problem", "CLEARANCE_TOLERANCE_M",
           "ALTITUDE_TOLERANCE_M", "POSITION_GAIN", "YAW_ACCEL_BOUND_DEG_S2"]

CLEARANCE_TOLERANCE_M = apf.TOLERANCE_M
"""How far below the clearance (m) a sampled position may come: the round-off of the exact distance."""
ALTITUDE_TOLERANCE_M = 1e-3
"""How far (m) a 2-D scene's setpoints may stray from its altitude: a 2-D plan holds it exactly (round-off only)."""
POSITION_GAIN = 0.95
"""PX4's horizontal position gain ``MPC_XY_P`` (its default), 1/s: the velocity added per metre of position error
(``MPC_Z_P`` is 1.0). A lasting velocity feed-forward error ``e`` (m/s) leaves the vehicle ``e / POSITION_GAIN`` m
from its setpoint."""
YAW_ACCEL_BOUND_DEG_S2 = 180.0
"""Yaw acceleration (deg/s²) the yaw-rate check allows within a step: three times the heading profile's default
limit (:data:`optplan.setpoints.sampling.DEFAULT_YAW_ACCEL_DEG_S2`)."""
# absolute slack of the step bounds (m, m/s, m/s², rad): the 12 significant digits of setpoints.csv
_STEP_SLACK = 1e-6
# relative slack of the position integral (12 significant digits of large coordinates)
_RELATIVE_SLACK = 1e-11


def _first(bad: np.ndarray) -> int | None:
    idx = np.flatnonzero(bad)
    return int(idx[0]) if idx.size else None


def _check_continuity(sp: Setpoints, vehicle: VehicleProfile) -> None:
    dt = np.diff(sp.t)
    slack = 1.0 + LIMIT_TOLERANCE
    j_max = vehicle.max_jerk * slack
    a_norm = np.linalg.norm(sp.acceleration, axis=1)
    v_norm = np.linalg.norm(sp.velocity, axis=1)
    a_step = np.maximum(a_norm[:-1], a_norm[1:]) + j_max * dt
    checks = (
        ("acceleration", np.linalg.norm(np.diff(sp.acceleration, axis=0), axis=1), j_max * dt, "m/s^2"),
        ("velocity", np.linalg.norm(np.diff(sp.velocity, axis=0), axis=1),
         dt * (np.maximum(a_norm[:-1], a_norm[1:]) + 0.5 * j_max * dt), "m/s"),
        ("position", np.linalg.norm(np.diff(sp.position, axis=0), axis=1),
         dt * (np.maximum(v_norm[:-1], v_norm[1:]) + 0.5 * a_step * dt), "m"),
        ("yaw", np.abs(np.angle(np.exp(1j * np.diff(sp.yaw)))),
         math.radians(vehicle.max_yaw_rate_deg) * slack * dt, "rad"),
    )
    for name, step, bound, unit in checks:
        k = _first(step > bound + _STEP_SLACK)
        if k is not None:
            raise UnsafeSetpointsError(float(sp.t[k]), f"the {name} jumps by {step[k]:.4g} {unit} between t = "
                                       f"{sp.t[k]:.3f} s and {sp.t[k + 1]:.3f} s, more than the vehicle's limits "
                                       f"allow in {dt[k]:.3g} s ({bound[k]:.4g} {unit})")


def _integrals(sp: Setpoints,
               vehicle: VehicleProfile) -> list[tuple[str, str, np.ndarray, np.ndarray, np.ndarray, str]]:
    """Per step, for the positions, the velocities and the yaw: (what, integrated from, change, integral of the
    feed-forward, bound, unit); see :func:`feedforward_problem`."""
    h = np.diff(sp.t)
    hc = h[:, None]
    p, v, a, r = sp.position, sp.velocity, sp.acceleration, sp.yaw_rate
    j_max = vehicle.max_jerk * (1.0 + LIMIT_TOLERANCE)
    rate_max = math.radians(vehicle.max_yaw_rate_deg) * (1.0 + LIMIT_TOLERANCE)
    coordinates = _RELATIVE_SLACK * np.maximum(np.abs(p[:-1]).max(axis=1), np.abs(p[1:]).max(axis=1))
    return [
        # p' = v, |p'''| <= j_max: the corrected trapezoid rule is exact for a quadratic v, and the absolute value
        # of its Peano kernel for v'' integrates to dt^3 / (18 sqrt 3)
        ("positions", "velocities and accelerations", p[1:] - p[:-1],
         0.5 * hc * (v[:-1] + v[1:]) + hc ** 2 / 12.0 * (a[:-1] - a[1:]),
         j_max * h ** 3 / (18.0 * math.sqrt(3.0)) + _STEP_SLACK + coordinates, "m"),
        # v' = a, |a'| <= j_max: the trapezoid rule, within j_max dt^2 / 4
        ("velocities", "accelerations", v[1:] - v[:-1], 0.5 * hc * (a[:-1] + a[1:]),
         0.25 * j_max * h ** 2 + _STEP_SLACK, "m/s"),
        ("yaw", "yaw rates", np.angle(np.exp(1j * np.diff(sp.yaw)))[:, None], (0.5 * h * (r[:-1] + r[1:]))[:, None],
         np.minimum(0.5 * h * np.abs(np.diff(r)), rate_max * h)
         + 0.5 * math.radians(YAW_ACCEL_BOUND_DEG_S2) * h ** 2 + _STEP_SLACK, "rad"),
    ]


def feedforward_problem(setpoints: Setpoints, vehicle: Any = None) -> tuple[int, str] | None:
    """Where the feed-forward of ``setpoints`` disagrees with their positions (the module notes, item 3), as
    ``(index, what)``, ``index`` the first sample of the first step that breaks a bound; ``None`` when positions,
    velocities, accelerations, yaw and yaw rates are consistent.

    Over each step ``dt`` from sample ``k`` to ``k + 1``, with ``j_max`` the vehicle's jerk limit:

    - ``p_{k+1} - p_k`` against ``dt (v_k + v_{k+1}) / 2 + dt^2 (a_k - a_{k+1}) / 12`` (the corrected trapezoid
      rule, exact for a quadratic velocity), within ``j_max dt^3 / (18 sqrt 3)`` (its worst error while the jerk
      stays within ``j_max``) plus 1e-6 m and 1e-11 of the coordinates (the CSV's 12 digits);
    - ``v_{k+1} - v_k`` against ``dt (a_k + a_{k+1}) / 2``, within ``j_max dt^2 / 4`` plus 1e-6 m/s: the
      acceleration feed-forward may be off by ``j_max dt / 4`` on a step's average, half what holding each sample
      for a step (as PX4 does between setpoints) costs anyway;
    - the wrapped change of yaw against ``dt (r_k + r_{k+1}) / 2``, within ``min(dt |r_{k+1} - r_k| / 2,
      r_max dt)`` plus ``dt^2 / 2`` times :data:`YAW_ACCEL_BOUND_DEG_S2`.

    The message says when, what, and by how much; for the positions also the largest velocity mismatch over the
    file and how far from the setpoint PX4's position loop (:data:`POSITION_GAIN`) would hold the vehicle then.

    Parameters
    ----------
    setpoints : Setpoints
    vehicle
        Profile, built-in name, YAML path or mapping; ``None``: the profile the setpoints were sampled for, else
        ``px4-default``.
    """
    if len(setpoints) < 2:
        return None
    sp = setpoints
    h = np.diff(sp.t)
    for what, source, change, integral, bound, unit in _integrals(sp, load_vehicle(vehicle or sp.vehicle)):
        off = np.linalg.norm(change - integral, axis=1)
        k = _first(off > bound)
        if k is None:
            continue
        text = (f"the {what} do not follow from the {source} (the feed-forward PX4 is sent): between t = "
                f"{sp.t[k]:.3f} s and {sp.t[k + 1]:.3f} s they change by {np.linalg.norm(change[k]):.4g} {unit} "
                f"where the {source} integrate to {np.linalg.norm(integral[k]):.4g} {unit}, off by {off[k]:.4g} "
                f"{unit}, more than the {bound[k]:.3g} {unit} the vehicle's jerk limit allows in {h[k]:.3g} s")
        if what == "positions":
            w = int(np.argmax(off / h))
            text += (f"; the velocities disagree with the positions by up to {off[w] / h[w]:.3g} m/s (at t = "
                     f"{sp.t[w]:.3f} s), where PX4's position loop would hold the vehicle about "
                     f"{off[w] / h[w] / POSITION_GAIN:.3g} m from its setpoint")
        return k, text
    return None


def check_flyable(setpoints: Setpoints, scene: apf.Scene, vehicle: Any = None) -> None:
    """Raise unless ``setpoints`` may be flown in ``scene`` by ``vehicle`` (see the module notes).

    Parameters
    ----------
    setpoints : Setpoints
    scene : apf.Scene
        The obstacles, clearance and bounds the setpoints must keep.
    vehicle
        Profile, built-in name, YAML path or mapping; ``None``: the profile the setpoints were sampled for, else
        ``px4-default``.

    Raises
    ------
    SetpointLimitError
        A vehicle limit is broken at a sample.
    UnsafeSetpointsError
        A jump between samples, a feed-forward that disagrees with the positions, a position outside the workspace
        (for a 2-D scene: off its altitude) or closer to a box than the clearance; the message says when and where.
    """
    profile = load_vehicle(vehicle if vehicle is not None else setpoints.vehicle)
    check_setpoints(setpoints, profile)
    if len(setpoints) > 1:
        _check_continuity(setpoints, profile)
        lie = feedforward_problem(setpoints, profile)
        if lie is not None:
            raise UnsafeSetpointsError(float(setpoints.t[lie[0]]), lie[1])
    found = scene_violation(setpoints.position, scene)
    if found is not None:
        k, problem = found
        raise UnsafeSetpointsError(float(setpoints.t[k]), f"at t = {setpoints.t[k]:.3f} s {problem}")


def scene_violation(points: np.ndarray, scene: apf.Scene) -> tuple[int, str] | None:
    """Where the polyline ``points`` breaks the judge's rule (:func:`apf.judge_path`: the bounds and the ground,
    then the clearance by exact distance), as ``(index, what)``; ``None`` when it keeps them all. A 2-D scene's 3-D
    points must also stay at its altitude, within :data:`ALTITUDE_TOLERANCE_M` (the scene describes that plane only).

    ``points`` has the scene's dimension, or 3 columns (the scene's first ``dimension`` are judged).
    """
    d = scene.dimension
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if d == 2 and p.shape[1] == 3:
        k = _first(np.abs(p[:, 2] - scene.altitude) > ALTITUDE_TOLERANCE_M)
        if k is not None:
            return k, (f"the position {np.round(p[k], 3).tolist()} m is {p[k, 2] - scene.altitude:+.3f} m off the "
                       f"altitude {scene.altitude:g} m of the 2-D scene {scene.name!r}, which describes that plane "
                       f"only (within {ALTITUDE_TOLERANCE_M:g} m)")
    verdict = apf.judge_path(scene, p[:, :d])
    if verdict.ok:
        return None
    k = min(verdict.segment, len(p) - 1)
    outside = apf.judge.bounds_problem(scene, p[:, :d])
    if outside is not None:
        k, problem, detail = outside
        if problem is apf.judge.Problem.BOUNDS:
            return k, (f"the position {np.round(p[k], 3).tolist()} m is outside the scene {scene.name!r}'s bounds "
                       f"{scene.bounds_min.tolist()}..{scene.bounds_max.tolist()} m ({detail})")
        return k, (f"the path near {np.round(p[k], 3).tolist()} m flies lower than {scene.ground_clearance} m above "
                   f"the floor of the scene {scene.name!r} outside the take-off and landing columns ({detail})")
    clearance = verdict.min_clearance_m
    where = "inside an obstacle" if clearance < 0 else f"{clearance:.3f} m from an obstacle"
    return k, (f"the path near {np.round(p[k], 3).tolist()} m comes {where}, below the scene {scene.name!r}'s "
               f"clearance {scene.clearance} m")
