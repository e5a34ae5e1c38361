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
3. the workspace: every position inside the scene's bounds, the polyline through them ``ground_clearance`` above
   the floor except in the climb column of a low start and the descent column of a low goal (the judge's rule,
   :func:`apf.judge.bounds_problem`), and for a 2-D scene at or above the ground (z >= 0);
4. the clearance: the exact distance of the polyline through the positions (x-y for a 2-D scene, whose boxes are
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
from optplan.vehicle import load_vehicle

__all__ = ["check_flyable", "scene_violation", "CLEARANCE_TOLERANCE_M"]

CLEARANCE_TOLERANCE_M = apf.TOLERANCE_M
"""How far below the clearance (m) a sampled position may come: the round-off of the exact distance."""
# absolute slack of the continuity bounds (m, m/s, m/s², rad): the 12 significant digits of setpoints.csv
_STEP_SLACK = 1e-6


def _first(bad: np.ndarray) -> int | None:
    idx = np.flatnonzero(bad)
    return int(idx[0]) if idx.size else None


def _check_continuity(sp: Setpoints, vehicle) -> None:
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
        A jump between samples, a position outside the workspace or closer to a box than the clearance; the
        message says when and where.
    """
    profile = load_vehicle(vehicle if vehicle is not None else setpoints.vehicle)
    check_setpoints(setpoints, profile)
    if len(setpoints) > 1:
        _check_continuity(setpoints, profile)
    found = scene_violation(setpoints.position, scene)
    if found is not None:
        k, problem = found
        raise UnsafeSetpointsError(float(setpoints.t[k]), f"at t = {setpoints.t[k]:.3f} s {problem}")


def scene_violation(points: np.ndarray, scene: apf.Scene) -> tuple[int, str] | None:
    """Where the polyline ``points`` breaks the judge's rule (:func:`apf.judge_path`: the bounds and the ground,
    then the clearance by exact distance), as ``(index, what)``; ``None`` when it keeps them all. A 2-D scene's 3-D
    points must also stay above the ground z = 0.

    ``points`` has the scene's dimension, or 3 columns (the scene's first ``dimension`` are judged).
    """
    d = scene.dimension
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if d == 2 and p.shape[1] == 3:
        k = _first(p[:, 2] < 0.0)
        if k is not None:
            return k, f"the position {np.round(p[k], 3).tolist()} m is below the ground of the scene {scene.name!r}"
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
