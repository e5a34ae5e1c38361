"""The smoothing stage: contract, exact derivatives, exact clearance, solver agreement, failures as statuses."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import apf
from optplan.errors import InputError
from optplan.smoother import (
    CACHE_SIZE,
    Smoother,
    SmootherResult,
    SmootherSettings,
    SmootherStatus,
    available_solvers,
    bending_energy,
    clear_cache,
    path_length,
    resample,
    smooth_path,
)
from optplan.smoother.problem import LENGTH_EPS_M2
from tests.common import SCENES

BLOCKED = SCENES / "paper-3d-blocked.yaml"
PAPER_2D = SCENES / "paper-2d.yaml"
# hand-made collision-free polylines (checked by exact geometry in the tests)
BLOCKED_PATH = np.array([[1, 1, 1.5], [1.4, 8.2, 1.5], [9, 9, 1.5]], dtype=float)
FREE_2D = np.array([[1, 1], [3, 2], [5, 0.5], [7, 2.2], [9, 1]], dtype=float)       # far below both boxes
AROUND_2D = np.array([[1, 5], [3, 8.3], [5, 8.3], [9, 5]], dtype=float)             # over both boxes


def test_available_solvers_has_ipopt_and_the_sqp_pair():
    names = available_solvers(experimental=True)
    assert isinstance(names, tuple) and isinstance(available_solvers(), tuple)
    assert {"ipopt", "sqpmethod-qrqp", "sqpmethod-osqp"} <= set(names)
    assert "ipopt" in available_solvers() and "sqpmethod-qrqp" not in available_solvers()     # experimental


@pytest.mark.parametrize("kwargs", [{"points": 2}, {"solver": 3}, {"weight_length": -1.0}, {"tolerance": 0.0},
                                    {"max_spacing_m": 0.0}, {"weight_smoothness": 0.0, "weight_length": 0.0},
                                    {"jit": "yes"}, {"max_iter": 0}, {"spacing_factor": 1.0}])
def test_settings_are_checked(kwargs):
    with pytest.raises(InputError):
        SmootherSettings(**kwargs)


def test_bad_input_raises_input_error():
    scene = apf.load_scene(PAPER_2D)
    with pytest.raises(InputError, match="solver"):
        Smoother(scene, SmootherSettings(solver="no-such-solver"))
    sm = Smoother(scene, SmootherSettings(points=10))
    for bad in (np.zeros((5, 3)), np.zeros((1, 2)), np.array([[1, 1], [np.nan, 2]]), np.ones((3, 2))):
        with pytest.raises(InputError):
            sm.solve(bad)


def test_blocked_scene_smooth_short_and_clear_by_exact_geometry():
    scene = apf.load_scene(BLOCKED)
    assert scene.geometry.path_clearance(BLOCKED_PATH) >= scene.clearance
    r = smooth_path(scene, BLOCKED_PATH)
    assert isinstance(r, SmootherResult) and r.success and r.status == "ok"
    assert r.path.shape == (100, 3)
    np.testing.assert_allclose(r.path[[0, -1]], BLOCKED_PATH[[0, -1]])
    exact = scene.geometry.path_clearance(r.path)
    assert exact >= scene.clearance and exact == pytest.approx(r.min_clearance_m)
    assert r.smoothness_after * 5 <= r.smoothness_before
    assert r.smoothness_after == pytest.approx(bending_energy(r.path))
    assert r.length_after_m <= r.length_before_m and r.length_after_m == pytest.approx(path_length(r.path))
    assert apf.inside_bounds(r.path, scene.bounds_min, scene.bounds_max)
    # the build is 0 s when another test built the same solver first (cached: smoother.py)
    assert r.build_time_s >= 0 and r.solve_time_s > 0 and r.iterations > 0
    assert r.extras["return_status"] == "Solve_Succeeded"


def test_reuse_does_not_rebuild_and_takes_new_endpoints():
    scene = apf.load_scene(BLOCKED)
    sm = Smoother(scene, SmootherSettings(points=50), reuse=False)
    first = sm.solve(BLOCKED_PATH)
    moved = BLOCKED_PATH.copy()
    moved[0], moved[-1] = [1.0, 1.5, 2.0], [8.5, 9.0, 1.0]
    second = sm.solve(moved)
    assert first.build_time_s > 0 and second.build_time_s == 0.0
    assert second.success
    np.testing.assert_allclose(second.path[[0, -1]], moved[[0, -1]])
    assert scene.geometry.path_clearance(second.path) >= scene.clearance


def test_every_solver_reaches_the_same_optimum_on_a_convex_case():
    scene = apf.load_scene(PAPER_2D)
    results = {name: smooth_path(scene, FREE_2D, SmootherSettings(points=20, solver=name, tolerance=1e-8))
               for name in available_solvers(experimental=True)}
    for name, r in results.items():
        assert r.success, (name, r.message)
    ref = results["ipopt"]
    for name, r in results.items():
        assert r.objective == pytest.approx(ref.objective, rel=1e-6), name
        np.testing.assert_allclose(r.path, ref.path, atol=1e-4, err_msg=name)


def test_solvers_that_converge_agree_with_ipopt_when_the_field_is_active():
    scene = apf.load_scene(PAPER_2D)
    ref = smooth_path(scene, AROUND_2D, SmootherSettings(points=40, tolerance=1e-8))
    assert ref.success
    assert ref.min_clearance_m < 0.6          # the path is pulled to the safe zone's edge: constraints active
    for name in ("fatrop", "sqpmethod-osqp"):
        if name in available_solvers(experimental=True):
            r = smooth_path(scene, AROUND_2D, SmootherSettings(points=40, solver=name, tolerance=1e-8))
            assert r.success, (name, r.message)
            assert r.objective == pytest.approx(ref.objective, rel=1e-5), name


def test_the_solver_receives_the_apf_exact_derivatives():
    scene = apf.load_scene(BLOCKED)
    sz = apf.SafeZone.from_scene(scene)
    w_f = 0.7
    with_field = Smoother(scene, SmootherSettings(points=30, weight_field=w_f), safe_zone=sz).problem
    without = Smoother(scene, SmootherSettings(points=30), safe_zone=sz).problem
    rng = np.random.default_rng(1)
    P = np.linspace(scene.start, scene.goal, 30) + rng.normal(0, 0.3, (30, 3))
    x = P[1:-1].ravel()
    h0, L0 = 0.4, 11.0
    q = with_field.parameters(P[0], P[-1], h0, L0)
    grad = [ca.Function("gf", [pr.nlp["x"], pr.nlp["p"]], [ca.gradient(pr.nlp["f"], pr.nlp["x"])])
            for pr in (with_field, without)]
    g_field = (np.asarray(grad[0](x, q)) - np.asarray(grad[1](x, q))).reshape(-1, 3)
    np.testing.assert_allclose(g_field, w_f * h0 / sz.u_safe * sz.field.gradients(P[1:-1]), rtol=1e-10,
                               atol=1e-12)
    # constraint Jacobian rows of the interior points: d log U / dp = grad U / U, from the apf's functions
    pr = without
    J = np.asarray(ca.Function("J", [pr.nlp["x"], pr.nlp["p"]], [ca.jacobian(pr.nlp["g"], pr.nlp["x"])])(x, q))
    U, G = sz.field.values(P[1:-1]), sz.field.gradients(P[1:-1])
    for i in (0, 7, 27):
        row = J[i].reshape(-1, 3)
        np.testing.assert_allclose(row[i], G[i] / U[i], rtol=1e-9)
        assert np.all(np.delete(row, i, axis=0) == 0)
    # Hessian of the Lagrangian with one multiplier on constraint i: hess log U = H / U - g g^T / U^2
    lam = ca.MX.sym("lam", pr.nlp["g"].numel())
    hess = ca.Function("H", [pr.nlp["x"], pr.nlp["p"], lam],
                       [ca.hessian(ca.dot(lam, pr.nlp["g"]), pr.nlp["x"])[0]])
    i = 11
    e = np.zeros(pr.nlp["g"].numel())
    e[i] = 1.0
    Hx = np.asarray(hess(x, q, e))[3 * i:3 * i + 3, 3 * i:3 * i + 3]
    Hu = sz.field.hessians(P[1:-1])[i]
    np.testing.assert_allclose(Hx, Hu / U[i] - np.outer(G[i], G[i]) / U[i] ** 2, rtol=1e-8, atol=1e-12)


def test_kkt_at_the_solution_holds_with_the_apf_gradients():
    """At IPOPT's solution the Lagrangian gradient, assembled from the apf's own gradients, vanishes."""
    scene = apf.load_scene(PAPER_2D)
    sz = apf.SafeZone.from_scene(scene)
    sm = Smoother(scene, SmootherSettings(points=40, tolerance=1e-10, samples_per_segment=1), safe_zone=sz)
    r = sm.solve(AROUND_2D)
    assert r.success
    lam_g = r.extras["lam_g"]
    P = r.path
    N = len(P)
    n = N - 2
    # gradient of the cost (quadratic, written out in numpy) at the solution
    L0 = path_length(resample(AROUND_2D, N))
    h0 = L0 / (N - 1)
    D = np.diff(P, axis=0)
    D2 = np.diff(D, axis=0)
    gs = np.zeros_like(P)
    for j in range(n):      # second difference j involves points j, j+1, j+2
        gs[j] += 2 * D2[j]
        gs[j + 1] -= 4 * D2[j]
        gs[j + 2] += 2 * D2[j]
    gl = np.zeros_like(P)
    for j in range(N - 1):
        gl[j] -= 2 * D[j]
        gl[j + 1] += 2 * D[j]
    grad = gs / h0 ** 3 + (N - 1) / L0 * gl
    # constraint terms: points, midpoints (log U), spacing
    U_p, G_p = sz.field.values(P[1:-1]), sz.field.gradients(P[1:-1])
    M = 0.5 * (P[:-1] + P[1:])
    U_m, G_m = sz.field.values(M), sz.field.gradients(M)
    lp, lm, ls, ll = lam_g[:n], lam_g[n:n + N - 1], lam_g[n + N - 1:-1], lam_g[-1]
    grad[1:-1] += lp[:, None] * G_p / U_p[:, None]
    cm = lm[:, None] * G_m / U_m[:, None]
    grad[:-1] += 0.5 * cm
    grad[1:] += 0.5 * cm
    cs = ls[:, None] * 2 * D / h0 ** 2
    grad[:-1] -= cs
    grad[1:] += cs
    cl = ll * D / np.sqrt(np.sum(D ** 2, axis=1) + LENGTH_EPS_M2)[:, None]      # the length cap
    grad[:-1] -= cl
    grad[1:] += cl
    assert np.max(np.abs(lp)) + np.max(np.abs(lm)) > 1e-3          # the field constraints are active
    np.testing.assert_allclose(grad[1:-1], 0, atol=1e-5)


def test_forced_solver_failure_is_a_status_and_keeps_the_planners_path():
    scene = apf.load_scene(BLOCKED)
    r = smooth_path(scene, BLOCKED_PATH, SmootherSettings(points=40, max_iter=1))
    assert not r.success and r.status is SmootherStatus.SOLVER_FAILED
    assert "Maximum_Iterations_Exceeded" in r.message and r.message.startswith("solver failed")
    np.testing.assert_array_equal(r.path, BLOCKED_PATH)
    assert r.min_clearance_m == pytest.approx(scene.geometry.path_clearance(BLOCKED_PATH))


def test_a_raising_backend_is_caught(monkeypatch):
    scene = apf.load_scene(PAPER_2D)
    sm = Smoother(scene, SmootherSettings(points=10))
    program = sm._get(1)

    class Broken:       # stands for a CasADi solver whose plugin raises during the call
        def __call__(self, **_):
            raise RuntimeError("Error in Function::call for 'smoother': plugin exploded")

        def stats(self):
            return {"success": False}

    sm._built[(1, 0)] = program._replace(solver=Broken())
    r = sm.solve(FREE_2D)
    assert r.status is SmootherStatus.SOLVER_FAILED and "plugin exploded" in r.message
    np.testing.assert_array_equal(r.path, FREE_2D)


def test_smoothed_path_is_exactly_inside_the_bounds():
    """IPOPT keeps variable bounds only to its tolerance (1e-8): the result is put exactly inside the flight bounds.

    A path that rises from the flight band and comes back to it: its straight, smooth optimum lies on the bound."""
    from apf import inside_bounds

    scene = apf.scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [10, 10, 4]}, "start": [1, 1, 0.4],
                                 "goal": [9, 9, 0.4], "clearance": 0.4, "obstacles": []})
    result = smooth_path(scene, np.array([[1, 1, 0.4], [5, 5, 1.4], [9, 9, 0.4]]), SmootherSettings(points=40))
    assert result.success, result.message
    assert inside_bounds(result.path, scene.flight_bounds_min, scene.bounds_max, tol=0.0)
    assert result.path[:, 2].min() == scene.flight_bounds_min[2]       # on the bound, not a float below it


def test_structured_hessian_equals_casadi_ad_of_the_lagrangian():
    """The Hessian given to the solver (per-point AD of the apf field, assembled by structure) is CasADi's AD of
    the whole Lagrangian, field cost term and segment samples included."""
    from optplan.smoother.problem import build_problem

    for path, w_f, k in ((BLOCKED, 0.0, 1), (BLOCKED, 0.7, 3), (PAPER_2D, 0.3, 2)):
        scene = apf.load_scene(path)
        sz = apf.SafeZone.from_scene(scene)
        pr = build_problem(sz, 30, k, (1.0, 1.3, w_f))
        x, q = pr.nlp["x"], pr.nlp["p"]
        lam, lam_f = ca.MX.sym("lam", pr.nlp["g"].numel()), ca.MX.sym("lam_f")
        ref = ca.Function("H", [x, q, lam_f, lam], [ca.hessian(lam_f * pr.nlp["f"] + ca.dot(lam, pr.nlp["g"]), x)[0]])
        rng = np.random.default_rng(3)
        P = np.linspace(scene.start, scene.goal, 30) + rng.normal(0, 0.3, (30, scene.dimension))
        args = (P[1:-1].ravel(), pr.parameters(P[0], P[-1], 0.4, 11.0), 0.8, rng.normal(size=pr.nlp["g"].numel()))
        H_ref = np.asarray(ref(*args))
        H = np.asarray(pr.hessian(*args))
        assert np.abs(H_ref).max() > 1.0
        np.testing.assert_allclose(H, H_ref, rtol=0, atol=1e-10 * np.abs(H_ref).max())
        upper = pr.hess_lag(upper=True)
        assert upper.sparsity_out(0).is_triu()
        np.testing.assert_allclose(np.asarray(upper(*args)), np.triu(H_ref), rtol=0, atol=1e-10 * np.abs(H_ref).max())


def test_smooth_path_reuses_the_built_program_and_gives_the_fresh_result():
    scene = apf.load_scene(BLOCKED)
    settings = SmootherSettings(points=60)
    clear_cache()
    first = smooth_path(scene, BLOCKED_PATH, settings)
    moved = BLOCKED_PATH.copy()
    moved[0], moved[-1] = [1.0, 1.5, 2.0], [8.5, 9.0, 1.0]
    second = smooth_path(scene, moved, settings)          # same scene, new start, goal and initial path
    fresh = Smoother(scene, settings, reuse=False).solve(moved)
    assert first.build_time_s > 0 and second.build_time_s == 0.0 and fresh.build_time_s > 0
    assert second.success and fresh.success
    np.testing.assert_array_equal(second.path, fresh.path)
    assert second.objective == fresh.objective and second.iterations == fresh.iterations
    # an equal scene loaded again and an equal safe zone built again are the same program
    again = smooth_path(apf.load_scene(BLOCKED), moved, settings, safe_zone=apf.SafeZone.from_scene(scene))
    assert again.build_time_s == 0.0
    np.testing.assert_array_equal(again.path, fresh.path)
    # other settings, or another clearance, are other programs
    assert smooth_path(scene, moved, SmootherSettings(points=60, weight_length=2.0)).build_time_s > 0
    assert smooth_path(scene, moved, settings, safe_zone=apf.SafeZone.from_scene(scene, 0.45)).build_time_s > 0


def test_the_cache_is_bounded():
    from optplan.smoother import smoother as module

    scene = apf.load_scene(PAPER_2D)
    clear_cache()
    for i in range(CACHE_SIZE + 3):
        Smoother(scene, SmootherSettings(points=10 + i))
    assert len(module._CACHE) == CACHE_SIZE
    assert Smoother(scene, SmootherSettings(points=10)).build_time_s > 0                 # the oldest was dropped
    assert Smoother(scene, SmootherSettings(points=10 + CACHE_SIZE + 2)).build_time_s == 0.0
    clear_cache()
    assert not module._CACHE


# a wall (y = 4.8..5.2) with a 1 m x 1 m window centred at (5, 5, 2): 0.5 m from its sides, clearance 0.3 m
WINDOW = {"name": "window", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 4]},
          "start": [2, 1, 2], "goal": [8, 9, 2], "clearance": 0.3, "field": {"beta": 1.0, "gamma": 6.0},
          "obstacles": [{"type": "box", "min": [0, 4.8, 0], "max": [4.5, 5.2, 4]},
                        {"type": "box", "min": [5.5, 4.8, 0], "max": [10, 5.2, 4]},
                        {"type": "box", "min": [4.5, 4.8, 0], "max": [5.5, 5.2, 1.5]},
                        {"type": "box", "min": [4.5, 4.8, 2.5], "max": [5.5, 5.2, 4]}]}
THROUGH_WINDOW = np.array([[2, 1, 2], [5, 3.5, 2], [5, 5, 2], [5, 6.5, 2], [8, 9, 2]], dtype=float)


def test_a_window_narrower_than_the_safe_zone_is_smoothed_and_judged_by_exact_geometry():
    scene = apf.scene_from_dict(WINDOW)
    sz = apf.SafeZone.from_scene(scene)
    # the hand-made path keeps the clearance by exact geometry but crosses the window outside the safe zone
    assert scene.geometry.path_clearance(THROUGH_WINDOW) == pytest.approx(0.5)
    assert sz.field.values(np.array([[5.0, 5.0, 2.0]]))[0] > 5 * sz.u_safe
    r = smooth_path(scene, THROUGH_WINDOW, SmootherSettings(points=60))
    assert r.success, r.message
    assert r.extras["relaxed_bounds"]
    exact = scene.geometry.path_clearance(r.path)
    assert exact >= scene.clearance and exact == pytest.approx(r.min_clearance_m)
    assert r.smoothness_after * 5 <= r.smoothness_before and r.length_after_m < r.length_before_m
    # the smoothed path still goes through the window: where it crosses the wall it is inside the opening
    P = r.path
    j = np.flatnonzero((P[:-1, 1] < 5.0) & (P[1:, 1] >= 5.0))[0]
    t = (5.0 - P[j, 1]) / (P[j + 1, 1] - P[j, 1])
    crossing = P[j] + t * (P[j + 1] - P[j])
    assert 4.8 <= crossing[0] <= 5.2 and 1.8 <= crossing[2] <= 2.2
    assert not np.all(sz.contains(P[1:-1]))       # parts of it lie outside the safe zone: the bounds were relaxed


def test_a_path_that_grazes_faces_falls_back_to_the_strict_bounds():
    """The MIP planner's path on paper-3d runs 0.46 m from faces (clearance 0.4), far outside the safe zone:
    relaxed bounds let points slide to edges; the strict program then gives a clear path. (The floor is the ground
    here, ``ground_clearance`` 0: kept 0.4 m above it, the passage under a box that this path takes is closed in
    the safe zone, ``tests/optplan/smoother/test_after_planners.py``.)"""
    import dataclasses

    from optplan.planners import plan_path

    scene = dataclasses.replace(apf.load_scene(SCENES / "paper-3d.yaml"), ground_clearance=0.0)
    planned = plan_path(scene, "mip")
    if not planned.success:
        pytest.skip("mip found no path")
    r = Smoother(scene, SmootherSettings(points=40), reuse=False).solve(planned.path)
    assert r.success or (r.extras["rounds"] >= 2 and not r.extras["relaxed_bounds"]), r.message   # else strict ran
    attempts = r.extras["attempts"]                   # every round said, with what came after it
    assert len(attempts) == r.extras["rounds"] and attempts[-1].endswith(r.status.value)
    assert all(", then " in line for line in attempts[:-1])
    assert scene.geometry.path_clearance(r.path) >= scene.clearance and apf.judge_path(scene, r.path).ok
    assert r.length_after_m <= r.length_before_m      # smoothed, or (taut: any smoothing lengthens) the planner's


def test_grid_forest_converges_in_few_iterations():
    """The planner's path among RotorPy's pillars leaves the safe zone at 24 of 98 points: with the bounds relaxed
    there and a monotone barrier, IPOPT converges quickly (it took 275 iterations before)."""
    from optplan.planners import plan_path

    scene = apf.load_scene(SCENES / "rotorpy-grid-forest.yaml")
    planned = plan_path(scene, "auto")
    r = Smoother(scene, SmootherSettings(points=100)).solve(planned.path)
    assert r.success, r.message
    assert r.iterations <= 50
    assert scene.geometry.path_clearance(r.path) >= scene.clearance
    assert r.length_after_m <= r.length_before_m and r.smoothness_after <= r.smoothness_before


def test_threads_sharing_a_cached_program_get_the_same_answer():
    """The cached solver is shared; solves from two threads must not corrupt each other."""
    import threading

    from optplan.planners import plan_path
    from tests.common import SCENES

    scene = apf.load_scene(SCENES / "paper-3d-blocked.yaml")
    path = plan_path(scene, "sz").path
    reference = smooth_path(scene, path)
    results, errors = [], []

    def work():
        try:
            for _ in range(4):
                results.append(smooth_path(scene, path))
        except Exception as e:
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=120)
    assert not errors and len(results) == 8
    for r in results:
        assert r.success and r.iterations == reference.iterations
        np.testing.assert_allclose(r.path, reference.path, atol=1e-9)


def test_scene_without_obstacles_is_smoothed():
    scene = apf.scene_from_dict({"dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 5]},
                                 "start": [1, 1, 1], "goal": [9, 8, 2], "clearance": 0.3, "obstacles": []})
    zigzag = np.array([[1, 1, 1], [3, 4, 1.5], [5, 3, 1.2], [7, 7, 2.2], [9, 8, 2]], dtype=float)
    result = smooth_path(scene, zigzag)
    assert result.success, result.status
    assert result.smoothness_after < result.smoothness_before / 5


def test_the_length_cap_binds_where_smoothing_would_lengthen_the_path(monkeypatch):
    """Issue 13: the smoother may not make the path longer. A taut path over a box (segments tangent to circles of
    the clearance about its corners, as a shortened planner's path is) can only be smoothed longer: without the cap
    the smoother does so, with it the input is kept. The blocked scene's slack hand-made path is smoothed shorter."""
    from optplan.smoother import problem as problem_module
    from optplan.smoother import smoother as module

    scene = apf.scene_from_dict({"bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 5], "goal": [9, 5],
                                 "clearance": 0.3, "obstacles": [{"type": "box", "min": [4, 3], "max": [6, 6]}]})
    r, s0, corner = 0.3 + 1e-3, np.array([1.0, 5.0]), np.array([4.0, 6.0])
    d = corner - s0
    a = np.arctan2(d[1], d[0]) + np.arcsin(r / np.linalg.norm(d))        # the upper tangent from the start
    v1 = s0 + (6 + r - s0[1]) / np.sin(a) * np.array([np.cos(a), np.sin(a)])
    taut = np.array([s0, v1, [10 - v1[0], v1[1]], [9, 5]])
    assert apf.judge_path(scene, taut).ok
    kept = Smoother(scene, SmootherSettings(points=40), reuse=False).solve(taut)
    assert kept.length_after_m <= path_length(taut) and apf.judge_path(scene, kept.path).ok
    blocked = apf.load_scene(BLOCKED)
    slack = Smoother(blocked, SmootherSettings(points=40), reuse=False).solve(BLOCKED_PATH)
    assert slack.success and slack.length_after_m < path_length(BLOCKED_PATH)
    assert slack.smoothness_after < slack.smoothness_before
    monkeypatch.setattr(problem_module.SmoothingProblem, "length_bound", lambda self, length, length0: np.inf)
    monkeypatch.setattr(module, "_capped", lambda X, P0, length: X)
    free = Smoother(scene, SmootherSettings(points=40), reuse=False).solve(taut)
    assert free.success and free.length_after_m > path_length(taut) + 0.1


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000))
def test_smoothed_paths_are_never_longer_than_their_input(seed):
    """Random zigzags among the blocked scene's boxes: whatever the smoother returns is no longer than its input
    and passes the judge (a smoothed path, or the input kept)."""
    scene = apf.load_scene(BLOCKED)
    rng = np.random.default_rng(seed)
    free = rng.uniform(scene.flight_bounds_min, scene.bounds_max, (400, 3))
    free = free[scene.geometry.distance(free) > scene.clearance + 0.3]
    path = np.vstack([scene.start, free[:int(rng.integers(1, 4))], scene.goal])
    if not apf.judge_path(scene, path).ok:
        path = BLOCKED_PATH
    r = smooth_path(scene, path, SmootherSettings(points=30))
    assert r.length_after_m <= path_length(path) + 1e-9 and r.length_after_m == pytest.approx(path_length(r.path))
    assert apf.judge_path(scene, r.path).ok


