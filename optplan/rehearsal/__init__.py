"""The rehearsal of a survey: its photos rendered from the scene's own surface and reconstructed by COLMAP, so that
the geologist knows before flying whether they make a model (``optplan rehearse DIR``, ``docs/rehearsal.md``).

Rendered photos are an upper bound on what real photos give: no lens distortion, blur, noise, exposure change,
vegetation or water.
"""

from optplan.photogrammetry.spec import RehearsalRequirement
from optplan.rehearsal.render import OrthoTexture, RockTexture, load_orthophoto
from optplan.rehearsal.result import RehearsalResult, RehearsalSettings, RehearsalStatus, default_cache
from optplan.rehearsal.run import rehearse, rehearse_photos

__all__ = ["rehearse", "rehearse_photos", "RehearsalSettings", "RehearsalRequirement", "RehearsalResult",
           "RehearsalStatus", "RockTexture", "OrthoTexture", "load_orthophoto", "default_cache"]
