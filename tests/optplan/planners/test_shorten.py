"""optplan/planners/shorten.py: shortening never lengthens a path or breaks the judge, keeps its end points, and
reaches the analytic shortest path round a box."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import apf
from optplan.errors import InputError
from optplan.planners import ShortenSettings, plan_path
from optplan.planners._core import Evaluator
from optplan.planners.shorten import shorten


def _box_scene(c: float = 0.3) -> apf.Scene:
    return apf.scene_from_dict({"name": "one-box", "dimension": 2, "bounds": {"min": [-6, -6], "max": [6, 6]},
                                "start": [-5, 0], "goal": [5, 0], "clearance": c,
                                "obstacles": [{"min": [-1, -2], "max": [1, 2]}]})


def _shortest_round_box(c: float) -> float:
    """Start (-5, 0) -> goal (5, 0) round the box [-1, 1] x [-2, 2] grown by c: a tangent to the circle of radius
    c about the corner (-1, 2), the arc to the top, the top side, and the same mirrored."""
    s, corner = np.array([-5.0, 0.0]), np.array([-1.0, 2.0])
    r = float(np.linalg.norm(s - corner))
    tangent = math.sqrt(r * r - c * c)
    to_start = math.atan2(*(s - corner)[::-1]) % (2 * math.pi)   # direction of the start seen from the corner
    arc = (to_start - math.pi / 2) - math.acos(c / r)      # from the tangent point up to the top of the circle
    return 2 * (tangent + c * arc) + 2.0


@pytest.mark.parametrize("margin", [0.0, 0.2, 0.5])
def test_reaches_the_analytic_shortest_path_round_a_box(margin):
    """Taut round the box grown by the clearance plus the margin (the default margin leaves the smoother room)."""
    scene = _box_scene()
    r = plan_path(scene, "search", shorten=ShortenSettings(margin=margin))
    assert r.success
    length = apf.path_length(r.path)
    # never shorter than the shortest path at the clearance; taut at the clearance plus the margin (vertices that no
    # change could move, left from the planner's path, may sit between the two)
    assert _shortest_round_box(scene.clearance) <= length <= 1.005 * _shortest_round_box(scene.clearance * (1 + margin))
    assert r.extras["unshortened_length_m"] >= length


def test_no_shortening_keeps_the_planner_path():
    scene = _box_scene()
    raw = plan_path(scene, "mip", shorten=None)
    assert "unshortened_length_m" not in raw.extras
    short = plan_path(scene, "mip")
    assert apf.path_length(short.path) < apf.path_length(raw.path)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), boxes=st.integers(1, 6), c=st.floats(0.1, 0.5))
def test_never_longer_never_unsafe_same_ends(seed, boxes, c):
    rng = np.random.default_rng(seed)
    lo = rng.uniform([1.5, 1, 0], [7, 8, 0], (boxes, 3))        # clear of start (0.5, 5) and goal (9.5, 5)
    hi = lo + rng.uniform([0.3, 0.3, 1], [2, 2, 4], (boxes, 3))
    scene = apf.scene_from_dict({
        "name": "random", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 4]},
        "start": [0.5, 5, 1.5], "goal": [9.5, 5, 1.5], "clearance": c,
        "obstacles": [{"min": a.tolist(), "max": b.tolist()} for a, b in zip(lo, hi, strict=True)]})
    raw = plan_path(scene, "search", shorten=None)
    if not raw.success:
        return
    sz = apf.SafeZone.from_scene(scene)
    out = shorten(Evaluator(sz, scene), raw.path, ShortenSettings())
    assert np.array_equal(out[0], scene.start) and np.array_equal(out[-1], scene.goal)
    assert apf.path_length(out) <= apf.path_length(raw.path) + 1e-12
    assert apf.judge_path(scene, out).ok


@pytest.mark.parametrize("key, value", [("margin", -0.1), ("first_pieces", 0), ("levels", -1), ("sweeps", 0),
                                        ("tolerance", 0.0)])
def test_settings_are_checked_at_construction(key, value):
    with pytest.raises(InputError, match=f"ShortenSettings: {key}"):
        ShortenSettings(**{key: value})
