"""The smoother after every planner on every shipped scene (IPOPT, N = 40): clear by exact geometry, never longer.

The planners' paths are shortened in the exact free space, and the smoother may not make a path longer (issue 13):
where smoothing a path would lengthen it (a taut path around an obstacle), the smoother keeps the planner's path.
"""

import pytest

import apf
from optplan.planners import plan_path, planner_names
from optplan.smoother import Smoother, SmootherSettings, SmootherStatus


@pytest.mark.parametrize("planner", [p for p in planner_names() if p != "auto"])
def test_smoother_after_each_planner(shipped_scene_path, planner):
    scene = apf.load_scene(shipped_scene_path)
    planned = plan_path(scene, planner)
    if not planned.success:
        pytest.skip(f"{planner} found no path on {scene.name}: {planned.status}")
    r = Smoother(scene, SmootherSettings(points=40)).solve(planned.path)
    assert r.success or r.status in (SmootherStatus.SOLVER_FAILED, SmootherStatus.CLEARANCE_LOST), r.message
    assert scene.geometry.path_clearance(r.path) >= scene.clearance
    assert apf.judge_path(scene, r.path).ok
    assert r.length_after_m <= r.length_before_m + 1e-9
    if r.success:       # the program trades bending for distance from the obstacles (its field term): a little
        assert r.smoothness_after <= 1.05 * r.smoothness_before
