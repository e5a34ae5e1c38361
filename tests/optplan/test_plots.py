"""``plot.png`` as the user makes it (``optplan plan SCENE --out DIR``): equal scales, top and side views of 3-D
scenes, start and goal on top, speed and acceleration panels scaled to the data, the clearance band in the legend,
nothing cut at the figure's edge."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from apf import load_scene, point_box_distance
from optplan.cli import main
from tests.common import SCENES
from tests.figures import assert_nothing_cut, band_rings, collection, drawn, image_size


def _plan(name, tmp_path, saved_figures):
    out = tmp_path / name
    assert main(["plan", str(SCENES / f"{name}.yaml"), "--out", str(out)]) == 0
    png = out / "plot.png"
    assert png.is_file() and png.stat().st_size > 50_000
    fig = next(f for f in saved_figures if any(a.get_title().startswith("vehicle") for a in f.axes))
    return fig, png, load_scene(SCENES / f"{name}.yaml")


def _axes(fig, word):
    return next(a for a in fig.axes if word in a.get_title())


def test_3d_plan_has_top_and_side_views_with_equal_scales(tmp_path, saved_figures):
    fig, png, scene = _plan("paper-3d-blocked", tmp_path, saved_figures)
    top, side = _axes(fig, "top view"), _axes(fig, "side view")
    assert top.get_aspect() == 1.0 and side.get_aspect() == 1.0
    assert side.get_ylim() == pytest.approx((0, 4)) and side.get_xlim() == pytest.approx((0, 10))
    assert side.get_ylabel().startswith("z")
    # the side view shows the trajectory's true heights (a perspective once made a flat path look as if it climbed)
    (snap,) = [line for line in side.get_lines() if line.get_label() == "minimum snap"]
    z = np.loadtxt(tmp_path / "paper-3d-blocked" / "setpoints.csv", delimiter=",", skiprows=1)[:, 3]
    assert min(snap.get_ydata()) == pytest.approx(z.min(), abs=0.05)
    assert max(snap.get_ydata()) == pytest.approx(z.max(), abs=0.05)
    assert sum(a.name == "3d" for a in fig.axes) == 1                    # the perspective view besides
    assert_nothing_cut(fig)
    assert image_size(png)[0] >= 1600


def test_3d_start_is_drawn_over_the_boxes(tmp_path, saved_figures):
    fig, _, scene = _plan("trap-3d", tmp_path, saved_figures)        # the start sits inside a lidded box
    for ax in (_axes(fig, "top view"), _axes(fig, "side view")):
        (start,) = [line for line in ax.get_lines() if line.get_label() == "start"]
        boxes = collection(ax, "obstacles")
        assert start.get_zorder() > boxes.get_zorder() and boxes.get_alpha() < 0.5
    persp = next(a for a in fig.axes if a.name == "3d")
    assert persp.computed_zorder is False
    boxes = collection(persp, "obstacles")
    assert len(boxes.get_paths()) == 6 * len(scene.obstacles)             # every face of every box
    start = next(c for c in persp.collections if c.get_label() == "start")
    assert boxes.get_alpha() < 0.5 and boxes.get_zorder() < start.get_zorder()


def test_speed_panels_are_scaled_to_the_data_and_each_curve_has_only_its_own_limits(tmp_path, saved_figures):
    fig, _, _ = _plan("paper-3d-blocked", tmp_path, saved_figures)
    speed = next(a for a in fig.axes if a.get_ylabel().startswith("horizontal speed"))
    peak = np.max(speed.get_lines()[0].get_ydata())
    assert peak < 6 and speed.get_ylim()[1] < 1.5 * peak      # was 12.6: the 12 m/s limit squashed a 3 m/s curve
    texts = [t.get_text() for t in speed.get_legend().get_texts()]
    assert texts == ["horizontal speed", "max horizontal speed 12 m/s: off the chart (above)"]
    vertical = next(a for a in fig.axes if a.get_ylabel().startswith("vertical speed"))
    texts = [t.get_text() for t in vertical.get_legend().get_texts()]
    assert "max climb speed 3 m/s (up)" in texts and "max descent speed 1.5 m/s (down)" in texts
    assert not any("horizontal" in t for t in texts)         # the climb limit is not drawn across horizontal speed
    accel = next(a for a in fig.axes if a.get_ylabel().startswith("horizontal acceleration"))
    assert accel.get_ylim()[1] < 6


def test_2d_plan_names_the_safe_zone_and_draws_the_judged_band(tmp_path, saved_figures):
    fig, _, scene = _plan("paper-2d", tmp_path, saved_figures)
    ax = _axes(fig, "paper-2d")
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("safe-zone boundary") and "planners" in t for t in texts)
    assert any(t.startswith("clearance band") and "judged" in t for t in texts)
    bands = band_rings(ax)
    assert len(bands) == len(scene.obstacles)
    for ring, box in zip(bands, scene.obstacles, strict=True):         # exactly `clearance` from its box
        d = point_box_distance(ring, box.lo[None], box.hi[None])[:, 0]
        np.testing.assert_allclose(d, scene.clearance, atol=1e-9)
    # the colourbar is as tall as the axes
    drawn(fig)
    cbar = next(a for a in fig.axes if a.get_ylabel().startswith("U ("))
    assert cbar.get_position().height == pytest.approx(ax.get_position().height, rel=1e-3)
    assert ax.get_aspect() == 1.0
    assert_nothing_cut(fig)


def test_field_slices_a_3d_scene(tmp_path, saved_figures, capsys):
    png = tmp_path / "x.png"
    assert main(["field", str(SCENES / "paper-3d-blocked.yaml"), "--slice", "z=1.5", "--slice", "x=5",
                 "--plot", str(png)]) == 0
    assert png.is_file() and image_size(png)[0] >= 1500
    (fig,) = saved_figures
    z, x = _axes(fig, "slice z = 1.5 m"), _axes(fig, "slice x = 5 m")
    assert z.get_aspect() == 1.0 and x.get_aspect() == 1.0
    assert z.get_xlim() == pytest.approx((0, 10)) and x.get_ylim() == pytest.approx((0, 4))
    assert len(z.collections) >= 2                         # the field (a mesh) and the safe-zone contour
    assert len([line for line in z.get_lines() if line.get_gid() == "clearance-band"]) == 3
    assert sum(a.name == "3d" for a in fig.axes) == 1       # where the slices cut
    assert_nothing_cut(fig)


def test_field_default_slice_is_at_the_start_height(tmp_path, saved_figures):
    scene = load_scene(SCENES / "paper-3d.yaml")
    assert main(["field", str(SCENES / "paper-3d.yaml"), "--plot", str(tmp_path / "f.png")]) == 0
    (fig,) = saved_figures
    assert _axes(fig, f"slice z = {scene.start[2]:g} m").get_aspect() == 1.0


@pytest.mark.parametrize(("scene", "text", "problem"), [("paper-3d", "w=1", "AXIS x, y or z"),
                                                         ("paper-3d", "z=", "AXIS x, y or z"),
                                                         ("paper-3d", "z=9", "outside the scene's bounds"),
                                                         ("paper-2d", "z=1", "for 3-D scenes")])
def test_field_bad_slice_exits_2(scene, text, problem, tmp_path, capsys):
    assert main(["field", str(SCENES / f"{scene}.yaml"), "--slice", text, "--plot", str(tmp_path / "f.png")]) == 2
    assert problem in capsys.readouterr().err and not (tmp_path / "f.png").exists()


# ---- issue 34: pictures that cannot be misread ---------------------------------------------------------------
LIMIT_NAMES = ("max horizontal speed", "max climb speed", "max descent speed", "max horizontal acceleration",
               "max upward acceleration", "max downward acceleration")


@pytest.fixture(scope="module")
def plan_figures():
    """``plan_figure`` of shipped scenes: boxes, boxes above which the path goes, pylons, terrain (a DEM)."""
    from optplan import plan
    from optplan.plots import plan_figure

    out = {}
    for name in ("paper-3d", "paper-3d-blocked", "pylons", "hills-3arcsec"):
        result = plan(SCENES / f"{name}.yaml")
        assert result.success, (name, result.reason)
        out[name] = (result, plan_figure(result))
    yield out
    import matplotlib.pyplot as plt

    for _, fig in out.values():
        plt.close(fig)


SCENE_NAMES = ("paper-3d", "paper-3d-blocked", "pylons", "hills-3arcsec")


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_every_limit_judged_is_named_with_its_value(plan_figures, name):
    result, fig = plan_figures[name]
    texts = [t.get_text() for a in fig.axes if a.get_legend() for t in a.get_legend().get_texts()]
    v = result.vehicle
    for label, value in zip(LIMIT_NAMES, (v.max_speed_xy, v.max_speed_up, v.max_speed_down, v.max_accel_xy,
                                          v.max_accel_up, v.max_accel_down), strict=True):
        assert any(t.startswith(f"{label} {value:g} ") for t in texts), (label, texts)
    assert any(("clearance band" in t or "ground clearance" in t) and f"{result.scene.clearance:g} m" in t
               for t in texts), texts
    heading = " ".join(a.get_title() for a in fig.axes).replace("\n", " ")
    for word in ("tilt", "jerk", "thrust", "body rate"):
        assert word in heading
    assert f"max {v.max_tilt_deg:g} deg" in heading


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_titles_are_whole(plan_figures, name):
    _, fig = plan_figures[name]
    drawn(fig)
    for ax in fig.axes:
        box = ax.title.get_window_extent()
        if ax.get_title():
            assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1, ax.get_title()
    assert_nothing_cut(fig)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_no_path_is_drawn_plain_inside_an_obstacle_it_does_not_enter(plan_figures, name):
    """In the top and side views, a path's plain line never lies on an obstacle's silhouette (the plan is clear, so
    it enters none); where its projection falls on one, the path is dashed (passes above, below, in front, behind)."""
    from matplotlib.path import Path as MplPath

    from apf.plot import AXIS_NAMES

    result, fig = plan_figures[name]
    scene = result.scene
    views = [a for a in fig.axes if "view" in a.get_title() and a.get_title().endswith(")") and a.name != "3d"]
    assert len(views) == 2
    dashed = 0
    for ax in views:
        plane = ax.get_title().split("(")[-1].rstrip(")").replace("-", "")
        axes = tuple(AXIS_NAMES.index(c) for c in plane)
        polys = [p for o in scene.obstacles if not (o.ground and 2 in axes) for p in o.outlines(axes)]
        plain = [line for line in ax.get_lines() if line.get_gid() == "path"]
        assert len(plain) == 3                                # planner, smoothed, minimum snap
        for line in plain:
            xy = np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float)
            xy = xy[np.isfinite(xy).all(axis=1)]
            for poly in polys:
                assert not MplPath(poly).contains_points(xy).any(), (name, plane, line.get_label())
        dashed += sum(line.get_gid() == "path-passing" for line in ax.get_lines())
    if name == "paper-3d-blocked":                            # over the middle box, in front of the others
        assert dashed >= 2
        top = next(a for a in views if "top view" in a.get_title())
        assert any(t.get_gid() == "passing-label" and t.get_text().startswith("z ") for t in top.texts)
        assert any(t.get_gid() == "obstacle-extent" and t.get_text().strip().startswith("z 0") for t in top.texts)


def test_the_ground_is_drawn_under_the_track_in_a_side_view(plan_figures):
    """A DEM scene's side view shows the ground's height under the track (not the silhouette of the whole ground
    along the line of sight, which hides every track in front of a hill)."""
    result, fig = plan_figures["hills-3arcsec"]
    side = next(a for a in fig.axes if "side view" in a.get_title())
    (ground,) = [line for line in side.get_lines() if line.get_gid() == "ground-under-track"]
    (snap,) = [line for line in side.get_lines() if line.get_label() == "minimum snap"]
    assert len(ground.get_ydata()) == len(snap.get_ydata())
    assert np.all(np.asarray(ground.get_ydata()) < np.asarray(snap.get_ydata(), dtype=float) + 1e-6)
    assert collection(side, "obstacles") is None              # no silhouette of the hills
