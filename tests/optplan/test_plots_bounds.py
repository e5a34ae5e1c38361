"""Issue 28: ``plot.png`` of any plan is drawn in bounded time and memory, written exactly where asked, and its
figure closed even when the write fails."""

from __future__ import annotations

import dataclasses
import os

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import pytest

from optplan import plan
from optplan.plots import MAX_PLOT_SAMPLES, plot_plan
from tests.common import SCENES
from tests.figures import image_size


@pytest.fixture(scope="module")
def paper_2d():
    result = plan(SCENES / "paper-2d.yaml", planner="sz")
    assert result.success
    return result


def _slowed(result, k: float):
    traj = result.minsnap.trajectory.time_scaled(k)
    return dataclasses.replace(result, minsnap=dataclasses.replace(result.minsnap, trajectory=traj))


@pytest.mark.parametrize("k", [1.0, 100.0, 10_000.0])
def test_a_long_flight_is_drawn_with_at_most_max_plot_samples(tmp_path, saved_figures, paper_2d, k):
    slow = _slowed(paper_2d, k)
    out = plot_plan(slow, tmp_path / "plot.png")
    assert out == tmp_path / "plot.png" and image_size(out)[0] > 1000
    (fig,) = saved_figures
    lines = [line for ax in fig.axes for line in ax.get_lines() if line.get_label() == "minimum snap"]
    assert lines and all(200 <= len(line.get_xdata()) <= MAX_PLOT_SAMPLES for line in lines)


def test_the_file_is_the_one_named_and_the_figure_is_closed_on_a_write_error(tmp_path, paper_2d):
    before = set(plt.get_fignums())
    target = tmp_path / "plot"                 # no suffix: still PNG, under that name
    assert plot_plan(paper_2d, target) == target and target.read_bytes()[:4] == b"\x89PNG"
    assert not (tmp_path / "plot.png").exists()
    with pytest.raises(OSError):
        plot_plan(paper_2d, tmp_path)          # a folder
    if os.path.exists("/dev/full"):
        with pytest.raises(OSError):
            plot_plan(paper_2d, "/dev/full")
    assert set(plt.get_fignums()) == before
