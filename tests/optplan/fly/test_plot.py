"""``flight.png``: long titles are wrapped, not cut at the figure's edge; 3-D scenes get top and side views with
equal scales. Drawn from made-up flights (no RotorPy needed)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from apf import load_scene  # noqa: E402
from optplan.fly import FlightResult, FlightStatus, plot_flight  # noqa: E402
from tests.common import SCENES  # noqa: E402


@pytest.fixture
def saved_figures(monkeypatch):
    figures = []
    save = Figure.savefig

    def recording(self, *args, **kwargs):
        figures.append(self)
        return save(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", recording)
    return figures


def _flight(scene, status):
    t = np.linspace(0, 5, 100)
    planned = np.linspace([*scene.start[:2], 1.5], [*scene.goal[:2], 1.5], len(t))
    flown = planned + 0.02 * np.sin(t)[:, None]
    return FlightResult(status=status, t=t, planned=planned, flown=flown,
                        tracking_error=np.linalg.norm(flown - planned, axis=1), tracking_bound_m=0.005,
                        tracking_error_mean_m=0.02, min_clearance_m=0.6, collision_margin_m=0.3,
                        vehicle="a-vehicle-profile-with-a-rather-long-name")


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d-blocked"])
def test_long_titles_are_wrapped_not_cut(name, tmp_path, saved_figures):
    scene = load_scene(SCENES / f"{name}.yaml")
    out = plot_flight(_flight(scene, FlightStatus.POOR_TRACKING), scene, tmp_path / "flight.png")
    assert out.stat().st_size > 20_000
    (fig,) = saved_figures
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    tight = fig.get_tightbbox(canvas.get_renderer())
    w, h = fig.get_size_inches()
    assert tight.x0 >= -0.01 and tight.y0 >= -0.01 and tight.x1 <= w + 0.01 and tight.y1 <= h + 0.01
    titles = " ".join(a.get_title().replace("\n", " ") for a in fig.axes)
    assert FlightStatus.POOR_TRACKING.value in titles              # the whole status, not its first 60 characters
    if scene.dimension == 3:
        views = [a for a in fig.axes if "view" in a.get_title()]
        assert len(views) == 2 and all(a.get_aspect() == 1.0 for a in views)
