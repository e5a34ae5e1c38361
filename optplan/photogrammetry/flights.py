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
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from optplan.folder import MAX_FLIGHTS
from optplan.photogrammetry.camera import MAX_BLUR_PX, shutter_hint
from optplan.photogrammetry.lanes import RUN_M, Lane, LanePlan, round_down
from optplan.photogrammetry.spec import SurveySpec
from optplan.photogrammetry.status import SurveyRefusal, SurveyStatus
from optplan.vehicle import VehicleProfile

__all__ = ["UnitTimes", "unit_times", "rest_to_rest_s", "partition", "split", "cut_lane", "piece", "untaken",
           "lane_piece", "duration", "too_long_reason", "MAX_FLIGHTS", "PIECE", "FEWER", "PRIOR_SCALES"]

PIECE = 0.25
"""Lanes are cut for the split into pieces of at most this fraction of a flight (a flight may end within a lane
where that saves a flight; a split at the end of a lane is preferred)."""
PRIOR_SCALES = (1.2, 1.25)
"""What minimum snap's flights take over the estimates before any is planned (transits, lanes): the least of what
the surveys of ``comparisons/bench_flights.py`` and the tests took (transits 1.02 to 1.34, lanes 1.21 to 1.55),
so that a survey a little longer than a battery is split in the first round rather than planned whole first."""
FEWER = 0.2
"""One flight fewer than a split that fits is planned when its estimate is over the budget by at most this fraction
(the estimates are bounds scaled by the flights planned, not the flights)."""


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
    return replace(lane, path=lane.path[lo:hi + 1], stations=lane.stations[stations])


def split(units: list[Lane], times: Callable[[list[Lane], list[Lane | None] | None], UnitTimes], budget: float,
          spec: SurveySpec, lanes: LanePlan,
          flights: int | None = None) -> list[tuple[tuple[tuple[int, int, int], ...], list[Lane]]] | None:
    """The flights of the split (:func:`partition`), each ``(key, its lanes or pieces of lanes)``, on the estimates
    ``times(units, joined)`` (:func:`unit_times`, scaled): the lanes cut into pieces (:func:`cut_lane`) of at most
    :data:`PIECE` of a flight, and more where a piece does not fit a flight of its own. With ``flights``: that many,
    the longest shortest, or ``None`` when its estimate is beyond the budget by more than :data:`FEWER`.

    Raises
    ------
    SurveyRefusal
        ``TOO_LONG`` (with what would work) when the transits to a lane and back alone take more than 90 % of
        ``budget``, when one photo station cannot be flown on its own, or when more than :data:`MAX_FLIGHTS` would
        be needed.
    """
    alone = times(units, None)
    cut: list[tuple[int, np.ndarray]] = []          # (unit, the indices of its stations)
    for k, unit in enumerate(units):
        room = budget - alone.out_s[k] - alone.home_s[k]
        if room <= 0.1 * budget:
            raise SurveyRefusal(SurveyStatus.TOO_LONG, too_long_reason(
                f"needs {duration(alone.out_s[k] + alone.home_s[k])} to reach its lane {k} and come back alone "
                f"(take-off, transits and landing), more than 90 % of the {duration(budget)} a flight may take "
                f"(max_flight_min {spec.max_flight_min:g} less the {spec.reserve:.0%} reserve): take off nearer "
                "the face (the scene's start), or give a larger battery (--max-flight-min) or less reserve "
                "(--reserve)", lanes, spec, battery=False))
        pieces = max(1, math.ceil(alone.lane_s[k] / room), math.ceil(alone.lane_s[k] / (PIECE * budget)))
        while True:             # a piece's run-in and run-out lengthen it: more pieces until each one fits
            parts = cut_lane(unit, pieces)
            t = times([piece(unit, p) for p in parts], None)
            if pieces >= len(unit.stations) or all(t.flight_s(i, i) <= budget for i in range(len(parts))):
                break
            pieces += 1
        cut += [(k, p) for p in parts]
    pairs = list(zip(cut, cut[1:], strict=False))
    t = times([piece(units[k], p) for k, p in cut], [piece(units[a], np.r_[p, q]) if a == b else None
                                                      for (a, p), (b, q) in pairs])
    inside = np.array([a == b for (a, _), (b, _) in pairs], dtype=bool)
    if flights is not None:
        chosen = partition(t, budget, inside, flights)
        if chosen is None or max(t.flight_s(i, j) for i, j in chosen) > (1 + FEWER) * budget:
            return None
        return [_group(units, cut[i:j + 1]) for i, j in chosen]
    chosen = partition(t, budget, inside)
    if chosen is None:
        need = max(t.flight_s(i, i) for i in range(len(cut))) / (1 - spec.reserve) / 60
        raise SurveyRefusal(SurveyStatus.TOO_LONG, too_long_reason(
            f"cannot fly one photo station of a lane within the {duration(budget)} a flight may take (a battery of "
            f"at least --max-flight-min {math.ceil(need * 10) / 10:g} with the {spec.reserve:.0%} reserve would "
            "fly each station on its own)", lanes, spec))
    if len(chosen) > MAX_FLIGHTS:
        raise SurveyRefusal(SurveyStatus.TOO_LONG, too_long_reason(
            f"needs {len(chosen)} flights (more than {MAX_FLIGHTS}) within the {duration(budget)} a flight may take",
            lanes, spec))
    return [_group(units, cut[i:j + 1]) for i, j in chosen]


