"""Random box scenes (hypothesis, seeded): no planner reports a success that breaks the clearance."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from optplan.planners import plan_path, planner_names

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _scene(dimension: int, boxes: list[tuple[list[float], list[float]]], clearance: float):
    data = {"dimension": dimension, "bounds": {"min": [0.0] * dimension, "max": [8.0] * dimension},
            "start": [0.5] * dimension, "goal": [7.5] * dimension, "clearance": clearance,
            "obstacles": [{"type": "box", "min": lo, "max": hi} for lo, hi in boxes]}
    try:
        return apf.scene_from_dict(data)
    except apf.SceneError:
        return None


@st.composite
def box_scenes(draw):
    d = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(1, 5))
    boxes = []
    for _ in range(n):
        lo = [draw(st.floats(1.0, 6.0)) for _ in range(d)]
        size = [draw(st.floats(0.3, 2.5)) for _ in range(d)]
        boxes.append((lo, [a + b for a, b in zip(lo, size, strict=True)]))
    return d, boxes, draw(st.sampled_from([0.2, 0.3]))


@seed(20240603)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(box_scenes())
def test_random_scenes_success_means_clearance(case):
    scene = _scene(*case)
    if scene is None:
        return
    sz = apf.SafeZone.from_scene(scene)
    results = {}
    for planner in planner_names():
        r = results[planner] = plan_path(scene, planner, safe_zone=sz)
        assert np.array_equal(r.path[0], scene.start)
        assert r.solve_time_s < 15.0
        exact = scene.geometry.path_clearance(r.path)
        if r.success:
            assert exact >= scene.clearance
            assert np.array_equal(r.path[-1], scene.goal)
    # never stuck: where any planner finds a path, auto finds one too
    if any(r.success for r in results.values()):
        assert results["auto"].success, results["auto"].status
    VALID_SCENES.append(scene.name)


VALID_SCENES: list[str] = []


def test_random_scenes_were_not_all_refused():
    """The property test above is only as good as the scenes it saw: most drawn scenes must be valid."""
    if not VALID_SCENES:
        test_random_scenes_success_means_clearance()
    assert len(VALID_SCENES) >= 6
