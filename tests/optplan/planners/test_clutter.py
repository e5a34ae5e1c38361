"""Among hundreds of boxes: the plan ends (success or a status), the grid search's box-by-box field and
clearance equal the dense ones, and its time budget ends in TIME_LIMIT."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from apf.grid import grid_clearance, grid_field
from comparisons.generators import clutter
from optplan import plan
from optplan.planners import PlannerStatus, SearchSettings, plan_path
from optplan.planners._core import Evaluator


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


def _grid(scene: apf.Scene, n: int) -> list[np.ndarray]:
    return [np.linspace(a + 0.1, b - 0.1, n) for a, b in zip(scene.bounds_min, scene.bounds_max, strict=True)]


def test_grid_field_bounds_the_dense_field(crowd):
    sz = apf.SafeZone.from_scene(crowd)
    axes = _grid(crowd, 24)
    u, tail = grid_field(sz, axes)
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    dense = Evaluator(sz, crowd).values(nodes)
    assert 0 < tail <= 1e-3 * sz.u_safe
    np.testing.assert_allclose(u.reshape(-1), dense, rtol=1e-9, atol=tail)     # only far terms left out
    assert np.all(u.reshape(-1) <= dense * (1 + 1e-12))
    assert np.all(u.reshape(-1) + tail >= dense * (1 - 1e-12))
    free = (u + tail <= sz.u_safe).reshape(-1)
    assert not np.any(free & (dense > sz.u_safe))                               # never more free than the field


def test_grid_clearance_is_exact_below_its_cap(crowd):
    axes = _grid(crowd, 20)
    cap = 0.9
    clear = grid_clearance(crowd.geometry, axes, cap).reshape(-1)
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    exact = apf.point_box_distance(nodes, crowd.geometry.lo, crowd.geometry.hi).min(axis=1)
    below = exact <= cap
    assert np.array_equal(clear[below], exact[below])
    assert np.all(clear[~below] > cap)


def test_search_time_budget_ends_in_time_limit(crowd):
    sz = apf.SafeZone.from_scene(crowd)
    res = plan_path(crowd, "search", SearchSettings(time_limit_s=0.0), safe_zone=sz)
    assert res.status is PlannerStatus.TIME_LIMIT and not res.success
    assert "spent on the grid" in res.extras["detail"]


def test_a_centimetre_scene_gets_a_grid_fine_enough_to_find_its_route():
    """Issue 18: a 1 cm scene with one box failed 'no route' because the 0.2 m grid had one cell."""
    scene = apf.scene_from_dict({
        "name": "centimetre", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [0.01, 0.01, 0.01]},
        "start": [0.001, 0.001, 0.005], "goal": [0.009, 0.009, 0.005], "clearance": 0.001,
        "obstacles": [{"type": "box", "min": [0.004, 0.004, 0], "max": [0.006, 0.006, 0.01]}]})
    res = plan_path(scene, "search", safe_zone=apf.SafeZone.from_scene(scene))
    assert res.success, res.extras
    assert scene.geometry.path_clearance(res.path) >= scene.clearance - 1e-9
