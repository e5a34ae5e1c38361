"""Photogrammetry surveys (``optplan survey``): photographs of a cliff face in safe flights, as many as the battery
needs (``docs/survey.md``).

>>> from optplan import survey, write_survey
>>> result = survey("scenes/sea-cliff-survey.yaml")
>>> result.success, result.summary()["survey"]["coverage"]

Names are imported on first use, as in :mod:`optplan`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from apf.plugins import lazy_names

if TYPE_CHECKING:
    from optplan.photogrammetry.camera import CAMERAS, Camera
    from optplan.photogrammetry.coverage import Coverage, compute_coverage
    from optplan.photogrammetry.mission import SurveyMission, replay_folder
    from optplan.photogrammetry.outputs import write_survey
    from optplan.photogrammetry.photos import Photos
    from optplan.photogrammetry.result import SurveyResult
    from optplan.photogrammetry.resume import Resume, read_resume
    from optplan.photogrammetry.run import survey
    from optplan.photogrammetry.spec import SurveySpec, survey_spec
    from optplan.photogrammetry.status import SurveyStatus

__all__ = ["CAMERAS", "Camera", "Coverage", "Photos", "SurveyResult", "SurveySpec", "SurveyStatus",
           "SurveyMission", "Resume", "compute_coverage", "read_resume", "replay_folder", "survey", "survey_spec",
           "write_survey"]

__getattr__, __dir__ = lazy_names(__name__, {
    "camera": ("CAMERAS", "Camera"), "coverage": ("Coverage", "compute_coverage"), "outputs": ("write_survey",),
    "mission": ("SurveyMission", "replay_folder"), "photos": ("Photos",), "result": ("SurveyResult",),
    "resume": ("Resume", "read_resume"),
    "run": ("survey",), "spec": ("SurveySpec", "survey_spec"),
    "status": ("SurveyStatus",),
}, globals())
