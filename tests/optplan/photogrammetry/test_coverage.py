"""Coverage on a plane with a known answer (``optplan/photogrammetry/coverage.py``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import apf
from optplan.photogrammetry import CAMERAS, compute_coverage
from optplan.photogrammetry.spec import PolygonTarget
from optplan.photogrammetry.target import build_target

P4P = CAMERAS["dji-p4p"]
NORTH = math.pi / 2


def wall_scene(obstacles=()):
    """Open space south of a 10 m x 10 m target in the plane y = 0 (x 0..10, z 0..10), facing south."""
    return apf.scene_from_dict({"dimension": 3, "bounds": {"min": [-20, -30, 0], "max": [30, 5, 20]},
                                "start": [5, -20, 5], "goal": [5, -19, 5], "clearance": 0.5,
                                "obstacles": list(obstacles)})


def target(scene):
    return build_target(PolygonTarget(((0, 0, 0), (10, 0, 0), (10, 0, 10), (0, 0, 10))), scene)


def test_two_photos_cover_their_shared_footprint_exactly():
    # at depth 10/3 m a frame is 5 m wide and 10/3 m high: two photos from the same spot cover x 0..5, z 10/3..20/3
    scene = wall_scene()
    tg = target(scene)
    np.testing.assert_allclose(tg.n, [0, -1, 0], atol=1e-12)
    C = np.array([[2.5, -10 / 3, 5.0]] * 2)
    cov = compute_coverage(tg, C, np.full(2, NORTH), np.zeros(2), P4P, 0.01, scene)
    assert cov.fraction == pytest.approx(5 * (10 / 3) / 100, abs=0.01)
    inside = (tg.points[:, 0] < 4.9) & (np.abs(tg.points[:, 2] - 5) < 1.6)
    assert cov.covered[inside].all() and cov.views[inside].min() == 2
    assert cov.worst_gsd_m == pytest.approx(P4P.gsd_m(10 / 3))


def test_one_view_coarse_gsd_or_grazing_views_do_not_count():
    scene = wall_scene()
    tg = target(scene)
    one = compute_coverage(tg, np.array([[2.5, -10 / 3, 5.0]]), np.array([NORTH]), np.zeros(1), P4P, 0.01, scene)
    assert one.fraction == 0.0 and one.views.max() == 1
    two = np.array([[2.5, -10 / 3, 5.0]] * 2)
    assert compute_coverage(tg, two, np.full(2, NORTH), np.zeros(2), P4P, 0.5 * P4P.gsd_m(10 / 3),
                            scene).fraction == 0.0
    # from far to the side, looking back along the wall: every view beyond 60 degrees of the normal
    side = np.array([[-20.0, -3.0, 5.0]] * 2)
    yaw = math.atan2(3.0, 25.0)
    assert compute_coverage(tg, side, np.full(2, yaw), np.zeros(2), P4P, 0.05, scene).fraction == 0.0


def test_an_obstacle_in_between_hides_what_it_hides():
    # a 1 m thick box between the cameras and the left half of the frame, 1 m in front of the wall
    box = {"type": "box", "min": [0, -1.5, 0], "max": [2.5, -1.0, 10]}
    scene = wall_scene([box])
    tg = target(scene)
    C = np.array([[2.5, -10 / 3, 5.0]] * 2)
    cov = compute_coverage(tg, C, np.full(2, NORTH), np.zeros(2), P4P, 0.01, scene)
    # a point at x behind the box is hidden when the ray from x = 2.5 at depth 10/3 crosses the box's face at
    # y = -1: at x_hit = 2.5 + (x - 2.5) * (1 - 1/(10/3)) < 2.5, that is x < 2.5
    seen = tg.points[cov.covered]
    assert seen[:, 0].min() >= 2.5 - 0.15
    assert cov.fraction == pytest.approx(2.5 * (10 / 3) / 100, abs=0.01)
    assert cov.occluded_views > 0
