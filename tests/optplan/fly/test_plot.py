"""``flight.png``: long titles are wrapped, not cut at the figure's edge; 3-D scenes get top and side views with
equal scales. Drawn from made-up flights (no RotorPy needed)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from apf import load_scene
from optplan.fly import FlightResult, FlightStatus, plot_flight
from tests.common import SCENES
from tests.figures import assert_nothing_cut


def _flight(scene, status):
    t = np.linspace(0, 5, 100)
    planned = np.linspace([*scene.start[:2], 1.5], [*scene.goal[:2], 1.5], len(t))
    flown = planned + 0.02 * np.sin(t)[:, None]
    return FlightResult(status=status, t=t, planned=planned, flown=flown,
                        tracking_error=np.linalg.norm(flown - planned, axis=1), tracking_bound_m=0.1, clearance_m=0.4,
                        tracking_error_mean_m=0.02, min_clearance_m=0.6, collision_margin_m=0.3,
                        vehicle="a-vehicle-profile-with-a-rather-long-name")


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d-blocked"])
def test_long_titles_are_wrapped_not_cut(name, tmp_path, saved_figures):
    scene = load_scene(SCENES / f"{name}.yaml")
    out = plot_flight(_flight(scene, FlightStatus.POOR_TRACKING), scene, tmp_path / "flight.png")
    assert out.stat().st_size > 20_000
    (fig,) = saved_figures
    assert_nothing_cut(fig)
    titles = " ".join(a.get_title().replace("\n", " ") for a in fig.axes)
    assert FlightStatus.POOR_TRACKING.value in titles              # the whole status, not its first 60 characters
    if scene.dimension == 3:
        views = [a for a in fig.axes if "view" in a.get_title()]
        assert len(views) == 2 and all(a.get_aspect() == 1.0 for a in views)


def test_the_margin_is_what_is_left_and_the_threshold_is_named(tmp_path, saved_figures):
    """``flight.png`` once said "margin 0.300 m" for the threshold (clearance − tracking bound): it names the
    threshold as such, and the margin is what is left above it."""
    scene = load_scene(SCENES / "paper-3d-blocked.yaml")
    plot_flight(_flight(scene, FlightStatus.OK), scene, tmp_path / "flight.png")
    (fig,) = saved_figures
    title = next(a.get_title() for a in fig.axes if "margin" in a.get_title())
    assert "collision threshold 0.300 m (clearance 0.4 − tracking bound 0.1 m)" in title
    assert "margin left = least distance − threshold = 0.300 m" in title    # 0.6 flown − 0.3
    assert "least distance flown 0.600 m" in title
    texts = [t.get_text() for a in fig.axes if a.get_legend() for t in a.get_legend().get_texts()]
    assert "tracking bound 0.1 m (what is judged)" in texts
    assert any(t.startswith("clearance band") and "0.4 m" in t for t in texts)
    assert_nothing_cut(fig)
