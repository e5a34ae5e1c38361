"""Waypoints from a path (Ramer-Douglas-Peucker judged by exact clearance), safe corridors, time allocation.

The Ramer-Douglas-Peucker simplifier itself, :func:`simplify_polyline`, lives in :mod:`optplan._polyline` (the
setpoints' mission decimation uses it too) and is re-exported here.
"""

from __future__ import annotations

import numpy as np

import apf
from optplan._polyline import simplify_polyline
from optplan.vehicle import VehicleProfile

__all__ = ["simplify_polyline", "select_waypoints", "corridor_halfspaces", "column_halfspaces", "allocate_times",
           "direction_limits", "time_lower_bound_scale", "densify", "split_long_chords"]


def select_waypoints(path: np.ndarray, scene: apf.Scene, tolerance: float,
                     keep: tuple[int, ...] = ()) -> np.ndarray:
    """Indices of the path points kept as waypoints (first, last and ``keep`` always).

    :func:`simplify_polyline` with the chord test "the judge passes the chord" (:func:`apf.judge_path`: clearance,
    ground and bounds by exact geometry): the chord from point ``i`` to point ``j`` replaces the points between when
    every point lies within ``tolerance`` metres of it and the chord passes; otherwise it is split at the farthest
    point. Every chord between kept waypoints then passes (whenever the path's own segments do). Each piece between
    two ``keep`` indices (the take-off and landing points, :meth:`apf.Scene.leg_indices`) is simplified alone.
    """
    path = np.asarray(path, dtype=float)
    cuts = sorted({0, len(path) - 1, *(int(k) for k in keep)})
    out = [0]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        piece = path[a:b + 1]
        test = None if not scene.obstacles else (lambda i, j, p=piece: apf.judge.segments_pass(scene, p[i], p[j]))
        out += (simplify_polyline(piece, tolerance, test)[1:] + a).tolist()
    return np.asarray(out)


def densify(path: np.ndarray, max_step_m: float) -> np.ndarray:
    """The path with points inserted on its own segments so that none is longer than ``max_step_m``."""
    path = np.asarray(path, dtype=float)
    L = np.linalg.norm(np.diff(path, axis=0), axis=1)
    k = np.maximum(np.ceil(L / max_step_m).astype(int), 1)
    if np.all(k == 1):
        return path
    pieces = [path[:1]] + [path[i] + (path[i + 1] - path[i]) * (np.arange(1, k[i] + 1) / k[i])[:, None]
                           for i in range(len(L))]
    return np.concatenate(pieces)


def split_long_chords(path: np.ndarray, idx: np.ndarray, max_chord_m: float, scene: apf.Scene) -> np.ndarray:
    """Waypoint indices with path points added inside every chord longer than ``max_chord_m``.

    A chord of length ``L`` gets the path points nearest to ``ceil(L / max_chord_m) - 1`` equally spaced arc
    lengths between its waypoints, when every new chord passes the judge (:func:`apf.judge_path`); otherwise it
    stays whole. So the trajectory can accelerate, cruise and brake along a long chord instead of following one
    polynomial over it.
    """
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    chords: list[list[int]] = []
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        k = int(np.ceil(np.linalg.norm(path[b] - path[a]) / max_chord_m))
        mids: list[int] = []
        if k > 1 and b - a >= 2:
            targets = s[a] + (s[b] - s[a]) * np.arange(1, k) / k
            mids = sorted({int(np.clip(np.searchsorted(s, t), a + 1, b - 1)) for t in targets})
        chords.append([int(a), *mids, int(b)])
    split = [c for c in chords if len(c) > 2]            # every new chord of every split judged at once
    owner = np.concatenate([np.full(len(c) - 1, k) for k, c in enumerate(split)]) if split else np.zeros(0, int)
    ends = np.concatenate([np.array([c[:-1], c[1:]]).T for c in split]) if split else np.zeros((0, 2), int)
    passed = apf.judge.segments_pass(scene, path[ends[:, 0]], path[ends[:, 1]]) if split else np.zeros(0, bool)
    good = np.ones(len(split), dtype=bool)
    np.logical_and.at(good, owner, passed)           # a split is kept when every one of its chords passes
    verdict = iter(good.tolist())
    out = [int(idx[0])]
    for c in chords:
        out += c[1:-1] if len(c) > 2 and next(verdict) else []
        out.append(c[-1])
    return np.asarray(out)


def corridor_halfspaces(a: np.ndarray, b: np.ndarray, scene: apf.Scene, max_planes: int,
                        reach: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Half-spaces ``N p <= e`` around each segment ``a_i b_i`` that keep the scene's clearance from the obstacles
    near it: each type's supporting planes (:meth:`apf.ObstacleSet.planes`; exact for convex obstacles, local for
    terrain and meshes, where the feasibility loop judges). Returns, per segment, ``(N, e)`` with ``N`` of shape
    ``(m, d)``."""
    planes = scene.geometry.planes(a, b, scene.clearance, max_planes, reach)
    return [(-N, -e) for N, e in planes]       # n . p >= e  <=>  -n . p <= -e


def column_halfspaces(center: np.ndarray, radius: float, sides: int) -> tuple[np.ndarray, np.ndarray]:
    """``N p <= e`` (``N`` of shape ``(sides, 3)``): a vertical prism over the regular polygon of ``sides`` sides
    inscribed in the circle of ``radius`` metres about ``center``'s x-y (a climb or descent column)."""
    ang = 2 * np.pi * (np.arange(sides) + 0.5) / sides
    N = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(sides)])
    return N, N[:, :2] @ np.asarray(center, dtype=float)[:2] + radius * np.cos(np.pi / sides)


