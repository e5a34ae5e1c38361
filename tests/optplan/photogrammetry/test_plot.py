"""``survey.png`` cannot be misread (issue 34): legends off the data, a views scale that resolves 0 .. 6 and marks
the threshold, the face frame tied to ENU and a map with latitude and longitude, a refused survey drawn whole with the
place marked, titles whole. Drawn from the shipped sea cliff and from the box wall with a fence in front (refused)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
import yaml

import apf
from optplan import SurveyStatus, survey
from optplan.photogrammetry.plot import VIEWS_SHOWN, survey_figure
from tests.common import SCENES
from tests.figures import assert_nothing_cut, drawn


@pytest.fixture(scope="module")
def figures():
    ok = survey(SCENES / "sea-cliff-survey.yaml")
    assert ok.status is SurveyStatus.OK, ok.reason
    data = yaml.safe_load((SCENES / "wall-survey.yaml").read_text())
    data["obstacles"].append({"type": "box", "min": [3.0, -38, 0], "max": [3.2, 9, 25]})    # a fence in front
    refused = survey(apf.scene_from_dict(data, source="fence"))
    assert not refused.success and refused.refused_at is not None
    out = {"sea-cliff": (ok, survey_figure(ok)), "refused": (refused, survey_figure(refused))}
    yield out
    for _, fig in out.values():
        plt.close(fig)


def _panel(fig, word):
    return next(a for a in fig.axes if word in a.get_title())


@pytest.mark.parametrize("name", ["sea-cliff", "refused"])
def test_titles_are_whole_and_legends_are_off_the_data(figures, name):
    _, fig = figures[name]
    renderer = drawn(fig)
    for ax in fig.axes:
        if ax.get_title():
            box = ax.title.get_window_extent(renderer)
            assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1, ax.get_title()
        legend = ax.get_legend()
        if legend is not None:                    # under the axes: it covers no photo, no point of the target
            assert legend.get_window_extent(renderer).y1 <= ax.get_window_extent(renderer).y0 + 1
    assert_nothing_cut(fig)


def test_the_legend_covers_no_photo(figures):
    result, fig = figures["sea-cliff"]
    renderer = drawn(fig)
    track = _panel(fig, "the track in elevation")
    photos = next(c for c in track.collections if c.get_label().endswith(" photos"))
    xy = track.transData.transform(photos.get_offsets())
    box = track.get_legend().get_window_extent(renderer)
    assert len(xy) == len(result.photos)
    assert not np.any((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1))


def test_the_views_scale_resolves_0_to_6_and_marks_the_threshold(figures):
    result, fig = figures["sea-cliff"]
    cbar = next(a for a in fig.axes if a.get_gid() == "views-colorbar")
    labels = [t.get_text() for t in cbar.get_yticklabels()]
    assert labels == [str(k) for k in range(VIEWS_SHOWN)] + [f"{VIEWS_SHOWN}+"]
    need = result.coverage.min_views
    assert f"{need}+ needed" in cbar.get_ylabel()
    assert any(np.allclose(line.get_ydata(), need - 0.5) for line in cbar.get_lines())     # the threshold drawn
    views = _panel(fig, "coverage")
    sc = views.collections[0]
    colours = {tuple(np.round(c, 3)) for c in sc.cmap(sc.norm(np.arange(VIEWS_SHOWN + 1)))}
    assert len(colours) == VIEWS_SHOWN + 1                                                # one colour per count


@pytest.mark.parametrize("name", ["sea-cliff", "refused"])
def test_enu_axes_and_a_latitude_longitude_reference(figures, name):
    result, fig = figures[name]
    tg = result.target
    heading = _panel(fig, "s = t = 0 at").get_title()
    assert "m ENU (lat " in heading and "lon " in heading
    for ax in fig.axes:
        if ax.get_xlabel().startswith("s along the face"):
            assert "toward bearing" in ax.get_xlabel()
    track = _panel(fig, "the track in elevation")
    assert "ENU" in track.get_ylabel()
    plan_view = _panel(fig, "map (ENU")
    assert plan_view.get_xlabel().startswith("x east") and plan_view.get_ylabel().startswith("y north")
    assert f"lat {result.scene.origin.lat:.5f}" in plan_view.get_title()
    secondary = [c for c in plan_view.child_axes if getattr(c, "gid", None) == "latlon"]
    assert len(secondary) == 2
    assert "longitude" in secondary[0].get_xlabel() and "latitude" in secondary[1].get_ylabel()
    assert tg is not None


def test_a_refused_survey_is_drawn_whole_with_the_place_marked(figures):
    result, fig = figures["refused"]
    panels = [a for a in fig.axes if a.get_title() and a.get_gid() != "views-colorbar"]
    assert len(panels) == 4
    for ax in panels:
        assert "refused here" in ax.get_legend_handles_labels()[1]
        x0, x1 = ax.get_xlim()
        assert x1 - x0 > 1.0
    assert result.reason in fig._suptitle.get_text().replace("\n", " ")
