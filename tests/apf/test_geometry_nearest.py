"""The bounded-memory distance queries against the dense arrays they replace: the same numbers, on random boxes
(a few, many, one far larger than the rest), points and segments (degenerate and short ones included), in 2-D
and 3-D, and blocked computations equal to one block."""

from __future__ import annotations

import numpy as np
import pytest

from apf import geometry, path_min_clearance, point_box_distance, polyline_clearance, segment_box_distance
from apf.geometry import nearest_box_distance, nearest_segment_box_distance


def _boxes(rng, d: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    centre, width = rng.uniform(0, 20, (m, d)), rng.uniform(0.2, 3.0, (m, d))
    if m > 10:
        width[0] *= 15                      # one box far larger than the rest: taken densely
    return centre - width / 2, centre + width / 2


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("m", [0, 1, 7, 60, 400])
def test_nearest_queries_equal_the_dense_row_minima(d, m):
    rng = np.random.default_rng(10 * d + m)
    lo, hi = _boxes(rng, d, m)
    P = rng.uniform(-2, 22, (400, d))
    a, b = rng.uniform(-2, 22, (250, d)), rng.uniform(-2, 22, (250, d))
    b[:60] = a[:60] + rng.normal(0, 0.3, (60, d))        # short segments
    b[60:65] = a[60:65]                                  # degenerate ones
    dense_p = point_box_distance(P, lo, hi).min(axis=1) if m else np.full(len(P), np.inf)
    dense_s = segment_box_distance(a, b, lo, hi).min(axis=1) if m else np.full(len(a), np.inf)
    assert np.array_equal(nearest_box_distance(P, lo, hi), dense_p)
    assert np.array_equal(nearest_segment_box_distance(a, b, lo, hi), dense_s)
    if m:
        path = np.vstack([a[:40], b[:1]])
        seg = segment_box_distance(path[:-1], path[1:], lo, hi).min(axis=1)
        assert np.array_equal(polyline_clearance(path, lo, hi), seg)
        assert path_min_clearance(path, lo, hi, return_index=True) == (float(seg.min()), int(np.argmin(seg)))


def test_tall_pillars_and_flat_slabs_equal_the_dense_row_minima():
    """The k-d tree works in the horizontal plane: 40 m pillars (whose boxes reach 20 m from their centres in 3-D)
    and wide slabs stacked at several heights (where the horizontal bound is weak) give the dense numbers too."""
    rng = np.random.default_rng(7)
    c = rng.uniform(0, 60, (300, 2))
    w = rng.uniform(0.3, 1.5, (300, 1))
    pillars = np.column_stack([c - w, np.zeros(300)]), np.column_stack([c + w, np.full(300, 40.0)])
    s, z = rng.uniform(0, 60, (100, 2)), rng.uniform(0, 40, (100, 1))
    slabs = np.column_stack([s - 6, z]), np.column_stack([s + 6, z + 0.3])
    lo, hi = np.vstack([pillars[0], slabs[0]]), np.vstack([pillars[1], slabs[1]])
    P = rng.uniform([-2, -2, -2], [62, 62, 42], (400, 3))
    a, b = P[:200], P[:200] + rng.normal(0, 2.0, (200, 3))
    assert np.array_equal(nearest_box_distance(P, lo, hi), point_box_distance(P, lo, hi).min(axis=1))
    assert np.array_equal(nearest_segment_box_distance(a, b, lo, hi), segment_box_distance(a, b, lo, hi).min(axis=1))


def test_blocked_arrays_equal_one_block(monkeypatch):
    rng = np.random.default_rng(3)
    lo, hi = _boxes(rng, 3, 90)
    P = rng.uniform(-2, 22, (300, 3))
    a, b = P[:120], P[120:240]
    whole_p, whole_s = point_box_distance(P, lo, hi), segment_box_distance(a, b, lo, hi)
    near_p, near_s = nearest_box_distance(P, lo, hi), nearest_segment_box_distance(a, b, lo, hi)
    monkeypatch.setattr(geometry, "BLOCK_ELEMENTS", 1000)          # blocks of a row or a few pairs
    assert np.array_equal(point_box_distance(P, lo, hi), whole_p)
    assert np.array_equal(segment_box_distance(a, b, lo, hi), whole_s)
    assert np.array_equal(nearest_box_distance(P, lo, hi), near_p)
    assert np.array_equal(nearest_segment_box_distance(a, b, lo, hi), near_s)
