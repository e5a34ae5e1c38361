"""The clearance-to-threshold mapping: points in the safe zone keep the clearance, on boxes of many sizes and gammas."""

import numpy as np
import pytest

from apf import Box, SafeZone, face_distance, face_level, point_box_distance, scene_from_dict


def one_box_scene(size, gamma, clearance, d=3, beta=1.0):
    size = np.asarray(size, float)[:d]
    lo = 5.0 - size / 2
    return scene_from_dict({
        "dimension": d, "bounds": {"min": [0] * d, "max": [10] * d}, "start": [0.2] * d, "goal": [9.8] * d,
        "clearance": clearance, "field": {"beta": beta, "gamma": gamma},
        "obstacles": [{"type": "box", "min": lo.tolist(), "max": (lo + size).tolist()}]})


def test_face_level_and_distance_are_inverse():
    for beta, gamma, dist in [(1, 6, 0.3), (2, 4, 0.5), (0.5, 10, -0.1)]:
        assert np.isclose(face_distance(face_level(dist, beta, gamma), beta, gamma), dist)
    with pytest.raises(ValueError):
        face_distance(1.5, beta=1.0)


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("size", [(2, 2, 2), (0.3, 3, 3), (0.2, 0.2, 3), (5, 1, 0.5)])
@pytest.mark.parametrize("gamma", [3.0, 6.0, 20.0])
@pytest.mark.parametrize("clearance", [0.0, 0.3, 0.8])
def test_safe_points_keep_the_clearance(d, size, gamma, clearance):
    scene = one_box_scene(size, gamma, clearance, d)
    sz = SafeZone.from_scene(scene)
    rng = np.random.default_rng(0)
    box = scene.obstacles[0]
    # dense samples around the box, plus samples right at the grown box's corners and edges (the tight spots)
    X = rng.uniform(box.lo - clearance - 1.0, box.hi + clearance + 1.0, (40000, d))
    corners = np.array(np.meshgrid(*[[lo - clearance, hi + clearance] for lo, hi in zip(box.lo, box.hi, strict=True)]))
    corners = corners.reshape(d, -1).T
    X = np.vstack([X, corners[rng.integers(0, len(corners), 2000)] + rng.normal(0, 0.02, (2000, d))])
    safe = sz.contains(X)
    dist = point_box_distance(X, scene.geometry.lo, scene.geometry.hi)[:, 0]
    assert safe.any()
    assert dist[safe].min() >= clearance - 1e-12
    # and the conservatism at faces is what face_excess says (within the sampling of a ray)
    ray = box.center + np.outer(np.linspace(0, 3, 30001), np.eye(d)[0])
    ray[:, 0] = box.hi[0] + np.linspace(0, 3, 30001)
    first_safe = ray[np.argmax(sz.contains(ray)), 0] - box.hi[0]
    assert first_safe >= clearance
    if len(set(np.asarray(size)[:d])) == 1:   # a cube: every face alike, the ray's face is the largest excess
        assert abs(first_safe - clearance - sz.face_excess()[0]) < 2e-4


def test_several_boxes_add_up_and_stay_safe():
    scene = scene_from_dict({
        "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 4]}, "start": [0.5, 0.5, 1],
        "goal": [9.5, 9.5, 1], "clearance": 0.4, "field": {"beta": 1.0, "gamma": 6.0},
        "obstacles": [{"min": [2, 2, 0], "max": [3, 8, 3]}, {"min": [3.6, 2, 0], "max": [4.6, 8, 3], "beta": 2},
                      {"min": [6, 1, 0], "max": [6.3, 9, 4], "gamma": 12}]})
    sz = SafeZone.from_scene(scene)
    X = np.random.default_rng(1).uniform([0, 0, 0], [10, 10, 4], (100000, 3))
    safe = sz.contains(X)
    assert point_box_distance(X[safe], scene.geometry.lo, scene.geometry.hi).min() >= 0.4


def test_margin_is_checked():
    with pytest.raises(ValueError, match="margin"):
        SafeZone.from_scene(one_box_scene((1, 1, 1), 6, 0.3), margin=1.5)


def test_inflated_box():
    b = Box(np.zeros(2), np.ones(2)).inflated(0.5)
    np.testing.assert_allclose(b.lo, [-0.5, -0.5])
    np.testing.assert_allclose(b.hi, [1.5, 1.5])