def test_the_vertical_take_off_and_landing_legs_are_kept_and_the_rest_keeps_the_ground_clearance():
    """A low start and goal (issue 13): the path handed over is [start, take-off point, ..., landing point, goal];
    the smoother smooths between the take-off and landing points only, never below the flight band."""
    scene = apf.scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [10, 10, 4]}, "start": [1, 1, 0.05],
                                 "goal": [9, 9, 0.0], "clearance": 0.3, "ground_clearance": 1.0,
                                 "obstacles": [{"type": "box", "min": [4, 4, 0], "max": [6, 6, 3]}]})
    up, down = scene.takeoff_point, scene.landing_point
    path = np.array([scene.start, up, [3, 7, 1.0], [7, 7, 1.0], down, scene.goal])
    assert apf.judge_path(scene, path).ok
    r = smooth_path(scene, path, SmootherSettings(points=30))
    assert r.success, r.message
    np.testing.assert_array_equal(r.path[:2], path[:2])
    np.testing.assert_array_equal(r.path[-2:], path[-2:])
    assert len(r.path) == 32 and r.path[2:-2, 2].min() >= scene.flight_bounds_min[2]
    assert apf.judge_path(scene, r.path).ok and r.length_after_m <= r.length_before_m
    # a path without the legs is smoothed whole: its points stay in the band, the judge decides the rest
    plain = smooth_path(scene, path[1:-1], SmootherSettings(points=30))
    assert plain.success and len(plain.path) == 30


def test_each_program_has_its_own_solve_lock():
    """Smoothers of one program share its solver and so its lock; another program solves in parallel."""
    scene, other = apf.load_scene(PAPER_2D), apf.load_scene(BLOCKED)
    a, b = Smoother(scene, SmootherSettings(points=10)), Smoother(scene, SmootherSettings(points=10))
    c = Smoother(other, SmootherSettings(points=10))
    assert a._get(1).lock is b._get(1).lock and a._get(1).solver is b._get(1).solver
    assert c._get(1).lock is not a._get(1).lock
