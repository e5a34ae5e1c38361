"""The reference-length tool finds the analytic shortest path round a wall, is judged exactly, and caches by content."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from apf import judge_path, path_length, scene_from_dict
from comparisons import reference as R
from comparisons.cells import peer_available
from comparisons.reference import Reference

pytestmark = pytest.mark.skipif(not peer_available("ompl"), reason="OMPL (the peers extra) is not installed")

C = 0.3
WALL = {"min": [4.8, 0.0], "max": [5.2, 2.0]}   # x, then the height (z in 3-D, y in 2-D)


def _wall(dimension: int) -> dict:
    """A wall 2 m high across the whole workspace between start and goal, 1 m up: the way is over its top edge."""
    if dimension == 3:
        return {"name": "wall-3d", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 4, 4]},
                "start": [2, 2, 1], "goal": [8, 2, 1], "clearance": C,
                "obstacles": [{"type": "box", "min": [4.8, 0, 0], "max": [5.2, 4, 2]}]}
    return {"name": "wall-2d", "dimension": 2, "bounds": {"min": [0, 0], "max": [10, 4]}, "start": [2, 1],
            "goal": [8, 1], "clearance": C, "altitude": 1.5, "obstacles": [{"type": "box", **WALL}]}


def _over_the_wall() -> float:
    """Tangent from the start to the rounded edge (radius C) at (4.8, 2), the arc to the top, across the 0.4 m top,
    and the mirror image down to the goal."""
    s, corner = np.array([2.0, 1.0]), np.array([4.8, 2.0])
    dist = float(np.linalg.norm(corner - s))
    heading = math.atan2(*(corner - s)[::-1]) + math.asin(C / dist)    # the tangent's direction, above the corner
    return 2 * (math.sqrt(dist ** 2 - C ** 2) + C * heading) + 0.4


@pytest.mark.parametrize("dimension", [2, 3])
def test_shortest_reference_matches_the_analytic_length_round_the_wall(dimension):
    scene = scene_from_dict(_wall(dimension))
    ref = R.shortest_reference(scene, time_s=0.5, shorten_s=5.0)
    exact = _over_the_wall()
    assert ref.judge_ok and ref.ok and ref.judge_detail == ""
    assert judge_path(scene, ref.path).ok
    assert ref.length_m >= ref.straight_m == pytest.approx(6.0)
    assert exact <= ref.length_m <= 1.01 * exact      # feasible, so never below the true shortest
    assert ref.length_m == pytest.approx(path_length(ref.path))
    assert np.array_equal(ref.path[0], scene.start) and np.array_equal(ref.path[-1], scene.goal)
    assert ref.scene == scene.name and ref.scene_hash == R.scene_hash(scene)
    assert ref.min_clearance_m >= C - 1e-6


def test_a_clear_straight_line_is_its_own_reference():
    data = _wall(3)
    data["obstacles"] = [{"type": "box", "min": [4.8, 3.0, 0.0], "max": [5.2, 4.0, 2.0]}]   # off the line
    ref = R.shortest_reference(scene_from_dict(data))
    assert ref.method == "straight line" and ref.length_m == pytest.approx(6.0) and ref.ok


def test_shorten_never_lengthens_and_keeps_the_clearance():
    scene = scene_from_dict(_wall(3))
    detour = np.array([[2, 2, 1], [3, 0.5, 3.5], [5, 3.5, 3.8], [7, 1, 3.0], [8, 2, 1]], dtype=float)
    assert judge_path(scene, detour).ok
    short = R.shorten(scene, detour, time_s=3.0)
    assert judge_path(scene, short).ok
    assert _over_the_wall() <= path_length(short) < path_length(detour)


def test_cache_round_trip_keys_by_content_and_judges_again(tmp_path):
    cache = tmp_path / "refs.csv"
    data = _wall(3)
    data["obstacles"] = [{"type": "box", "min": [4.8, 3.0, 0.0], "max": [5.2, 4.0, 2.0]}]
    scene = scene_from_dict(data)
    first = R.reference_for(scene, cache=cache)
    assert not first.cached and cache.exists()
    again = R.reference_for(scene, cache=cache)
    assert again.cached and again.length_m == first.length_m and np.array_equal(again.path, first.path)
    moved = scene_from_dict({**data, "goal": [8, 2, 1.5]})       # same name, other content: computed anew
    assert R.scene_hash(moved) != R.scene_hash(scene)
    assert not R.reference_for(moved, cache=cache).cached
    assert len(R.load_cache(cache)) == 2
    # a stored path that breaks the clearance in this scene is reported as rejected, never passed as a reference
    bad = dataclasses.replace(first, path=np.array([[2, 2, 1], [5, 3.5, 1], [8, 2, 1]], dtype=float))
    R.store([bad], cache)
    hit = R.cached(scene, R.load_cache(cache))
    assert isinstance(hit, Reference) and not hit.judge_ok and not hit.ok and hit.judge_detail
    assert math.isnan(hit.ratio(7.0))
