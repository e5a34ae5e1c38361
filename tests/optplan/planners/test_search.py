"""optplan/planners/search.py: the Halton sequence's dispersion the radius relies on, and the lazy roadmap's
outcomes (a route that keeps the clearance, the finest resolution, the time budget)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

import apf
from optplan.planners import PlannerStatus, SearchSettings, plan_path
from optplan.planners.search import halton


@pytest.mark.parametrize("d", [2, 3])
def test_halton_dispersion_is_below_half_the_radius(d):
    """The module docstring's claim: the largest empty ball of n points stays under 1.4 (1/n)^(1/d) in the unit
    cube, so the default radius (3.0 (V / n)^(1/d)) is more than twice the dispersion."""
    probes = np.random.default_rng(0).random((60_000, d))
    for n in (256, 1024, 4096):
        dispersion = cKDTree(halton(1, n, d)).query(probes)[0].max()
        assert dispersion < 1.4 * (1.0 / n) ** (1.0 / d)
    assert 2 * 1.4 < SearchSettings().radius_factor


def test_halton_points_are_the_radical_inverse():
    assert halton(1, 4, 2).tolist() == [[0.5, 1 / 3], [0.25, 2 / 3], [0.75, 1 / 9], [0.125, 4 / 9]]


def _slot_scene(gap: float) -> apf.Scene:
    """A 2-D wall across the workspace with one slot of ``gap`` metres (clearance 0.2)."""
    return apf.scene_from_dict({
        "name": "slot", "dimension": 2, "bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 2], "goal": [9, 2],
        "clearance": 0.2, "obstacles": [{"min": [4.8, 0], "max": [5.2, 7.0]},
                                        {"min": [4.8, 7.0 + gap], "max": [5.2, 10]}]})


def test_search_finds_a_slot_wider_than_its_resolution_and_keeps_the_clearance():
    scene = _slot_scene(0.9)          # 0.5 m free at the clearance
    r = plan_path(scene, "search", shorten=None)
    assert r.success, r.extras
    assert apf.judge_path(scene, r.path).ok
    crossing = r.path[np.argmin(np.abs(r.path[:, 0] - 5.0))]
    assert 7.0 <= crossing[1] <= 7.9


def test_search_reports_a_closed_wall_unreachable_at_its_finest_resolution():
    scene = _slot_scene(0.3)          # narrower than twice the clearance: closed
    r = plan_path(scene, "search", SearchSettings(max_nodes=4096))
    assert r.status is PlannerStatus.UNREACHABLE and not r.success
    assert "4096 nodes" in r.extras["detail"]


@pytest.mark.parametrize("key, value", [("first_nodes", 8), ("max_nodes", 100), ("radius_factor", 2.0),
                                        ("resolution_m", 0.0), ("time_limit_s", -1.0), ("refine_rounds", -1),
                                        ("refine_gain", -0.1)])
def test_settings_are_checked_at_construction(key, value):
    from optplan.errors import InputError
    with pytest.raises(InputError, match=f"SearchSettings: {key}"):
        SearchSettings(**{key: value})


def _pillars(top: float = 6.0) -> apf.Scene:
    """A 3-D forest of square pillars from the ground to ``top`` (the bounds are 5 m high): start low, goal high."""
    rng = np.random.default_rng(3)
    boxes = []
    while len(boxes) < 30:
        c = rng.uniform(2.0, 18.0, size=2)
        if all(np.max(np.abs(c - np.asarray(b["min"][:2]) - 0.4)) > 1.6 for b in boxes):
            boxes.append({"min": [*(c - 0.4), 0.0], "max": [*(c + 0.4), top]})
    return apf.scene_from_dict({"name": "pillars", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [20, 20, 5]},
                                "start": [0.5, 0.5, 1.0], "goal": [19.5, 19.5, 4.0], "clearance": 0.3,
                                "ground_clearance": 0.3, "obstacles": boxes})


def test_full_height_prisms_make_the_scene_planar():
    scene = _pillars()
    band = scene.flight_bounds_min[2], scene.bounds_max[2]
    assert scene.geometry.spans(*band)
    assert not _pillars(top=4.0).geometry.spans(*band)            # lower than the ceiling: 3-D
    assert not _slot_scene(0.9).geometry.spans(0.0, 1.0)          # 2-D scenes are not lifted


def test_planar_search_flies_a_height_ramp_that_the_judge_passes():
    """Searched in the plane at the start's height, the route climbs linearly in its horizontal length to the
    goal's height; every segment is judged in 3-D."""
    scene = _pillars()
    r = plan_path(scene, "search", shorten=None)
    assert r.success and r.extras["planar"], r.extras
    assert apf.judge_path(scene, r.path).ok
    assert np.array_equal(r.path[0], scene.start) and np.array_equal(r.path[-1], scene.goal)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(r.path[:, :2], axis=0), axis=1))])
    np.testing.assert_allclose(r.path[:, 2], 1.0 + 3.0 * s / s[-1], atol=1e-12)
    assert not plan_path(_pillars(top=4.0), "search", shorten=None).extras["planar"]


def test_refinement_never_returns_a_longer_route():
    scene = _pillars()
    coarse = plan_path(scene, "search", SearchSettings(refine_rounds=0), shorten=None)
    fine = plan_path(scene, "search", SearchSettings(refine_rounds=3, refine_gain=0.0), shorten=None)
    assert coarse.success and fine.success
    assert fine.extras["nodes"] >= coarse.extras["nodes"]
    assert apf.path_length(fine.path) <= apf.path_length(coarse.path)
