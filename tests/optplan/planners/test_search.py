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
                                        ("resolution_m", 0.0), ("time_limit_s", -1.0)])
def test_settings_are_checked_at_construction(key, value):
    from optplan.errors import InputError
    with pytest.raises(InputError, match=f"SearchSettings: {key}"):
        SearchSettings(**{key: value})
