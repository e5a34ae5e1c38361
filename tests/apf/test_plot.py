"""Scene pictures render headless, in 2-D and 3-D, with paths."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from apf import load_scene, plot_scene, point_box_distance
from tests.common import SCENES
from tests.figures import band_rings, collection, obstacle_outlines


def test_2d_and_3d_pictures(tmp_path):
    for name in ("paper-2d", "paper-3d-blocked"):
        scene = load_scene(SCENES / f"{name}.yaml")
        path = np.linspace(scene.start, scene.goal, 5)
        ax = plot_scene(scene, {"straight": path})
        out = tmp_path / f"{name}.png"
        ax.figure.savefig(out)
        plt.close(ax.figure)
        assert out.stat().st_size > 10_000


def test_rounded_rectangle_is_the_box_grown_by_a_disc():
    from apf.plot import rounded_rectangle

    lo, hi = np.array([1.0, 2.0]), np.array([3.0, 2.5])
    ring = rounded_rectangle(lo, hi, 0.4)
    d = point_box_distance(ring, lo[None], hi[None])[:, 0]
    np.testing.assert_allclose(d, 0.4, atol=1e-12)
    assert np.allclose(ring[0], ring[-1])                       # closed
    assert ring[:, 0].min() == pytest.approx(0.6) and ring[:, 1].max() == pytest.approx(2.9)


def test_2d_colourbar_is_as_tall_as_the_axes():
    scene = load_scene(SCENES / "paper-2d.yaml")
    ax = plot_scene(scene)
    fig = ax.figure
    fig.canvas.draw()
    cbar = next(a for a in fig.axes if a is not ax)
    assert cbar.get_position().height == pytest.approx(ax.get_position().height, rel=1e-3)
    assert ax.get_aspect() == 1.0
    plt.close(fig)


def test_3d_views_have_equal_scales_and_start_on_top():
    from apf.plot import plot_view

    scene = load_scene(SCENES / "trap-3d.yaml")
    for plane, lim in (("xy", (0, 10)), ("xz", (0, 5)), ("yz", (0, 5))):
        ax = plot_view(scene, {"straight": np.linspace(scene.start, scene.goal, 5)}, plane=plane)
        assert ax.get_aspect() == 1.0 and ax.get_ylim() == pytest.approx(lim)
        (start,) = [line for line in ax.get_lines() if line.get_label() == "start"]
        boxes = collection(ax, "obstacles")
        assert boxes.get_alpha() < 0.5 and boxes.get_zorder() < start.get_zorder()
        assert len(obstacle_outlines(ax)) == len(band_rings(ax)) == len(scene.obstacles)
        plt.close(ax.figure)


def test_slice_band_is_the_exact_section_of_the_grown_box():
    from apf.plot import plot_slice

    scene = load_scene(SCENES / "paper-3d-blocked.yaml")       # boxes up to z = 3.2 and 4.0, clearance 0.4
    ax = plot_slice(scene, "z", 3.5, resolution=40)
    bands = [line for line in ax.get_lines() if line.get_gid() == "clearance-band"]
    assert len(bands) == 3
    low = scene.obstacles[0]                                      # 0.3 m below the plane: radius sqrt(0.4² - 0.3²)
    ring = np.column_stack([bands[0].get_xdata(), bands[0].get_ydata()])
    d = point_box_distance(ring, low.lo[None, :2], low.hi[None, :2])[:, 0]
    np.testing.assert_allclose(d, np.sqrt(0.4**2 - 0.3**2), atol=1e-12)
    assert len(ax.patches) == 2                                   # only the two tall boxes are cut by the plane
    assert ax.get_aspect() == 1.0 and "slice z = 3.5" in ax.get_title()
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("safe-zone boundary") for t in texts) and any(t.startswith("clearance band") for t in texts)
    plt.close(ax.figure)
