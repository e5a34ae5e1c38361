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
    if not r.success and (scene.name, planner) == ("paper-3d", "mip"):
        # MIP squeezes under the beta-2 box, 0.57 m above the floor; kept 0.4 m above the ground (design.md), that
        # passage is narrower than the safe zone and IPOPT finds no strict solution: the planner's path is kept
        assert apf.judge_path(scene, r.path).ok
        pytest.xfail("the passage under a box is closed in the safe zone once the ground is kept (issue 13)")
    assert r.success, r.message
    assert scene.geometry.path_clearance(r.path) >= scene.clearance
    assert apf.judge_path(scene, r.path).ok
    assert r.smoothness_after < r.smoothness_before
