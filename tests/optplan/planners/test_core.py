"""The planners' shared machinery against the references it replaces on the hot path: buffered field calls
against the field's own CasADi functions, certified segment checks and the pruned minimum clearance against
exact geometry."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from optplan.planners import MIPSettings, plan_path
from optplan.planners._core import Evaluator
from tests.common import SCENES


@pytest.fixture(scope="module", params=["paper-2d", "paper-3d-blocked", "rotorpy-grid-forest"])
def scene_ev(request):
    scene = apf.load_scene(SCENES / f"{request.param}.yaml")
    return scene, Evaluator(apf.SafeZone.from_scene(scene), scene)


def _points(scene: apf.Scene, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return scene.bounds_min + rng.random((n, scene.dimension)) * (scene.bounds_max - scene.bounds_min)


def test_buffered_calls_match_the_field_functions(scene_ev):
    scene, ev = scene_ev
    P = _points(scene, 37, 1)
    u, g = ev.batch(P)
    assert np.allclose(u, ev.field.values(P), rtol=1e-12, atol=0)
    assert np.allclose(g, ev.field.gradients(P), rtol=1e-12, atol=1e-300)
    assert np.allclose(ev.values(P), u, rtol=1e-12, atol=0)
    for p in P[:5]:
        u1, g1 = ev.one(p)
        ref_u, ref_g = ev.field.value_and_gradient(p)
        assert u1 == pytest.approx(ref_u, rel=1e-12) and np.allclose(g1, ref_g, rtol=1e-12)
    first = ev.one(P[0])[1]
    ev.one(P[1])
    assert not np.array_equal(first, ev.one(P[1])[1]) or np.array_equal(P[0], P[1])   # results are copies
    assert ev.count == 37 * 2 + 5 + 3


@pytest.mark.parametrize("clearance", [0.0, 0.2, 0.4])
def test_certified_segment_checks_agree_with_exact_geometry(scene_ev, clearance):
    scene, ev = scene_ev
    a, b = _points(scene, 400, 2), _points(scene, 400, 3)
    b[:200] = a[:200] + 0.3 * (b[:200] - a[:200]) / np.linalg.norm(b[:200] - a[:200], axis=1)[:, None]
    exact = apf.segment_box_distance(a, b, scene.geometry.lo, scene.geometry.hi).min(axis=1) >= clearance
    keep = scene.geometry.segments_keep(a, b, clearance)
    assert np.array_equal(keep, exact)
    assert 0 < keep.sum() < len(keep)


def test_mip_shortcut_and_line_search():
    scene = apf.load_scene(SCENES / "paper-3d-blocked.yaml")
    sz = apf.SafeZone.from_scene(scene)
    plain = plan_path(scene, "mip", MIPSettings(line_search_steps=1, shortcut=False), safe_zone=sz)
    fast = plan_path(scene, "mip", safe_zone=sz)
    assert plain.success and fast.success
    assert fast.iterations < plain.iterations
    assert fast.length_m < fast.extras["points_length_m"]
    assert fast.min_clearance_m >= scene.clearance
