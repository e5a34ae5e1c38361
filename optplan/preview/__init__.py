"""The mission in a browser: ``preview.html``, one self-contained page that opens offline, with the scene in 3-D,
the plan view in latitude/longitude over the ground's hillshade, and a time slider along the trajectory
(``optplan view DIR``; ``optplan plan`` and ``optplan survey`` write it too).

Plotly draws it: its one script (about 4.6 MB) is inlined, WebGL draws the 3-D view, and its figures are built
from Python with the rest of the package.
"""

from optplan.preview.data import Preview, SurveyLayer, Track, preview_of_folder, preview_of_plan, preview_of_survey
from optplan.preview.page import PREVIEW_FILE, render_page, write_preview

__all__ = ["Preview", "Track", "SurveyLayer", "preview_of_plan", "preview_of_survey", "preview_of_folder",
           "render_page", "write_preview", "PREVIEW_FILE"]
