"""A survey longer than a battery, split into flights.

Problem
-------
Partition the lanes, in flying order, into the fewest contiguous groups (flights) such that each flight fits the
battery's budget (``max_flight_min`` less the reserve, :attr:`SurveySpec.budget_s`): the take-off, the transit from
the start to its first lane, its lanes and the turns between them at the lane speed, the transit to the goal (the
landing: the start again, or the second landing site the scene's goal names) and the landing. Among the splits
with that many flights, take the one whose longest flight is shortest (each keeps as much of the budget as it can).

Method
------
Each lane (a *unit*) gets an estimate of its time at the lane speed, and so do the turn from it to the next lane
and the transits out to it and home from it (straight distance at the vehicle's speed, the take-off and landing
at its vertical speeds). A lane whose flight alone (out, the lane, home) does not fit is cut into the fewest
consecutive runs of its stations that do (:func:`cut_lane`: each piece with its own run-in and run-out), so a
flight holds whole lanes or contiguous parts of one. The partition is a dynamic programme over the units
(:func:`partition`). Photos are taken at the same stations whatever the split, so their union is the one flight's
and its coverage the same rule's; the driver (:mod:`optplan.photogrammetry.run`) plans each flight, measures it,
and splits again with the estimates scaled by what the planned flights took longer, until every flight fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from optplan.folder import MAX_FLIGHTS
from optplan.photogrammetry.lanes import RUN_M, Lane
from optplan.vehicle import VehicleProfile

__all__ = ["UnitTimes", "unit_times", "rest_to_rest_s", "partition", "cut_lane", "piece", "untaken", "lane_piece",
           "MAX_FLIGHTS"]

@dataclass(frozen=True)
class UnitTimes:
    """Estimated times of the units (lanes or pieces of lanes) in flying order, s."""

    lane_s: np.ndarray
    """``(n,)`` each unit flown at the lane speed."""
    turn_s: np.ndarray
    """``(n - 1,)`` from the end of unit ``i`` to the start of unit ``i + 1`` at the lane speed."""
    out_s: np.ndarray
    """``(n,)`` the take-off and the transit from the start to unit ``i``."""
    home_s: np.ndarray
    """``(n,)`` the transit from unit ``i`` to the goal and the landing."""

    def flight_s(self, i: int, j: int) -> float:
        """A flight of units ``i`` to ``j`` (inclusive)."""
        return float(self.out_s[i] + self.body_s(i, j) + self.home_s[j])

    def body_s(self, i: int, j: int) -> float:
        """Units ``i`` to ``j`` and the turns between them."""
        return float(self.lane_s[i:j + 1].sum() + self.turn_s[i:j].sum())

    def scaled(self, transit: float, body: float) -> UnitTimes:
        """The estimates with the transits' times scaled by ``transit`` and the lanes' and turns' by ``body``."""
        return UnitTimes(self.lane_s * body, self.turn_s * body, self.out_s * transit, self.home_s * transit)


def rest_to_rest_s(length_m: np.ndarray | float, speed: float, accel: float) -> np.ndarray:
    """The least time to fly ``length_m`` from rest to rest at most ``speed`` and ``accel``, s (the trapezoid; a
    minimum-snap trajectory within jerk takes longer: the driver scales it by what the planned flights took)."""
    L = np.asarray(length_m, dtype=float)
    return np.asarray(np.where(L >= speed ** 2 / accel, L / speed + speed / accel, 2.0 * np.sqrt(L / accel)),
                      dtype=float)


def unit_times(units: list[Lane], start: np.ndarray, goal: np.ndarray, lane_speed: float, vehicle: VehicleProfile,
               climb_s: float, joined: list[Lane | None] | None = None) -> UnitTimes:
    """The estimates of :class:`UnitTimes`: each lane and turn over the lane speed (the lanes' piece starts and ends
    at rest: that is in the transits); a transit from the start (to the goal) to the nearer end of the unit, its
    horizontal and its vertical part one after the other, rest to rest (:func:`rest_to_rest_s`: a take-off climbs,
    then flies), with half of ``climb_s`` (the take-off and the landing). ``joined[i]``, where units ``i`` and
    ``i + 1`` are pieces of one lane, is the two flown as one: the "turn" between them is then the overlap of
    their run-out and run-in taken back (negative)."""
    v = vehicle

    def length(u: Lane) -> float:
        return float(np.linalg.norm(np.diff(u.path, axis=0), axis=1).sum())

    lengths = np.array([length(u) for u in units])
    joined = joined or [None] * max(len(units) - 1, 0)
    turn = np.array([length(j) - lengths[i] - lengths[i + 1] if j is not None else
                     float(np.linalg.norm(units[i + 1].path[0] - units[i].path[-1])) for i, j in enumerate(joined)])

    def transit(p: np.ndarray, up: bool) -> np.ndarray:
        ends = np.array([u.path[[0, -1]] for u in units])                       # (n, 2, 3)
        k = np.argmin(np.linalg.norm(ends - p, axis=2), axis=1)
        d = ends[np.arange(len(units)), k] - p
        rise = d[:, 2] if up else -d[:, 2]           # the vehicle climbs out to the lanes and descends home
        vertical = np.where(rise >= 0, rest_to_rest_s(np.abs(rise), v.max_speed_up, v.max_accel_up),
                            rest_to_rest_s(np.abs(rise), v.max_speed_down, v.max_accel_down))
        out: np.ndarray = (rest_to_rest_s(np.hypot(d[:, 0], d[:, 1]), v.max_speed_xy, v.max_accel_xy) + vertical
                           + climb_s / 2 + lane_speed / v.max_accel_xy)
        return out

    return UnitTimes(lengths / lane_speed, turn / lane_speed, transit(start, True), transit(goal, False))


