"""The one result type of the planning stage and its status enum."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

import apf

__all__ = ["PlannerStatus", "PlannerResult"]


class PlannerStatus(StrEnum):
    """How a planner ended. Only :attr:`OK` is a success; the other values read as sentences."""

    OK = "ok"
    STUCK = "stuck in a local minimum: no progress towards the goal"
    OSCILLATING = "oscillating: the planner keeps revisiting the same places without progress"
    ITERATION_LIMIT = "stopped: iteration limit reached before the goal"
    TIME_LIMIT = "stopped: time limit reached before the goal"
    UNREACHABLE = "goal unreachable: no route at the roadmap's finest resolution"
    CLEARANCE = "path breaks the clearance: a segment comes closer to an obstacle than required"
    OUT_OF_BOUNDS = "path leaves the workspace bounds"
    GROUND = "path comes closer to the ground than the ground clearance"
    FIELD_ERROR = "failed: evaluating the field raised an error"


@dataclass(frozen=True)
class PlannerResult:
    """A planner's polyline and how it was obtained.

    Attributes
    ----------
    path : numpy.ndarray
        ``(n, d)`` polyline, metres, from ``scene.start`` to ``scene.goal``; on failure the best partial path found
        (it starts at the start and is never empty).
    status : PlannerStatus
        Why the planner stopped; success only when every segment keeps the clearance (exact geometry), the path
        ends exactly at the goal and stays inside the bounds.
    planner : str
        The planner that was asked for (``"auto"``, ``"sz"``, ...).
    method : str
        The method that produced ``path`` (``"sz"``, ``"mip"``, ``"search"``).
    iterations : int
        Iterations of the method's main loop (summed over attempts for ``auto``).
    field_evaluations : int
        Number of points at which ``U`` and/or ``grad U`` were evaluated.
    build_time_s : float
        Wall time building the safe zone and the batched CasADi functions, seconds.
    solve_time_s : float
        Wall time of the planning loops, seconds.
    min_clearance_m : float
        Exact minimum distance of the polyline's segments to the boxes, metres (``inf`` without obstacles).
    extras : dict
        Details: ``"detail"`` (a sentence with numbers), ``"attempts"`` for ``auto`` (one entry per tried method).
    """

    path: np.ndarray
    status: PlannerStatus
    planner: str
    method: str
    iterations: int
    field_evaluations: int
    build_time_s: float
    solve_time_s: float
    min_clearance_m: float
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the status is :attr:`PlannerStatus.OK`."""
        return self.status is PlannerStatus.OK

    @property
    def length_m(self) -> float:
        """Length of the polyline, metres."""
        return apf.path_length(self.path)

    @property
    def detail(self) -> str:
        """Why the planner ended as it did, a sentence with numbers (empty when there is nothing to add)."""
        return str(self.extras.get("detail", ""))

    @property
    def attempts(self) -> tuple[dict[str, Any], ...]:
        """For ``auto``: one entry per method tried (``method``, ``status``, ``detail``), in order; else empty."""
        return tuple(self.extras.get("attempts", ()))

    @property
    def points_length_m(self) -> float | None:
        """For moving independent points: the length through the points themselves before the final path was
        drawn, metres; ``None`` for the other methods."""
        return self.extras.get("points_length_m")