def direction_limits(u: np.ndarray, vehicle: VehicleProfile) -> tuple[np.ndarray, np.ndarray]:
    """Largest speed and acceleration along unit directions ``u`` (n, 3) inside PX4's separate xy / z limits."""
    uxy = np.linalg.norm(u[:, :2], axis=1)
    uz = u[:, 2]
    with np.errstate(divide="ignore"):
        v = np.minimum(np.where(uxy > 0, vehicle.max_speed_xy / uxy, np.inf),
                       np.where(uz > 0, vehicle.max_speed_up / np.abs(uz),
                                np.where(uz < 0, vehicle.max_speed_down / np.abs(uz), np.inf)))
        acc = np.minimum(np.where(uxy > 0, vehicle.max_accel_xy / uxy, np.inf),
                         np.minimum(np.where(uz != 0, vehicle.max_accel_up / np.abs(uz), np.inf),
                                    np.where(uz != 0, vehicle.max_accel_down / np.abs(uz), np.inf)))
    return v, acc


def allocate_times(waypoints: np.ndarray, vehicle: VehicleProfile, speed_fraction: float, accel_fraction: float,
                   min_duration: float) -> np.ndarray:
    """Segment durations from a trapezoidal speed profile per segment, s.

    Along segment direction ``u`` the admissible speed and acceleration are the largest inside the separate
    horizontal and vertical limits (:func:`direction_limits`), times ``speed_fraction`` and ``accel_fraction``;
    a segment of length ``L`` takes ``L / v + v / a`` when it is long enough to reach ``v``, ``2 sqrt(L / a)``
    otherwise, and at least ``min_duration``.
    """
    diff = np.diff(waypoints, axis=0)
    L = np.linalg.norm(diff, axis=1)
    u = diff / np.maximum(L, 1e-12)[:, None]
    v, acc = direction_limits(u, vehicle)
    v, acc = v * speed_fraction, acc * accel_fraction
    T = np.where(L > v ** 2 / acc, L / v + v / acc, 2 * np.sqrt(L / acc))
    durations: np.ndarray = np.maximum(T, min_duration)
    return durations


def _min_time_from_rest(D: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Shortest time to cover distance ``D`` from rest with speed at most ``v`` and acceleration at most ``a``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(D <= v ** 2 / (2 * a), np.sqrt(2 * D / a), D / v + v / (2 * a))
    return np.where(D > 0, t, 0.0)


def time_lower_bound_scale(waypoints: np.ndarray, durations: np.ndarray, vehicle: VehicleProfile) -> float:
    """Smallest uniform factor on ``durations`` that the vehicle limits do not rule out, >= 1 (dimensionless).

    Necessary conditions of any trajectory through the 3-D ``waypoints`` at the segment boundary times that keeps
    the speed and acceleration limits (horizontal and vertical apart) and starts and ends at rest:

    - per segment (mean value theorem): ``|dxy| / T_i <= v_xy``, ``dz / T_i <= v_up``, ``-dz / T_i <= v_down``;
    - from rest at the start to every waypoint ``k`` (the speed grows at most at the acceleration limit):
      ``t_k >= t_min(|p_k - p_0|)`` per horizontal and vertical part, ``t_min(D) = sqrt(2 D / a)`` when the
      speed limit is not reached, else ``D / v + v / (2 a)``; the same from every waypoint to the goal, with the
      vertical deceleration limit.

    A QP at a smaller scale is infeasible (or its result would break a limit at dense samples), so the loop
    scales time before solving instead of letting a solver discover infeasibility.
    """
    w = np.asarray(waypoints, dtype=float)
    T = np.asarray(durations, dtype=float)
    d = np.diff(w, axis=0)
    dxy = np.linalg.norm(d[:, :2], axis=1)
    need = [dxy / vehicle.max_speed_xy / T, np.maximum(d[:, 2], 0) / vehicle.max_speed_up / T,
            np.maximum(-d[:, 2], 0) / vehicle.max_speed_down / T]
    t = np.concatenate([[0.0], np.cumsum(T)])
    total = t[-1]
    for sign, ref, elapsed in ((1.0, w[0], t[1:]), (-1.0, w[-1], total - t[:-1])):
        pts = w[1:] if sign > 0 else w[:-1]
        disp = (pts - ref) * sign          # displacement in the direction of travel from rest (time reversed: to rest)
        up, down = np.maximum(disp[:, 2], 0), np.maximum(-disp[:, 2], 0)
        if sign > 0:   # leaving rest: climbing needs upward acceleration, descending downward
            a_up, a_down = vehicle.max_accel_up, vehicle.max_accel_down
        else:          # coming to rest: a climb ends braking downward, a descent braking upward
            a_up, a_down = vehicle.max_accel_down, vehicle.max_accel_up
        req = np.maximum.reduce([
            _min_time_from_rest(np.linalg.norm(disp[:, :2], axis=1), np.full(len(disp), vehicle.max_speed_xy),
                                np.full(len(disp), vehicle.max_accel_xy)),
            _min_time_from_rest(up, np.full(len(disp), vehicle.max_speed_up), np.full(len(disp), a_up)),
            _min_time_from_rest(down, np.full(len(disp), vehicle.max_speed_down), np.full(len(disp), a_down))])
        need.append(req / np.maximum(elapsed, 1e-300))
    return float(max(1.0, max(float(np.max(n_)) for n_ in need)))
