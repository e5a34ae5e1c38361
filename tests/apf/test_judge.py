"""The one judge (apf/judge.py) and the obstacle set it asks (apf/obstacles/__init__.py)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from apf import TOLERANCE_M, judge_path, scene_from_dict
from apf.judge import Problem

BASE = {"bounds": {"min": [0, 0, 0], "max": [10, 10, 5]}, "start": [1, 1, 2], "goal": [9, 9, 2],
        "clearance": 0.5, "obstacles": [{"type": "box", "min": [4, 4, 0], "max": [6, 6, 3]},
                                        {"type": "cylinder", "center": [8, 3], "radius": 0.5, "z": [0, 4]}]}


def _scene(**changes):
    return scene_from_dict({**BASE, **changes})


def test_a_path_around_the_obstacles_passes_and_its_clearance_is_exact():
    scene = _scene()
    v = judge_path(scene, [[1, 1, 2], [1, 9, 2], [9, 9, 2]])
    assert v.ok and v.problem is None and v.min_clearance_m == scene.geometry.path_clearance([[1, 1, 2], [1, 9, 2],
                                                                                              [9, 9, 2]])


def test_the_clearance_is_judged_on_segments_with_one_tolerance():
    scene = _scene()
    v = judge_path(scene, [[1, 1, 2], [9, 9, 2]])                 # through the box
    assert not v.ok and v.problem is Problem.CLEARANCE and v.min_clearance_m < 0 and "enters" in v.detail
    y = 6 + 0.5 - TOLERANCE_M / 2                                 # half a tolerance short of the clearance: passes
    assert judge_path(scene, [[1, y, 2], [9, y, 2]]).ok
    y = 6 + 0.5 - 2 * TOLERANCE_M
    assert judge_path(scene, [[1, y, 2], [9, y, 2]]).problem is Problem.CLEARANCE


def test_bounds_and_the_floor():
    scene = _scene()
    assert scene.ground_clearance == 0.5 and scene.flight_bounds_min[2] == 0.5
    v = judge_path(scene, [[1, 1, 2], [1, 9, 0.2], [9, 9, 2]])
    assert v.problem is Problem.GROUND and "floor" in v.detail
    assert judge_path(scene, [[1, 1, 2], [1, 11, 2]]).problem is Problem.BOUNDS
    low = _scene(start=[1, 1, 0.1], ground_clearance=2.0)      # a start on the ground never lowers the rule
    assert low.flight_bounds_min[2] == 2.0 and low.low_start and low.takeoff_point.tolist() == [1, 1, 2.0]


def test_terrainless_2d_scenes_have_no_floor_rule():
    scene = scene_from_dict({"bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 1], "goal": [9, 9],
                             "clearance": 0.3, "obstacles": [{"type": "cylinder", "center": [5, 5], "radius": 1}]})
    assert np.array_equal(scene.flight_bounds_min, scene.bounds_min)
    assert not judge_path(scene, [[1, 1], [9, 9]]).ok and judge_path(scene, [[1, 1], [1, 9], [9, 9]]).ok


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_path_clearance_is_the_least_over_every_segment(seed):
    rng = np.random.default_rng(seed)
    scene = _scene()
    path = rng.uniform([0, 0, 0], [10, 10, 5], (int(rng.integers(2, 12)), 3))
    geo = scene.geometry
    assert np.isclose(geo.path_clearance(path), geo.polyline_clearance(path).min(), atol=1e-12)
    keep = geo.segments_keep(path[:-1], path[1:], scene.clearance)
    assert np.array_equal(keep, geo.segment_distance(path[:-1], path[1:]) >= scene.clearance)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000))
def test_long_paths_prune_points_by_lipschitz_bounds_and_stay_exact(seed):
    """Above COARSE_POINTS points, exact distances are taken only where the least value may be."""
    rng = np.random.default_rng(seed)
    scene = _scene()
    steps = rng.normal(0, 0.05, (3000, 3))
    path = np.clip(np.array([5.0, 1.0, 2.0]) + np.cumsum(steps, axis=0), [0, 0, 0], [10, 10, 5])
    geo = scene.geometry
    least, i = geo.path_clearance(path, return_index=True)
    per_segment = geo.polyline_clearance(path)
    assert np.isclose(least, per_segment.min(), atol=1e-12) and np.isclose(per_segment[i], least, atol=1e-12)


def test_point_test_agrees_with_the_exact_distance_for_boxes_and_cylinders():
    scene = _scene()
    test = scene.geometry.point_test(scene.clearance)
    P = np.random.default_rng(3).uniform([0, 0, 0], [10, 10, 5], (400, 3))
    assert [test(p) for p in P] == list(scene.geometry.distance(P) >= scene.clearance)


def test_point_test_of_a_terrain_refuses_points_within_the_clearance_above_it():
    import pytest

    pytest.importorskip("coal")
    from apf import load_scene

    scene = load_scene("scenes/sea-cliff.yaml")
    test = scene.geometry.point_test(scene.clearance)
    P = np.random.default_rng(4).uniform(scene.bounds_min, scene.bounds_max, (300, 3))
    d = scene.geometry.distance(P)
    got = np.array([test(p) for p in P])
    above = d > 0
    assert np.array_equal(got[above], d[above] >= scene.clearance)
