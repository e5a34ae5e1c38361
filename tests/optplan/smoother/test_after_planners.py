"""The smoother after every planner on every shipped scene (IPOPT, N = 40): smoothed, and clear by exact geometry."""

import pytest

import apf
from optplan.planners import PLANNERS, plan_path
from optplan.smoother import Smoother, SmootherSettings


@pytest.mark.parametrize("planner", [p for p in PLANNERS if p != "auto"])
def test_smoother_after_each_planner(shipped_scene_path, planner):
    scene = apf.load_scene(shipped_scene_path)
    planned = plan_path(scene, planner)
    if not planned.success:
        pytest.skip(f"{planner} found no path on {scene.name}: {planned.status}")
    r = Smoother(scene, SmootherSettings(points=40)).solve(planned.path)
    assert r.success, r.message
    assert scene.geometry.path_clearance(r.path) >= scene.clearance
    assert apf.inside_bounds(r.path, scene.bounds_min, scene.bounds_max)
    assert r.smoothness_after < r.smoothness_before
