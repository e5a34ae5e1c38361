"""The one judge (apf/judge.py) and the obstacle set it asks (apf/obstacles/__init__.py)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import apf.judge
from apf import TOLERANCE_M, ArgumentError, judge_path, scene_from_dict
from apf.judge import CLIMB_RADIUS_M, Problem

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


def test_below_the_band_only_in_the_climb_and_descent_columns():
    """Issue 13: a low start (goal) allows the vertical climb (descent) within CLIMB_RADIUS_M of its x-y only."""
    scene = _scene(start=[1, 1, 0.05], goal=[9, 9, 0.0], ground_clearance=1.0)
    up, down = scene.takeoff_point.tolist(), scene.landing_point.tolist()
    assert judge_path(scene, [scene.start, up, [1, 9, 1.5], [9, 9, 1.5], down, scene.goal]).ok
    assert judge_path(scene, scene.start).ok and judge_path(scene, [[1, 1, 0.5]]).ok
    r = CLIMB_RADIUS_M
    assert judge_path(scene, [scene.start, [1 + r * 0.99, 1, 0.5], [1 + r * 0.99, 1, 1.0], [1, 9, 1.5]]).ok
    leaves = judge_path(scene, [scene.start, [1 + r * 1.01, 1, 0.5], [1, 9, 1.5]])
    assert leaves.problem is Problem.GROUND and leaves.segment == 0 and "climb column of the start" in leaves.detail
    assert f"{r * 1.01:.3f} m from that x-y" in leaves.detail and "0.950 m lower than 1.000 m" in leaves.detail
    # a segment that crosses the band: only its part below the band is judged (it ends in the column here)
    assert judge_path(scene, [scene.start, [1.3, 1, 0.95], [1.5, 1, 1.05]]).ok   # crosses the band at x = 1.4
    assert not judge_path(scene, [scene.start, [1.3, 1, 0.95], [3, 1, 1.05]]).ok  # at x = 2.15
    # below the start's own height, or along the floor, or low near the other endpoint's x-y: not a column
    assert judge_path(scene, [scene.start, [1, 1, 0.01], up]).problem is Problem.GROUND
    assert judge_path(scene, [scene.start, [1, 9, 0.05], [1, 9, 1.5]]).problem is Problem.GROUND
    assert judge_path(scene, [[9, 9, 0.5], [9, 9, 1.5]]).ok and "descent column of the goal" in \
        judge_path(scene, [[9, 9, 1.5], [9.8, 9, 0.3]]).detail
    assert judge_path(scene, [[1, 1, 1.5], [1, 1, 1 - 2 * TOLERANCE_M]]).ok     # in the start's column
    high = _scene(ground_clearance=1.0)                                          # no low endpoint: no column
    v = judge_path(high, [[1, 1, 2], [1, 1, 0.9]])
    assert v.problem is Problem.GROUND and "column" not in v.detail and "floor" in v.detail
    assert judge_path(high, [[1, 1, 2], [1, 1, 1 - TOLERANCE_M / 2]]).ok
    assert judge_path(scene, [[1, 1, 1.0], [1, 1, -0.1]]).problem is Problem.BOUNDS   # under the floor


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 100_000))
def test_the_column_rule_agrees_with_dense_points(seed):
    """A segment passes the ground rule exactly when its dense points each pass it (up to the sampling)."""
    rng = np.random.default_rng(seed)
    scene = _scene(start=[1, 1, 0.05], goal=[9, 9, 0.3], ground_clearance=1.0, obstacles=[])
    c = scene.start if rng.random() < 0.5 else scene.goal
    a = np.array([*(c[:2] + rng.uniform(-0.8, 0.8, 2)), rng.uniform(0, 1.6)])
    b = np.array([*(c[:2] + rng.uniform(-0.8, 0.8, 2)), rng.uniform(0, 1.6)])
    dense = a + np.linspace(0, 1, 401)[:, None] * (b - a)
    each = [apf.judge.bounds_problem(scene, p) is None for p in dense]
    assert judge_path(scene, [a, b]).ok == all(each)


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


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_path_clearance_in_clutter_prunes_by_grown_boxes_and_stays_exact(seed):
    """Many boxes and cylinders (a k-d tree proposes the pairs): the least value and its segment are those of every
    segment's exact distance, on a path that skims the obstacles and on one that enters them."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for c in rng.uniform([2, 2], [18, 18], (90, 2)):
        w = rng.uniform(0.2, 0.8)
        obstacles.append({"type": "box", "min": [*(c - w), 0], "max": [*(c + w), float(rng.uniform(1, 5))]}
                         if rng.random() < 0.6 else
                         {"type": "cylinder", "center": c.tolist(), "radius": w, "z": [0, float(rng.uniform(1, 5))]})
    scene = scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [20, 20, 5]}, "start": [0.1, 0.1, 4.9],
                             "goal": [19.9, 19.9, 4.9], "clearance": 0.3, "obstacles": obstacles})
    geo = scene.geometry
    walk = np.clip(rng.uniform([0, 0, 0], [20, 20, 5]) + np.cumsum(rng.normal(0, 0.3, (300, 3)), axis=0),
                   [0, 0, 0], [20, 20, 5])
    for path in (walk, rng.uniform([0, 0, 0], [20, 20, 5], (int(rng.integers(3, 40)), 3))):
        least, i = geo.path_clearance(path, return_index=True)
        per_segment = geo.polyline_clearance(path)
        assert np.isclose(least, per_segment.min(), atol=1e-12) and np.isclose(per_segment[i], least, atol=1e-12)
        assert np.array_equal(geo.segments_keep(path[:-1], path[1:], 0.3), per_segment >= 0.3)