def _group(units: list[Lane], cut: list[tuple[int, np.ndarray]]) -> tuple[tuple[tuple[int, int, int], ...],
                                                                          list[Lane]]:
    """A flight's key and lanes from its pieces: the pieces of one lane that fall in one flight flown as one."""
    merged: dict[int, np.ndarray] = {}
    for k, p in cut:
        merged[k] = np.concatenate([merged[k], p]) if k in merged else p
    key = tuple((k, int(p[0]), int(p[-1])) for k, p in merged.items())
    return key, [piece(units[k], p) for k, p in merged.items()]


def duration(seconds: float) -> str:
    """``seconds`` in minutes, or seconds below a minute."""
    return f"{seconds / 60:.1f} min" if seconds >= 60 else f"{seconds:.0f} s"


def too_long_reason(what: str, lanes: LanePlan, spec: SurveySpec, battery: bool = True) -> str:
    """Why the survey does not fit the battery (``what`` it does), and what would shorten it: what holds the lane
    speed (a shorter shutter only where the blur limit holds it, with the speed it would allow); with ``battery``
    first a larger battery or less reserve."""
    out = f"the survey {what}" + ("; give a larger battery (--max-flight-min) or less reserve (--reserve)"
                                   if battery else "")
    limits, speed, cam = lanes.speed_limits_mps, lanes.speed_mps, spec.camera
    held = lanes.held_by
    if held == "blur":
        others = {k: v for k, v in limits.items() if k != "blur"}
        nxt = min(others, key=others.__getitem__)
        shutter = round_down(cam.shutter_s * limits["blur"] / others[nxt])
        return (f"{out}; or shorten the exposure: the lanes fly {speed:.2f} m/s, held by the blur limit of "
                f"{MAX_BLUR_PX:g} px with the {cam.shutter_s:g} s shutter: a shutter of {shutter} s "
                f"({shutter_hint(shutter)}) would let them fly {others[nxt]:.2f} m/s, where the {nxt} limit holds "
                "them")
    if held == "trigger interval":
        return (f"{out}; the lanes fly {speed:.2f} m/s, held by the camera's trigger interval "
                f"{cam.min_trigger_interval_s:g} s over the photo spacing {lanes.photo_spacing_m:.2f} m: less front "
                f"overlap (--overlap, or survey.overlap.front, now {spec.front:g}) spaces the photos further")
    return f"{out}; the lanes fly {speed:.2f} m/s, the vehicle's max_speed_xy"
