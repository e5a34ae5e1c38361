"""The Ramer-Douglas-Peucker simplifier: plain, with a chord predicate, and the clearance-judged waypoints."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from optplan.errors import InputError
from optplan.minsnap.waypoints import select_waypoints, simplify_polyline
from tests.optplan.minsnap.paths import scene_path


def _distance_to_polyline(p, poly):
    best = np.full(len(p), np.inf)
    for a, b in zip(poly[:-1], poly[1:], strict=True):
        ab = b - a
        s = np.clip((p - a) @ ab / max(float(ab @ ab), 1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(p - (a + s[:, None] * ab), axis=1))
    return best


@pytest.mark.parametrize("dim", [2, 3])
def test_plain_simplifier_keeps_every_point_within_the_tolerance(dim):
    rng = np.random.default_rng(dim)
    pts = np.cumsum(rng.normal(size=(200, dim)) * 0.2, axis=0)
    keep = simplify_polyline(pts, 0.3)
    assert keep[0] == 0 and keep[-1] == len(pts) - 1 and np.all(np.diff(keep) > 0)
    assert 2 < keep.size < len(pts)
    assert _distance_to_polyline(pts, pts[keep]).max() <= 0.3 + 1e-12
    # the same as the setpoints' own decimation (which is to switch to this function)
    from optplan.setpoints.mission import decimate
    np.testing.assert_array_equal(keep, decimate(pts, 0.3))


def test_chord_predicate_splits_chords_it_rejects():
    pts = np.column_stack([np.linspace(0, 10, 11), np.zeros(11)])    # collinear: plain RDP keeps the ends
    np.testing.assert_array_equal(simplify_polyline(pts, 0.1), [0, 10])
    seen = []

    def short(i, j):
        seen.extend(zip(i.tolist(), j.tolist(), strict=True))
        return j - i <= 3

    keep = simplify_polyline(pts, 0.1, short)
    assert keep[0] == 0 and keep[-1] == 10 and np.all(np.diff(keep) <= 3)
    assert (0, 10) in seen
    assert np.all(short(keep[:-1], keep[1:]))


def test_simplifier_edge_cases_and_bad_input():
    np.testing.assert_array_equal(simplify_polyline(np.zeros((1, 3)), 0.1), [0])
    np.testing.assert_array_equal(simplify_polyline(np.zeros((0, 3)), 0.1), np.zeros(0, int))
    np.testing.assert_array_equal(simplify_polyline(np.array([[0.0, 0], [1, 1], [2, 0]]), 0.0), [0, 1, 2])
    with pytest.raises(InputError, match="tolerance"):
        simplify_polyline(np.zeros((3, 2)), -1.0)
    with pytest.raises(InputError, match="tolerance"):
        simplify_polyline(np.zeros((3, 2)), float("nan"))
    with pytest.raises(InputError, match="points"):
        simplify_polyline(np.zeros(3), 0.1)


def test_waypoint_chords_keep_the_clearance():
    scene = apf.load_scene("scenes/paper-2d.yaml")
    path = scene_path(scene.name)
    idx = select_waypoints(path, scene, 5.0)   # a tolerance that alone keeps 2
    assert simplify_polyline(path, 5.0).size == 2 and idx.size > 2
    for i, j in zip(idx[:-1], idx[1:], strict=True):
        assert scene.geometry.path_clearance(path[[i, j]]) >= scene.clearance