# ------------------------------------------------------------------------------------- what is not a path (issue 28)
NOT_PATHS = [
    [[np.nan, 0, 0]], [[1, 1, 2], [np.inf, 1, 2]], [[1, 1, -np.inf]], [[0, 0]], [[0, 0, 0, 0]], [], [[]],
    np.zeros((0, 3)), np.zeros((2, 3, 1)), np.zeros((3, 2)), "abc", b"abc", [["a", "b", "c"]], [["1", "1", "2"]],
    [[1, 2, 3], [1, 2]], None, [[None, 1, 2]], [[True, False, True]], [[1 + 1j, 1, 2]], {"x": 1}, 5.0,
    [[1, 1, {}]], np.array([[1, 1, 2]], dtype=object),
]


@pytest.mark.parametrize("path", NOT_PATHS, ids=lambda p: repr(p)[:30])
def test_what_is_not_a_path_is_refused_never_judged(path):
    scene = _scene()
    for judge in (judge_path, apf.judge.effective_clearance, apf.judge.bounds_problem):
        with pytest.raises(ArgumentError, match="path"):
            judge(scene, path)


def test_nan_is_refused_where_it_once_failed_on_the_ground_with_a_nan_clearance():
    with pytest.raises(ArgumentError, match=r"point 1 is \[1.0, nan, 2.0\]: every coordinate must be finite"):
        judge_path(_scene(), [[1, 1, 2], [1, np.nan, 2]])


@pytest.mark.parametrize("margin", [np.nan, np.inf, -0.1, "0.1", None, True])
def test_a_margin_that_would_lower_the_clearance_is_refused(margin):
    with pytest.raises(ArgumentError, match="margin"):
        judge_path(_scene(), [[1, 1, 2], [1, 9, 2]], margin=margin)


def test_the_scene_must_be_a_scene():
    for scene in (None, BASE, "scenes/paper-3d.yaml"):
        with pytest.raises(ArgumentError, match="apf.Scene"):
            judge_path(scene, [[1, 1, 2]])


def test_one_point_and_every_numeric_dtype_are_judged():
    scene = _scene()
    assert judge_path(scene, [1, 1, 2]).ok and judge_path(scene, np.array([[1, 1, 2]], dtype=np.int8)).ok
    assert judge_path(scene, np.array([[1, 1, 2], [1, 9, 2]], dtype=np.float32)).ok


@pytest.mark.parametrize("seed", range(3))
def test_random_arrays_are_judged_or_refused_never_a_raw_error(seed):
    """Random shapes, dtypes and non-finite entries: a verdict with a finite clearance, or an ArgumentError."""
    rng = np.random.default_rng(seed)
    scene = _scene()
    for _ in range(60):
        shape = tuple(int(k) for k in rng.integers(0, 5, size=rng.integers(1, 4)))
        a = rng.uniform(-2, 12, size=shape)
        if a.size and rng.random() < 0.3:
            a.flat[rng.integers(a.size)] = rng.choice([np.nan, np.inf, -np.inf])
        kind = rng.choice(["float", "int", "str", "list"])
        value = np.where(np.isfinite(a), a, 0).astype(int) if kind == "int" else a.astype(str) if kind == "str" else \
            a.tolist() if kind == "list" else a
        try:
            v = judge_path(scene, value)
        except ArgumentError:
            continue
        assert np.asarray(value).shape[-1:] == (3,) and np.all(np.isfinite(np.asarray(value, dtype=float)))
        assert isinstance(v.ok, bool) and not np.isnan(v.min_clearance_m)


@pytest.mark.parametrize("name", ["paper-3d", "pylons", "sea-cliff", "trap-3d", "paper-2d"])
def test_segments_pass_is_the_judge_of_each_segment(name):
    """segments_pass (many chords at once) answers what judge_path answers of each segment alone."""
    from apf.judge import segments_pass
    from tests.common import SCENES

    scene = apf.load_scene(SCENES / f"{name}.yaml")
    rng = np.random.default_rng(7)
    lo, hi = scene.bounds_min - 0.5, scene.bounds_max + 0.5
    a = rng.uniform(lo, hi, size=(150, scene.dimension))
    b = a + rng.normal(0.0, (hi - lo) / 8, size=a.shape)
    a[:20] = scene.start                                   # from the start too
    want = [judge_path(scene, np.array([p, q])).ok for p, q in zip(a, b, strict=True)]
    np.testing.assert_array_equal(segments_pass(scene, a, b), want)
