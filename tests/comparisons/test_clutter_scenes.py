"""The city, large-forest and cliff generators make valid scenes of the requested size; the older generators are
unchanged; the clutter and paths suites load."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from apf import scene_from_dict
from comparisons.generators import FAMILIES, big_forest, city, cliff
from comparisons.suite import load_suite
from tests.common import REPO

SUITES = REPO / "comparisons" / "suites"

# sha256 (first 16 hex digits) of json.dumps(scene, sort_keys=True) before the new generators were added: the
# shipped suites depend on these scenes staying byte-identical
BEFORE = [
    ("forest", 3, 1, {"pillars": 16}, "b52d71ca309b5595"),
    ("forest", 2, 2, {}, "d794b1a17cfd7d00"),
    ("forest", 3, 0, {"pillars": 48, "size": 20, "height": 5, "clearance": 0.4}, "3faa1bf534055207"),
    ("maze", 2, 1, {}, "390e32614be1bd58"),
    ("maze", 3, 2, {}, "c33600e25509b6b4"),
    ("u_trap", 2, 1, {}, "9088ceea1e3c0e9c"),
    ("u_trap", 3, 2, {}, "b7903e9ef5833915"),
    ("window", 2, 3, {}, "c2628ecda0b6adab"),
    ("window", 3, 1, {}, "8f6b72ff7f55c614"),
    ("clutter", 3, 0, {"boxes": 200}, "ea66f14d53aec9d9"),
]


@pytest.mark.parametrize("family, dimension, seed, options, digest", BEFORE)
def test_the_older_generators_are_unchanged(family, dimension, seed, options, digest):
    data = FAMILIES[family](dimension=dimension, seed=seed, **options)
    assert hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16] == digest


def _boxes(data: dict) -> tuple[np.ndarray, np.ndarray]:
    return (np.array([o["min"] for o in data["obstacles"]]), np.array([o["max"] for o in data["obstacles"]]))


def _gap(p, lo, hi) -> np.ndarray:
    return np.linalg.norm(np.maximum(0.0, np.maximum(lo - p, p - hi)), axis=1)


@pytest.mark.parametrize("boxes", [100, 300, 1000])
def test_city_blocks_have_the_requested_buildings_in_the_bounds(boxes):
    data = city(seed=3, boxes=boxes)
    scene = scene_from_dict(data)
    assert len(scene.obstacles) == boxes and scene.name == f"city-3d-{boxes}-s3"
    assert scene.bounds_min.tolist() == [0, 0, 0] and scene.bounds_max.tolist() == [200, 200, 40]
    lo, hi = _boxes(data)
    assert np.all(lo >= 0) and np.all(hi <= [200, 200, 40]) and np.all(hi > lo) and np.all(lo[:, 2] == 0)
    tall = hi[:, 2] == 40
    assert 0 < tall.sum() < boxes and np.all(hi[~tall, 2] <= 0.75 * 40 + 1e-9)   # some only go round, the rest over
    assert np.all(np.any(np.minimum(hi[:, None], hi[None]) <= np.maximum(lo[:, None], lo[None]) + 1e-9, axis=2)
                  | np.eye(boxes, dtype=bool))                                   # buildings do not overlap
    for p in (scene.start, scene.goal):
        assert p[2] == 5.0 and _gap(p, lo, hi).min() >= 5.0                      # at street level, in the street
    assert np.allclose(scene.start[:2], [5, 5]) and np.allclose(scene.goal[:2], [195, 195])
    assert not scene.geometry.segments_keep(scene.start[None], scene.goal[None], scene.clearance)[0]
    assert city(seed=3, boxes=boxes) == data and city(seed=4, boxes=boxes) != data


def test_city_refuses_more_buildings_than_fit():
    with pytest.raises(ValueError, match="do not fit"):
        city(boxes=20000, size=(50.0, 50.0, 10.0))


@pytest.mark.parametrize("boxes", [100, 300, 1000])
def test_big_forest_places_full_height_pillars_with_passable_gaps(boxes):
    data = big_forest(seed=2, boxes=boxes)
    scene = scene_from_dict(data)
    assert len(scene.obstacles) == boxes and scene.bounds_max.tolist() == [200, 200, 40]
    lo, hi = _boxes(data)
    assert np.all(lo[:, 2] == 0) and np.all(hi[:, 2] == 40) and np.all(lo >= 0) and np.all(hi <= [200, 200, 40])
    side = hi[:, 0] - lo[:, 0]
    assert np.allclose(side, hi[:, 1] - lo[:, 1], atol=1e-3) and side.min() >= 1 - 1e-3 and side.max() <= 4 + 1e-3
    gap = np.max(np.maximum(lo[:, None, :2] - hi[None, :, :2], lo[None, :, :2] - hi[:, None, :2]), axis=2)
    np.fill_diagonal(gap, np.inf)
    assert gap.min() >= 2.5 * scene.clearance - 1e-3
    for p in (scene.start, scene.goal):
        assert _gap(p, lo, hi).min() >= 3 * scene.clearance - 1e-3 and p[2] == 5.0
    assert scene.start[0] == 2.0 and scene.goal[0] == 198.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cliff_puts_the_start_under_the_overhang_and_the_goal_on_the_plateau(seed):
    data = cliff(seed=seed)
    scene = scene_from_dict(data)
    (body_lo, shelf_lo), (body_hi, shelf_hi) = _boxes(data)
    assert shelf_hi[0] == body_lo[0] and shelf_hi[2] == body_hi[2]              # the shelf juts out of the top
    assert shelf_lo[0] < scene.start[0] < body_lo[0] and scene.start[2] < shelf_lo[2]   # under it, at the foot
    assert scene.goal[0] > body_lo[0] and scene.goal[2] > body_hi[2]              # above the plateau
    assert body_lo[1] == shelf_lo[1] == 0 and body_hi[1] == shelf_hi[1] == scene.bounds_max[1]  # no way round
    assert not scene.geometry.segments_keep(scene.start[None], scene.goal[None], scene.clearance)[0]
    flat = scene_from_dict(cliff(2, seed=seed))
    assert flat.dimension == 2 and len(flat.obstacles) == 2


def test_the_clutter_and_paths_suites_load_with_their_scenes():
    clutter = load_suite(SUITES / "clutter.yaml")
    sizes = sorted(len(scene_from_dict(data).obstacles) for _, data, _ in clutter.scenes)
    assert sizes == [100] * 4 + [300] * 4 + [1000] * 4
    assert {prov["family"] for _, _, prov in clutter.scenes} == {"city", "big_forest"}
    assert all(data["bounds"]["max"] == [200.0, 200.0, 40.0] for _, data, _ in clutter.scenes)
    paths = load_suite(SUITES / "paths.yaml")
    names = [n for n, _, _ in paths.scenes]
    assert names == ["forest-3d-s0", "forest-3d-s1", "forest-3d-s2", "cliff-3d-s0", "cliff-3d-s1", "cliff-3d-s2",
                     "utrap-3d-s0", "utrap-3d-s1", "utrap-3d-s2", "paper-3d-blocked"]
    forest = scene_from_dict(paths.scenes[0][1])
    assert len(forest.obstacles) == 48 and forest.clearance == 0.4 and forest.bounds_max.tolist() == [20, 20, 5]
