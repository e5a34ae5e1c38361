"""The smoother's one result type and its status."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

__all__ = ["SmootherStatus", "SmootherResult"]


class SmootherStatus(StrEnum):
    """How the smoothing stage ended; every value but ``OK`` reads as a sentence."""

    OK = "ok"
    SOLVER_FAILED = "solver failed: kept the planner's path"
    CLEARANCE_LOST = "clearance lost between samples: kept the planner's path"
    OUT_OF_BOUNDS = "the smoothed path left the workspace: kept the planner's path"
    TIME_CAP = "the smoother reached its time cap: kept the planner's path"


@dataclass(frozen=True)
class SmootherResult:
    """What :meth:`Smoother.solve` returns, whatever happened.

    Attributes
    ----------
    path : numpy.ndarray
        ``(N, d)`` smoothed path, metres, with the vertical take-off and landing legs of a low start or goal
        before and after it (``(N + 2, d)`` for both); the planner's path unchanged when the status is not ``OK``.
    status : SmootherStatus
        ``OK`` only when the returned path was smoothed, keeps the clearance by exact geometry (segments
        included) and stays inside the workspace.
    solver : str
        The solver name (as in :func:`available_solvers`).
    iterations : int
        Solver iterations, summed over the densification rounds.
    objective : float
        Objective value of the last solve (see :class:`Smoother` for the program).
    build_time_s : float
        Seconds spent building CasADi functions and solvers for this result (0 when everything was reused).
    solve_time_s : float
        Seconds spent in the solver calls, summed over the rounds.
    min_clearance_m : float
        Exact minimum distance of the returned polyline (segments included) to any obstacle, metres.
    smoothness_before, smoothness_after : float
        Bending energy (:func:`bending_energy`, 1/m) of the input path resampled to N points, and of the
        returned path (both without the vertical take-off and landing legs of a low start or goal).
    length_before_m, length_after_m : float
        Length of the input polyline and of the returned polyline, metres (after <= before: the smoother may not
        make the path longer).
    extras : dict
        The solver's own statistics (``return_status``, ``iter_count``, ``t_wall_total``, ``success`` ...) and
        the smoother's (``rounds``, ``samples_per_segment``, ``detail``; ``lam_g`` the constraint multipliers of
        the last successful solve, ordered as in :class:`SmoothingProblem`).
    """

    path: np.ndarray
    status: SmootherStatus
    solver: str
    iterations: int
    objective: float
    build_time_s: float
    solve_time_s: float
    min_clearance_m: float
    smoothness_before: float
    smoothness_after: float
    length_before_m: float
    length_after_m: float
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the path was smoothed and keeps the clearance."""
        return self.status is SmootherStatus.OK

    @property
    def return_status(self) -> str | None:
        """The NLP solver's own return status (e.g. IPOPT's ``"Solve_Succeeded"``), ``None`` when it did not run."""
        return self.extras.get("return_status")

    @property
    def message(self) -> str:
        """The status as a sentence, with the solver's detail when there is one."""
        detail = self.extras.get("detail")
        return f"{self.status.value} ({detail})" if detail and not self.success else self.status.value