def partition(times: UnitTimes, budget_s: float, inside: np.ndarray | None = None,
              flights: int | None = None) -> list[tuple[int, int]] | None:
    """The fewest contiguous flights ``(first, last)`` of the units each within ``budget_s``; among those the ones
    that cut fewest lanes (``inside[i]``: units ``i`` and ``i + 1`` are pieces of one lane), then whose longest
    flight is shortest; ``None`` when a unit alone does not fit. With ``flights``: exactly that many, the longest
    shortest (then the fewest lanes cut), whatever the budget.

    A dynamic programme over ``best[c][j]``, the best way to fly units ``0 .. j - 1`` in ``c`` flights: its key
    ``(c, lanes cut, longest)`` (or ``(longest, lanes cut, longest)`` for a given number of flights) and where its
    last flight starts; both orders are kept by extending a prefix (the cuts add up, the longest is a maximum)."""
    n = len(times.lane_s)
    inside = np.zeros(max(n - 1, 0), dtype=bool) if inside is None else inside
    limit = math.inf if flights is not None else budget_s
    cost = _costs(times, limit)
    if flights is None and not np.all(np.diag(cost) <= budget_s) or flights is not None and not 1 <= flights <= n:
        return None
    Key = tuple[float, int, float]
    best: dict[int, dict[int, tuple[Key, int]]] = {0: {0: ((0.0, 0, 0.0), 0)}}
    for c in range(1, (flights or n) + 1):
        best[c] = {}
        for j in range(c, n + 1):
            options: list[tuple[Key, int]] = []
            for i, (key, _) in best[c - 1].items():
                if i < j and cost[i, j - 1] <= limit:
                    cuts, longest = key[1] + int(i > 0 and inside[i - 1]), max(key[2], cost[i, j - 1])
                    options.append(((float(c), cuts, longest) if flights is None else (longest, cuts, longest), i))
            if options:
                best[c][j] = min(options)
        if flights is None and n in best[c]:
            break
    last = flights if flights is not None else max(best)
    if n not in best[last]:
        return None
    out, j = [], n
    for c in range(last, 0, -1):
        i = best[c][j][1]
        out.append((i, j - 1))
        j = i
    return out[::-1]


def _costs(times: UnitTimes, limit: float) -> np.ndarray:
    """``(n, n)`` the estimate of a flight of units ``i`` to ``j``, ``inf`` past the first beyond ``limit``."""
    n = len(times.lane_s)
    cost = np.full((n, n), math.inf)
    for i in range(n):
        for j in range(i, n):
            cost[i, j] = times.flight_s(i, j)
            if cost[i, j] > limit:
                break
    return cost


def cut_lane(lane: Lane, pieces: int) -> list[np.ndarray]:
    """The indices of ``lane``'s stations cut into ``pieces`` consecutive runs (as even as they come; each flown as
    :func:`lane_piece`)."""
    return np.array_split(np.arange(len(lane.stations)), min(max(pieces, 1), len(lane.stations)))


def piece(lane: Lane, stations: np.ndarray) -> Lane:
    """``lane`` itself when ``stations`` are all of its stations, else :func:`lane_piece`."""
    return lane if len(stations) == len(lane.stations) else lane_piece(lane, stations)


def untaken(lane: Lane, taken: np.ndarray, tol_m: float) -> list[Lane]:
    """The pieces of ``lane`` (:func:`lane_piece`) holding its stations farther than ``tol_m`` from every photo of
    ``taken`` ``(k, 3)``, one per run of consecutive such stations (none when every station was photographed)."""
    near = np.linalg.norm(lane.stations[:, None] - taken[None], axis=2).min(axis=1, initial=np.inf) <= tol_m
    left = np.flatnonzero(~near)
    if len(left) == len(lane.stations):
        return [lane]
    runs = np.split(left, np.flatnonzero(np.diff(left) > 1) + 1) if len(left) else []
    return [lane_piece(lane, run) for run in runs]


def lane_piece(lane: Lane, stations: np.ndarray) -> Lane:
    """The part of ``lane`` holding its stations ``stations`` (consecutive indices), from :data:`RUN_M` before the
    first to :data:`RUN_M` after the last along the lane's own path (its points, never off it)."""
    at = np.array([int(np.argmin(np.linalg.norm(lane.path - lane.stations[k], axis=1))) for k in stations[[0, -1]]])
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(lane.path, axis=0), axis=1))])
    lo = int(np.searchsorted(along, along[at[0]] - RUN_M, side="right")) - 1
    hi = int(np.searchsorted(along, along[at[1]] + RUN_M, side="left"))
    lo, hi = max(min(lo, at[0] - 1), 0), min(max(hi, at[1] + 1), len(lane.path) - 1)
    return Lane(lane.pitch_deg, lane.path[lo:hi + 1], lane.stations[stations])
