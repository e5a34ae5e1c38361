"""The safe-zone crossing over a low obstacle of the planners' benchmark (comparisons/bench_planners.py)."""

from __future__ import annotations

import math

import apf
from comparisons.bench_planners import ROOT, safe_crossing


def _low_box(ceiling: float) -> apf.Scene:
    return apf.scene_from_dict({
        "name": "low-box", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, ceiling]},
        "start": [1, 1, 1.5], "goal": [9, 9, 1.5], "clearance": 0.4,
        "obstacles": [{"type": "box", "min": [4, 4, 0], "max": [6, 6, 2.0]}]})


def test_a_walk_can_cross_a_low_box_under_a_high_ceiling_but_not_under_a_low_one():
    ok, lowest = safe_crossing(_low_box(6.0), 0)
    assert ok and 2.4 < lowest < 3.5
    ok, lowest = safe_crossing(_low_box(2.5), 0)         # 0.1 m between the grown top and the ceiling
    assert not ok and math.isnan(lowest)


def test_the_blocked_scene_leaves_no_safe_way_over_its_central_box():
    scene = apf.load_scene(ROOT / "scenes" / "paper-3d-blocked.yaml")
    ok, lowest = safe_crossing(scene, 0)
    assert not ok and 3.6 < lowest <= 4.0      # safe points only in patches just under the ceiling
