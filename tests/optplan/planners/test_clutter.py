"""Among hundreds of boxes: the plan ends (success or a status) and the search's time budget ends in TIME_LIMIT."""

from __future__ import annotations

import pytest

import apf
from comparisons.generators import clutter
from optplan import plan
from optplan.planners import PlannerStatus, SearchSettings, plan_path


@pytest.fixture(scope="module")
def crowd() -> apf.Scene:
    """400 small boxes in 40 x 40 x 10 m."""
    return apf.scene_from_dict(clutter(boxes=400, size=(40.0, 40.0, 10.0), side=(0.6, 2.0), seed=4))


@pytest.mark.parametrize("planner", ["auto", "search"])
def test_plan_among_hundreds_of_boxes_ends_with_a_status(crowd, planner):
    result = plan(crowd, planner=planner)
    assert result.status.value                 # a status, never an exception
    if result.success:
        assert crowd.geometry.path_clearance(result.final_path) >= crowd.clearance - 1e-6
    t = result.timings_s
    assert sum(v for k, v in t.items() if k != "total") == pytest.approx(t["total"], rel=1e-9, abs=1e-9)


def test_search_time_budget_ends_in_time_limit(crowd):
    sz = apf.SafeZone.from_scene(crowd)
    res = plan_path(crowd, "search", SearchSettings(time_limit_s=0.0), safe_zone=sz)
    assert res.status is PlannerStatus.TIME_LIMIT and not res.success
    assert "spent on the roadmap" in res.extras["detail"]


def test_a_centimetre_scene_gets_a_roadmap_fine_enough_to_find_its_route():
    """Issue 18: a 1 cm scene with one box once failed 'no route' (a 0.2 m grid had one cell); the roadmap's
    radius follows the bounds' size."""
    scene = apf.scene_from_dict({
        "name": "centimetre", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [0.01, 0.01, 0.01]},
        "start": [0.001, 0.001, 0.005], "goal": [0.009, 0.009, 0.005], "clearance": 0.001,
        "obstacles": [{"type": "box", "min": [0.004, 0.004, 0], "max": [0.006, 0.006, 0.01]}]})
    res = plan_path(scene, "search", safe_zone=apf.SafeZone.from_scene(scene))
    assert res.success, res.extras
    assert scene.geometry.path_clearance(res.path) >= scene.clearance - 1e-9
