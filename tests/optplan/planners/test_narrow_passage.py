"""A window that keeps the clearance by exact geometry but is closed in the (conservative) safe zone."""

import numpy as np

from apf import SafeZone, scene_from_dict
from optplan.planners import plan_path


def window_scene():
    # a wall across x = 4..4.3 with a 1.4 m square window (clearance 0.3: 0.8 m of free opening)
    return scene_from_dict({
        "name": "window", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 5]},
        "start": [1, 5, 1.5], "goal": [9, 5, 1.5], "clearance": 0.3, "field": {"beta": 1.0, "gamma": 8.0},
        "obstacles": [{"min": [4.0, 0, 0], "max": [4.3, 1.6, 5]}, {"min": [4.0, 3.0, 0], "max": [4.3, 10, 5]},
                      {"min": [4.0, 1.6, 0], "max": [4.3, 3.0, 0.75]},
                      {"min": [4.0, 1.6, 2.15], "max": [4.3, 3.0, 5]}]})


def test_window_is_closed_in_the_safe_zone_but_open_at_the_clearance():
    scene = window_scene()
    centre = np.array([[4.15, 2.3, 1.45]])
    assert scene.geometry.path_clearance(centre) > scene.clearance      # open by exact geometry
    assert not SafeZone.from_scene(scene).contains(centre)[0]                   # closed in the safe zone


def test_auto_goes_through_the_window():
    scene = window_scene()
    result = plan_path(scene, "auto")
    assert result.success, result.status
    assert result.method == "search"
    assert scene.geometry.path_clearance(result.path) >= scene.clearance
    # where the path crosses the wall's mid-plane x = 4.15, it is inside the window
    x = result.path[:, 0]
    i = int(np.flatnonzero((x[:-1] - 4.15) * (x[1:] - 4.15) <= 0)[0])
    t = (4.15 - x[i]) / (x[i + 1] - x[i])
    crossing = result.path[i] + t * (result.path[i + 1] - result.path[i])
    assert 1.6 + 0.3 <= crossing[1] <= 3.0 - 0.3 and 0.75 + 0.3 <= crossing[2] <= 2.15 - 0.3


def test_search_reports_its_roadmap():
    scene = window_scene()
    result = plan_path(scene, "search")
    assert result.success
    e = result.extras
    assert e["free_nodes"] <= e["nodes"] and e["radius_m"] > 0 and e["exact_edge_tests"] > 0
