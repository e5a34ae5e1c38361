"""Exact box geometry: known cases and properties on random boxes (hypothesis)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from apf import path_collides, path_min_clearance, point_box_distance, polyline_clearance, segment_box_distance

LO = np.array([[0.0, 0.0, 0.0]])
HI = np.array([[1.0, 2.0, 3.0]])


def test_point_distance_known_cases():
    pts = np.array([[2.0, 1.0, 1.0],      # 1 m out of the +x face
                    [0.5, 1.0, 1.5],      # centre: 0.5 m deep (nearest face x)
                    [2.0, 3.0, 4.0],      # beyond the corner (1, 2, 3) by (1, 1, 1)
                    [1.0, 1.0, 1.0]])     # on the surface
    np.testing.assert_allclose(point_box_distance(pts, LO, HI)[:, 0], [1.0, -0.5, np.sqrt(3), 0.0])


def test_segment_distance_known_cases():
    a = np.array([[-1.0, 3.0, 1.0], [-1.0, 1.0, 1.0], [2.0, 3.0, 4.0], [3.0, -1.0, 1.0]])
    b = np.array([[2.0, 3.0, 1.0], [2.0, 1.0, 1.0], [4.0, 5.0, 6.0], [3.0, 5.0, 1.0]])
    # parallel to a face 1 m away; through the middle (0.5 m deep at best); moving away from a corner;
    # parallel to an edge, 2 m from the +x face
    np.testing.assert_allclose(segment_box_distance(a, b, LO, HI)[:, 0], [1.0, -0.5, np.sqrt(3), 2.0])


def test_polyline_and_collision():
    path = np.array([[-1.0, -1.0, 1.0], [-1.0, 3.0, 1.0], [2.0, 3.0, 1.0]])
    assert np.isclose(path_min_clearance(path, LO, HI), 1.0)
    assert not path_collides(path, LO, HI, clearance=0.99)
    assert path_collides(path, LO, HI, clearance=1.01)
    # a chord that cuts the corner although both end points are far away
    cut = np.array([[-1.0, 1.0, 1.0], [0.5, 3.5, 1.0]])
    assert polyline_clearance(cut, LO, HI)[0] < 0.4
    assert point_box_distance(cut, LO, HI).min() > 0.9


def test_2d_and_no_boxes():
    lo, hi = np.array([[0.0, 0.0]]), np.array([[1.0, 1.0]])
    assert np.isclose(path_min_clearance(np.array([[-1.0, -1.0], [-1.0, 2.0]]), lo, hi), 1.0)
    assert path_min_clearance(np.array([[0.0, 0.0], [1.0, 1.0]]), np.zeros((0, 2)), np.zeros((0, 2))) == np.inf


coords = st.floats(-5, 5, allow_nan=False)
boxes = st.tuples(st.lists(coords, min_size=3, max_size=3), st.lists(st.floats(0.05, 4), min_size=3, max_size=3))
points = st.lists(coords, min_size=3, max_size=3)


@settings(max_examples=200, deadline=None)
@given(box=boxes, p=points)
def test_sign_of_point_distance(box, p):
    lo = np.array([box[0]])
    hi = lo + np.array([box[1]])
    p = np.array([p])
    d = point_box_distance(p, lo, hi)[0, 0]
    inside = bool(np.all(p > lo) and np.all(p < hi))
    if inside:
        assert d <= 0
    else:
        assert d >= 0
        clamped = np.clip(p, lo, hi)      # nearest point of the box, by construction
        assert np.isclose(d, np.linalg.norm(p - clamped))


@settings(max_examples=200, deadline=None)
@given(box=boxes, a=points, b=points)
def test_segment_distance_is_the_minimum_over_the_segment(box, a, b):
    lo = np.array([box[0]])
    hi = lo + np.array([box[1]])
    a, b = np.array([a]), np.array([b])
    exact = segment_box_distance(a, b, lo, hi)[0, 0]
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    sampled = point_box_distance(a + t * (b - a), lo, hi)[:, 0]
    assert exact <= sampled.min() + 1e-9                       # never above any sampled point
    step = np.linalg.norm(b - a) / 2000
    assert exact >= sampled.min() - step - 1e-9                # and attained within one sample step


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.sampled_from([2, 3, 10, 200]), d=st.sampled_from([2, 3]))
def test_pruned_path_minimum_is_the_minimum_over_all_segments(seed, n, d):
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0, 6, (5, d))
    hi = lo + rng.uniform(0.2, 2.0, (5, d))
    path = np.cumsum(rng.normal(scale=0.3, size=(n, d)), axis=0) + rng.uniform(0, 6, d)
    every = polyline_clearance(path, lo, hi)
    value, i = path_min_clearance(path, lo, hi, return_index=True)
    assert value == every.min() and every[i] == value
