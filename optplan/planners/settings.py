"""Settings of the planners, as frozen dataclasses (units in each field's docstring)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from optplan.errors import InputError
from optplan.planners.registry import AUTO, METHODS, canonical_planner, planner_names

__all__ = ["SZSettings", "MIPSettings", "SearchSettings", "AutoSettings", "ShortenSettings", "planner_of",
           "settings_class"]


AUTO_SZ_TIME_S = 0.25
"""Wall-time budget of the safe-zone walk inside ``auto``, seconds."""


@dataclass(frozen=True)
class SZSettings:
    """Settings of the safe-zone planner (the paper's algorithm of staying in the safe zone)."""

    step_m: float = 0.2
    """Length of one step of the path, metres."""
    goal_tolerance_m: float = 0.05
    """The walk stops this close to the goal (the goal itself is then appended), metres."""
    connect_radius_m: float = 1.0
    """Within this distance of the goal the straight segment to it is tried (exact geometry), metres."""
    max_push: int = 12
    """Most push-backs along ``-grad U`` to bring a slid point back into the safe zone, per step."""
    follow_boundary: bool = True
    """Keep turning the same way around an obstacle until closer to the goal than where it was met (bug-style
    leave rule); ``False`` is the paper's plain greedy slide."""
    wall_tilt_deg: float = 45.0
    """The leave rule applies where the obstacle's normal (the field's gradient) is within this angle of the
    horizontal, degrees (3-D scenes; always in 2-D): against ground, slopes and the tops of obstacles the walk
    slides greedily over them."""
    max_iterations: int = 3000
    """Most steps of the walk."""
    no_progress_m: float = 18.0
    """Stop as stuck after walking this far (metres of path) without getting closer to the goal: the longest
    detour the walk may take around an obstacle."""
    revisit_limit: int = 6
    """Stop as oscillating when the walk enters the same cell (half a step wide) this many times."""
    max_repair_rounds: int = 12
    """Most rounds of inserting safe midpoints into segments that cut the clearance."""
    time_limit_s: float = 5.0
    """Wall-time budget of one run, seconds."""
    steps_per_hop: int | None = 1000
    """On a long hop the walk's lengths grow with it: when the straight start-goal distance exceeds
    ``steps_per_hop * step_m``, ``step_m``, ``goal_tolerance_m``, ``connect_radius_m``, ``no_progress_m`` and the
    longest push-back move are all multiplied by ``distance / (steps_per_hop * step_m)``, so that the straight walk
    takes ``steps_per_hop`` steps (a 1.8 km hop over terrain would otherwise need 9,000 steps of 0.2 m and run out of
    ``max_iterations``). Hops up to ``steps_per_hop * step_m`` (200 m by default) are walked as set; ``None``: never
    scaled. Safety does not depend on it: every segment is still checked by exact geometry."""

    def __post_init__(self) -> None:
        for key in ("step_m", "goal_tolerance_m", "no_progress_m"):
            _number(self, key, 0.0, strict=True)
        for key in ("connect_radius_m", "time_limit_s"):
            _number(self, key, 0.0)
        _number(self, "wall_tilt_deg", 0.0)
        _check(self, "wall_tilt_deg", self.wall_tilt_deg <= 90, "must be between 0 and 90 degrees")
        for key, low in (("max_push", 0), ("max_iterations", 1), ("revisit_limit", 1), ("max_repair_rounds", 0)):
            _integer(self, key, low)
        _flag(self, "follow_boundary")
        if self.steps_per_hop is not None:
            _integer(self, "steps_per_hop", 1)


@dataclass(frozen=True)
class MIPSettings:
    """Settings of the moving-independent-points planner."""

    n_points: int = 40
    """Points on the initial segment start -> goal, both included (>= 3)."""
    step_m: float = 0.08
    """Shortest distance a point moves per iteration, metres (see ``line_search_steps``)."""
    gradient_floor: float = 1e-6
    """Below this norm of ``grad U`` (1/m, in units of beta) the ring of candidates chooses the move."""
    normal_moves: bool = True
    """Move points normal to the path (the chord of their neighbours); ``False`` is the paper's plain gradient."""
    line_search_steps: int = 4
    """Step lengths ``h, 2h, 4h, ...`` (this many) tried at once along a moving point's direction: the point takes
    the shortest that reaches the safe zone, else the one of least field value when it is lower than the point's
    own (else ``h``); 1 is a fixed step ``h``."""
    shortcut: bool = True
    """On success, shorten the path by greedy exact-geometry shortcuts between its points (an addition to the
    paper: its moved points zigzag, since each moves on its own)."""
    bounds_margin_m: float | None = 0.0
    """Moved points keep this far inside the workspace bounds (at most half the extent), metres; ``None``: the
    scene's clearance. With a margin, points cannot slide along the floor under boxes that stand on it, which
    is how they get round the obstacles of ``paper-3d-blocked``: that scene then fails."""
    ring_points: int = 16
    """Candidates on the ring (a circle in 2-D; about twice as many on the sphere in 3-D)."""
    ring_radius_m: float = 0.5
    """Radius of the ring of candidates, metres."""
    max_iterations: int = 1500
    """Most iterations (all moving points move once per iteration)."""
    no_progress_iterations: int = 120
    """A point whose field value has not decreased for this many of its moves is stuck."""
    reversal_limit: int = 6
    """After this many reversals of its direction a point is moved by the ring instead of the gradient."""
    max_insert_rounds: int = 10
    """Most rounds of inserting midpoints into segments that cut the clearance."""
    max_points: int = 600
    """Most points of the path."""
    time_limit_s: float = 5.0
    """Wall-time budget of one run, seconds."""

    def __post_init__(self) -> None:
        for key in ("step_m", "ring_radius_m"):
            _number(self, key, 0.0, strict=True)
        for key in ("gradient_floor", "time_limit_s"):
            _number(self, key, 0.0)
        if self.bounds_margin_m is not None:
            _number(self, "bounds_margin_m", 0.0)
        for key, low in (("n_points", 3), ("line_search_steps", 1), ("ring_points", 4), ("max_iterations", 1),
                         ("no_progress_iterations", 1), ("reversal_limit", 1), ("max_insert_rounds", 0)):
            _integer(self, key, low)
        _integer(self, "max_points", self.n_points)
        for key in ("normal_moves", "shortcut"):
            _flag(self, key)


@dataclass(frozen=True)
class SearchSettings:
    """Settings of the lazy roadmap search (the fallback that does not get stuck, ``optplan/planners/search.py``)."""

    first_nodes: int = 256
    """Halton points of the first roadmap (doubled while no route is found), >= 16."""
    max_nodes: int = 1 << 15
    """Most Halton points: the finest roadmap before the search reports the goal unreachable."""
    radius_factor: float = 3.0
    """Nodes within ``radius_factor * (V / n)^(1/d)`` metres are joined (``V`` the volume of the flight bounds,
    ``n`` the points drawn); > 2.8, twice the dispersion of the sequence (``optplan/planners/search.py``)."""
    resolution_m: float | None = None
    """The roadmap is refined until its radius would fall below this, metres (> 0); ``None``: half the
    clearance."""
    time_limit_s: float = 20.0
    """Wall-time budget of one run, seconds, > 0."""
    refine_rounds: int = 1
    """After the first route, the roadmap doubles up to this many more times while a round shortens the route by
    at least ``refine_gain`` (>= 0; 0: the first route): a coarse roadmap's route may take a long way round."""
    refine_gain: float = 0.02
    """Least fraction of the route's length that a refinement round must gain to be followed by another (>= 0)."""
    refine_above: float = 1.1
    """A route at most this many times the straight line from start to goal is not refined (>= 1): a finer roadmap
    could gain at most the excess, and the shortening after the search takes most of it (on the 48-pillar forests
    of ``comparisons/suites/paths.yaml``, routes 1.02-1.06 times the line, a refinement round cost a fifth of the
    planner's time and gave no shorter path after the shortening)."""

    def __post_init__(self) -> None:
        _check(self, "first_nodes", self.first_nodes >= 16, "must be an integer >= 16")
        _integer(self, "refine_rounds", 0)
        _number(self, "refine_gain", 0.0)
        _number(self, "refine_above", 1.0)
        _check(self, "max_nodes", self.max_nodes >= self.first_nodes, "must be >= first_nodes")
        _check(self, "radius_factor", self.radius_factor > 2.8, "must be > 2.8 (twice the sequence's dispersion)")
        _check(self, "resolution_m", self.resolution_m is None or self.resolution_m > 0, "must be > 0 metres or None")
        _check(self, "time_limit_s", self.time_limit_s >= 0, "must be >= 0 seconds")


@dataclass(frozen=True)
class ShortenSettings:
    """Settings of the shortening pass after every planner (``optplan/planners/shorten.py``)."""

    margin: float = 0.5
    """Every change keeps the clearance plus this fraction of it (>= 0): room for the smoother's field constraint
    and for a jerk-limited trajectory round the corners (``optplan/planners/shorten.py`` has the measurements)."""
    first_pieces: int = 8
    """Pieces of the path's length at the first, coarsest subdivision (>= 1)."""
    levels: int = 3
    """Subdivision levels, each twice as fine as the last (>= 0; 0 keeps only the greedy shortcuts)."""
    sweeps: int = 8
    """Most even/odd sweeps of vertex moves at a level (>= 1)."""
    tolerance: float = 1e-3
    """A level's sweeps stop when a pair of them shortens the path by less than this fraction of its length (> 0;
    2e-4 gave paths at most 0.25 % shorter on the standard and path suites, for a tenth more planner time on the
    48-pillar forests)."""

    def __post_init__(self) -> None:
        _check(self, "margin", self.margin >= 0, "must be >= 0")
        _check(self, "first_pieces", self.first_pieces >= 1, "must be >= 1")
        _check(self, "levels", self.levels >= 0, "must be >= 0")
        _check(self, "sweeps", self.sweeps >= 1, "must be >= 1")
        _check(self, "tolerance", self.tolerance > 0, "must be > 0")


@dataclass(frozen=True)
class AutoSettings:
    """Settings of ``auto``: safe zone first, then moving points, then the roadmap search."""

    sz: SZSettings = field(default_factory=lambda: SZSettings(time_limit_s=AUTO_SZ_TIME_S))
    """Settings of the safe-zone attempt (its wall-time budget :data:`AUTO_SZ_TIME_S`: the search follows anyway,
    and a walk of thousands of steps among a thousand boxes would take seconds)."""
    mip: MIPSettings = field(default_factory=MIPSettings)
    """Settings of the moving-points attempt."""
    search: SearchSettings = field(default_factory=SearchSettings)
    """Settings of the roadmap search."""
    order: tuple[str, ...] = ("sz", "search", "mip")
    """Methods (names of :data:`~optplan.planners.registry.METHODS`) in the order they are tried until one
    succeeds; a method without a field here runs with its default settings. The safe zone, the paper's method, goes
    first; the search before moving points, since it is complete at its resolution and faster in clutter (moving
    points then run only where the search fails)."""
    compare_search: bool = True
    """After another method succeeds, run the search as well and keep the shorter of the two (shortened) paths: a
    gradient planner follows the field round an obstacle, possibly on its long side, where the roadmap's route
    is the shortest of its graph."""
    near_straight: float = 1.05
    """The search is not run for comparison when the first success is at most this many times the straight line
    from start to goal (>= 1): no path is shorter than that line, so the search could gain at most the excess."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "order", tuple(METHODS.canonical(m) for m in self.order))
        unknown = [m for m in self.order if m not in METHODS]
        _check(self, "order", bool(self.order) and not unknown,
               f"methods must be among {', '.join(METHODS)} (unknown: {unknown})")
        _check(self, "near_straight", self.near_straight >= 1, "must be >= 1")


    def method(self, name: str) -> Any:
        """The settings of method ``name``: this object's field of that name, else the method's defaults."""
        own, kind = getattr(self, name, None), METHODS[name].settings
        return own if isinstance(own, kind) else kind()


def settings_class(name: str) -> type:
    """The settings class of the planner ``name`` (any case) of :func:`optplan.planners.plan_path`.

    Raises
    ------
    UnknownPlugin
        For a name that is not a planner (the message lists them).
    """
    return AutoSettings if canonical_planner(name) == AUTO else METHODS[name].settings


def planner_of(settings: object) -> str | None:
    """The planner name whose settings class ``settings`` is an instance of, else ``None``."""
    return next((name for name in planner_names() if type(settings) is settings_class(name)), None)


def _check(settings: object, key: str, ok: bool, rule: str) -> None:
    """Refuse a setting at construction: :class:`~optplan.errors.InputError` naming the class, field and value."""
    if not ok:
        name = type(settings).__name__
        raise InputError(name, key, getattr(settings, key), rule)


def _number(settings: object, key: str, low: float, strict: bool = False) -> None:
    """A finite number at least (``strict``: above) ``low``."""
    v = getattr(settings, key)
    ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and (v > low or
                                                                                          (v == low and not strict))
    _check(settings, key, ok, f"must be a finite number {'>' if strict else '>='} {low:g}")


def _integer(settings: object, key: str, low: int) -> None:
    v = getattr(settings, key)
    _check(settings, key, isinstance(v, int) and not isinstance(v, bool) and v >= low, f"must be an integer >= {low}")


def _flag(settings: object, key: str) -> None:
    _check(settings, key, isinstance(getattr(settings, key), bool), "must be true or false")
