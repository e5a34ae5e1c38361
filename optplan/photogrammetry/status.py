"""How a survey ends (:class:`SurveyStatus`) and how its steps end it early (:class:`SurveyRefusal`): apart from
:mod:`~optplan.photogrammetry.result`, so that the steps (lanes, transits) need not import the result they are
part of."""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum

import numpy as np

__all__ = ["SurveyStatus", "SurveyRefusal"]


class SurveyStatus(StrEnum):
    """How a survey ended."""

    OK = "ok"
    GSD_UNREACHABLE = "refused: the GSD asked for needs the camera closer to the face than the clearance allows"
    OUT_OF_BOUNDS = "refused: the lanes at the standoff for this GSD leave the bounds"
    LANE_BLOCKED = "refused: a lane at the standoff for this GSD comes closer than the clearance to an obstacle"
    NO_TRANSIT = "no path: no safe transit between the start and the lanes"
    NO_TRAJECTORY = "no flyable trajectory: minimum snap could not fly the survey within the clearance and limits"
    PHOTO_LIMITS = "refused: the photos break the motion-blur or trigger-interval limit"
    COVERAGE_SHORT = "refused: the photos cover less of the target than asked for"
    TOO_LONG = "refused: the flight takes longer than the battery allows (max_flight_min)"
    MISSION_FAILED = ("rejected: the mission, replayed as PX4 flies it, does not take the photos planned or cannot be "
                      "flown safely")
    FLIGHT_FAILED = "rejected: the simulated flight (RotorPy) did not track the survey safely"
    REHEARSAL_SHORT = ("rejected: the rehearsal's model (the photos rendered and reconstructed by COLMAP) covers less "
                       "of the target than survey.rehearsal asks, or no model was made")


class SurveyRefusal(Exception):
    """Raised inside the survey's steps to end it with a status and a reason (caught by :func:`optplan.survey`),
    and where it can say so, the place (``where``, ENU metres) and the lanes planned before it (``lanes``, paths)."""

    def __init__(self, status: SurveyStatus, reason: str, where: np.ndarray | None = None,
                 lanes: Sequence[np.ndarray] = ()):
        super().__init__(reason)
        self.status, self.reason = status, reason
        self.where = None if where is None else np.asarray(where, dtype=float)
        self.lanes = tuple(lanes)
