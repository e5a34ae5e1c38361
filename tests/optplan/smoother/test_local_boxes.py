"""The smoother among many boxes: each evaluation point's own boxes as parameters, the rest bounded.

The field of the slots is the boxes' field; the bound of the boxes left out holds anywhere within the reach; the
program with local boxes has the structured Hessian of its Lagrangian; and on seeded clutter it smooths to the
path the program with every box built in gives (the same length, the exact clearance kept), on the path
``plan(...)`` takes.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import apf
import optplan.smoother.smoother as smoother_module
from apf.obstacles.box import Box, box_slots, far_bound, slot_field, slot_values
from comparisons.generators import clutter
from optplan.smoother import Smoother, SmootherSettings, SmootherStatus, clear_cache
from optplan.smoother.problem import build_problem


def random_boxes(rng: np.random.Generator, n: int, d: int) -> list[Box]:
    lo = rng.uniform(0, 6, (n, d))
    return [Box(a, a + rng.uniform(0.3, 2.0, d), float(rng.uniform(0.5, 2.0)), float(rng.uniform(2.0, 9.0)))
            for a in lo]


@pytest.mark.parametrize("d", [2, 3])
def test_the_slots_field_is_the_boxes_field(d):
    rng = np.random.default_rng(d)
    boxes = random_boxes(rng, 7, d)
    p = ca.SX.sym("p", d)
    S = ca.SX.sym("S", 3 * d + 2, 10)                          # three empty slots
    slots = ca.Function("slots", [p, S], [slot_field(p, S)])
    built_in = ca.Function("built_in", [p], [Box.field_terms(boxes, p)])
    for x in rng.uniform(-1, 8, (40, d)):
        assert float(slots(x, box_slots(boxes, d, 10))) == pytest.approx(float(built_in(x)), rel=1e-12, abs=1e-300)
    assert float(slots(rng.uniform(0, 6, d), box_slots([], d, 10))) == 0.0
    points = rng.uniform(-1, 8, (20, d))                      # and in numpy, pair by pair
    i, j = np.repeat(np.arange(20), 7), np.tile(np.arange(7), 20)
    summed = np.bincount(i, weights=slot_values(points, box_slots(boxes, d, 7), (i, j)))
    np.testing.assert_allclose(summed, [float(built_in(x)) for x in points], rtol=1e-12, atol=1e-300)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), reach=st.floats(0.0, 2.0), d=st.sampled_from([2, 3]))
def test_the_far_bound_holds_anywhere_within_the_reach(seed, reach, d):
    rng = np.random.default_rng(seed)
    boxes = random_boxes(rng, 6, d)
    centres = rng.uniform(-3, 9, (30, d))
    bound = far_bound(boxes, centres, reach)
    moved = centres + rng.uniform(-reach, reach, centres.shape)          # anywhere within the reach (max norm)
    p = ca.SX.sym("p", d)
    for j, box in enumerate(boxes):
        term = ca.Function("term", [p], [Box.field_terms([box], p)])
        values = np.array([float(term(x)) for x in moved])
        assert np.all(values <= bound[:, j] * (1 + 1e-9) + 1e-300)


def test_the_local_program_has_the_exact_hessian_of_its_lagrangian():
    scene = apf.scene_from_dict(clutter(boxes=80, seed=1, size=[20, 20, 8]))
    sz = apf.SafeZone.from_scene(scene)
    pr = build_problem(sz, 20, 2, (1.0, 1.3, 0.5), slots=4)
    x, q = pr.nlp["x"], pr.nlp["p"]
    lam, lam_f = ca.MX.sym("lam", pr.nlp["g"].numel()), ca.MX.sym("lam_f")
    ref = ca.Function("H", [x, q, lam_f, lam], [ca.hessian(lam_f * pr.nlp["f"] + ca.dot(lam, pr.nlp["g"]), x)[0]])
    rng = np.random.default_rng(0)
    P = np.linspace(scene.start, scene.goal, 20) + rng.normal(0, 0.3, (20, 3))
    boxes = box_slots(sz.field.obstacles[:4], 3, 4)
    M = 18 + 2 * 19
    args = (P[1:-1].ravel(), pr.parameters(P[0], P[-1], 1.5, 28.0, np.tile(boxes, (1, M))), 0.8,
            rng.normal(size=pr.nlp["g"].numel()))
    H_ref, H = np.asarray(ref(*args)), np.asarray(pr.hessian(*args))
    np.testing.assert_allclose(H, H_ref, rtol=0, atol=1e-10 * np.abs(H_ref).max())


@pytest.mark.parametrize(("seed", "samples", "d"), [(1, 2, 3), (5, 0, 3), (7, 3, 2)])
def test_the_local_program_has_the_exact_jacobian_of_its_constraints(seed, samples, d):
    """The Jacobian IPOPT is given among many boxes (by structure) is CasADi's own AD of ``g``, values and sparsity,
    on seeded clutter and random points: the rows of the field, the spacing and the length cap."""
    size = [20, 20, 8][:d]
    scene = apf.scene_from_dict(clutter(d, seed=seed, boxes=80, size=size))
    sz = apf.SafeZone.from_scene(scene)
    N = 16
    pr = build_problem(sz, N, samples, (1.0, 1.3, 0.5), slots=4)
    x, q = pr.nlp["x"], pr.nlp["p"]
    ref = ca.Function("J", [x, q], [pr.nlp["g"], ca.jacobian(pr.nlp["g"], x)])
    rng = np.random.default_rng(seed)
    P = np.linspace(scene.start, scene.goal, N) + rng.normal(0, 0.3, (N, d))
    boxes = np.hstack([box_slots(list(rng.choice(sz.field.obstacles, 3, replace=False)), d, 4)
                       for _ in range(pr.n_field)])
    args = (P[1:-1].ravel(), pr.parameters(P[0], P[-1], 1.5, 28.0, boxes))
    assert pr.jacobian is not None and build_problem(sz, N, samples, (1.0, 1.3, 0.5)).jacobian is None
    (g_ref, J_ref), (g, J) = ref(*args), pr.jacobian(*args)
    assert J.sparsity() == J_ref.sparsity()
    np.testing.assert_allclose(np.asarray(g), np.asarray(g_ref), rtol=0, atol=1e-12)
    J_ref = np.asarray(J_ref)
    np.testing.assert_allclose(np.asarray(J), J_ref, rtol=0, atol=1e-12 * np.abs(J_ref).max())


@pytest.fixture
def every_box_built_in(monkeypatch):
    def use() -> None:
        monkeypatch.setattr(smoother_module, "LOCAL_BOXES", 10 ** 9)
        clear_cache()
    return use


@pytest.mark.parametrize("seed", [1, 4])
def test_local_boxes_smooth_as_every_box_built_in(seed, every_box_built_in):
    """Seeded clutter the smoother was not built on: the planner's path smoothed with the boxes near each point
    (this scene has far more than LOCAL_BOXES) and with every box in the program give the same path."""
    from optplan.planners import plan_path

    scene = apf.scene_from_dict(clutter(boxes=300, seed=seed, size=[40, 40, 12]))
    assert len(scene.obstacles) > smoother_module.LOCAL_BOXES
    planned = plan_path(scene)
    assert planned.success, planned.message
    s = SmootherSettings(points=60)
    clear_cache()
    local = Smoother(scene, s).solve(planned.path)
    assert local.extras.get("box_slots", 0) >= 8                    # the boxes were parameters
    every_box_built_in()
    full = Smoother(scene, s).solve(planned.path)
    assert "box_slots" not in full.extras
    assert local.status is full.status
    if local.status is SmootherStatus.OK:
        assert local.min_clearance_m >= scene.clearance
        assert local.min_clearance_m == pytest.approx(scene.geometry.path_clearance(local.path))
        assert local.length_after_m == pytest.approx(full.length_after_m, rel=2e-3)
        np.testing.assert_allclose(local.path, full.path, atol=0.05)
    clear_cache()
