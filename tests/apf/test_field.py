"""The sigmoid field: the paper's formula, exact derivatives (against finite differences), symbolic and batched use."""

import casadi as ca
import numpy as np
import pytest

from apf import Box, Field


def random_field(seed: int, d: int, m: int) -> Field:
    rng = np.random.default_rng(seed)
    boxes = []
    for _ in range(m):
        lo = rng.uniform(0, 8, d)
        boxes.append(Box(lo, lo + rng.uniform(0.2, 2.5, d), beta=rng.uniform(0.5, 2), gamma=rng.uniform(2, 12)))
    return Field(boxes, d)


def paper_formula(field: Field, X: np.ndarray) -> np.ndarray:
    """Equation 1 as the paper writes it: products of logistic sigmoids, summed over boxes."""
    def sig(s):
        return 1.0 / (1.0 + np.exp(-s))
    return sum(b.beta * np.prod(sig(b.gamma * (X - b.lo)) * sig(b.gamma * (b.hi - X)), axis=1) for b in field.boxes)


@pytest.mark.parametrize("d", [2, 3])
def test_values_are_the_papers_equation(d):
    f = random_field(1, d, 7)
    X = np.random.default_rng(2).uniform(-1, 10, (500, d))
    np.testing.assert_allclose(f.values(X), paper_formula(f, X), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("seed, d", [(3, 2), (4, 3), (5, 3), (6, 2)])
def test_gradient_and_hessian_match_finite_differences(seed, d):
    f = random_field(seed, d, 6)
    rng = np.random.default_rng(seed + 10)
    # points near the boxes, where the field varies
    X = np.array([b.center + rng.uniform(-1, 1, d) * (b.size / 2 + 0.5) for b in f.boxes for _ in range(4)])
    g, H = f.gradients(X), f.hessians(X)
    h = 1e-5
    for k in range(d):
        e = np.zeros(d)
        e[k] = h
        fd_g = (f.values(X + e) - f.values(X - e)) / (2 * h)
        fd_H = (f.gradients(X + e) - f.gradients(X - e)) / (2 * h)
        scale_g = np.abs(g).max() + 1e-12
        scale_H = np.abs(H).max() + 1e-12
        assert np.max(np.abs(fd_g - g[:, k])) <= 1e-6 * scale_g
        assert np.max(np.abs(fd_H - H[:, :, k])) <= 1e-6 * scale_H
    np.testing.assert_allclose(H, H.transpose(0, 2, 1), atol=1e-12)


def test_far_away_is_finite():
    f = Field([Box(np.zeros(3), np.ones(3), gamma=20.0)], 3)
    X = np.array([[1e4, 0.5, 0.5], [-300.0, -300.0, 900.0], [0.5, 0.5, 0.5]])
    assert np.all(np.isfinite(f.values(X)))
    assert np.all(np.isfinite(f.gradients(X)))
    assert np.all(np.isfinite(f.hessians(X)))


def test_symbolic_use_is_the_same_function():
    f = random_field(7, 3, 4)
    X = ca.MX.sym("X", 3, 5)
    expr = f.expr(X)
    F = ca.Function("F", [X], [expr, ca.jacobian(ca.sum2(expr), X)])
    pts = np.random.default_rng(8).uniform(0, 8, (5, 3))
    u, jac = F(pts.T)
    np.testing.assert_allclose(np.asarray(u).ravel(), f.values(pts), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(jac).reshape(3, 5, order="F").T, f.gradients(pts), rtol=1e-10, atol=1e-14)
    u0, g0 = f.value_and_gradient(pts[0])
    assert np.isclose(u0, f.values(pts[:1])[0]) and np.allclose(g0, f.gradients(pts[:1])[0])


def test_no_obstacles_is_zero():
    f = Field([], 2)
    assert np.all(f.values(np.ones((3, 2))) == 0) and np.all(f.gradients(np.ones((3, 2))) == 0)


def test_compiled_equals_map(tmp_path):
    f = random_field(9, 3, 5)
    X = np.random.default_rng(10).uniform(0, 8, (3, 64))
    compiled = f.compiled("gradU", 64, cache_dir=tmp_path)
    np.testing.assert_allclose(np.asarray(compiled(X)), f.gradients(X.T).T, rtol=1e-12, atol=1e-15)
    again = f.compiled("gradU", 64, cache_dir=tmp_path)      # cached library
    assert len(list(tmp_path.glob("*.so"))) == 1 and np.allclose(np.asarray(again(X)), np.asarray(compiled(X)))


def test_wrong_point_shape():
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        random_field(1, 3, 2).values(np.ones((4, 2)))
