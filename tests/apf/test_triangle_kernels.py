"""The compiled scans of apf/obstacles/_kernels.py give the numpy kernels' numbers bit for bit: a point's or a
segment's distance is the least of the numpy per-triangle values over every triangle (no triangle the tree skips
could be lower), a plan-view height the least over every triangle holding the point; on seeded surfaces of every
kind (rough height fields, closed and open meshes, soups of slivers and of mixed sizes), points near and far."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from apf.obstacles.triangles import _PLAN_TOL, TriangleSurface, _point_triangle, _segment_triangle


def _height_field(rng, nx, ny):
    X, Y = np.meshgrid(np.linspace(0, 40, nx), np.linspace(0, 30, ny))
    Z = rng.normal(size=X.shape).cumsum(axis=0) + 4 * np.sin(X / 4)
    a = (np.arange(ny - 1)[:, None] * nx + np.arange(nx - 1)).ravel()
    F = np.concatenate([np.column_stack([a, a + 1, a + nx]), np.column_stack([a + 1, a + nx + 1, a + nx])])
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]), F


def _surfaces(seed):
    rng = np.random.default_rng(seed)
    V, F = _height_field(rng, *rng.integers(4, 30, 2))
    yield TriangleSurface(V, F, kind="height_field")
    m = trimesh.creation.icosphere(2, float(rng.uniform(1, 8)))
    m.vertices += rng.normal(0, 0.05, m.vertices.shape)
    yield TriangleSurface(m.vertices, m.faces, kind="closed")
    t = trimesh.creation.torus(5.0, 1.5)
    yield TriangleSurface(t.vertices, t.faces[: len(t.faces) * 3 // 4], kind="open")
    size = np.exp(rng.uniform(-4, 2, 150))[:, None, None]
    soup = rng.uniform(-10, 10, (150, 1, 3)) + size * rng.normal(size=(150, 3, 3))
    soup[:20, 2] = soup[:20, 0] + 1e-9 * rng.normal(size=(20, 3))      # slivers, thinner than the thin bound
    yield TriangleSurface(soup.reshape(-1, 3), np.arange(450).reshape(150, 3), kind="open")


def _queries(S, rng, n):
    lo, hi = S.bounding_box
    ext = np.maximum(hi - lo, 1.0)
    p = lo - 0.3 * ext + rng.random((n, 3)) * 1.6 * ext
    return p, p + rng.normal(0, 0.2 * float(ext.max()), p.shape)


def _least(kernel, *args_of_pair, T):
    """The least numpy value over every triangle of ``T`` for each query (all pairs at once)."""
    n, m = len(args_of_pair[0]), len(T)
    i, j = np.repeat(np.arange(n), m), np.tile(np.arange(m), n)
    return kernel(*(x[i] for x in args_of_pair), T[j]).reshape(n, m).min(axis=1)


@pytest.mark.parametrize("seed", range(4))
def test_point_and_segment_distances_are_the_numpy_kernels_least_values(seed):
    rng = np.random.default_rng(100 + seed)
    for S in _surfaces(seed):
        p, q = _queries(S, rng, 300)
        T = S._T
        np.testing.assert_array_equal(S.distance(p), _least(_point_triangle, p, T=T), err_msg=repr(S))
        np.testing.assert_array_equal(S.distance(p[:3]), _least(_point_triangle, p[:3], T=T))   # no sorting
        q[:30] = p[:30]                                                 # segments of length 0
        np.testing.assert_array_equal(S.segment_distance(p, q), _least(_segment_triangle, p, q, T=T),
                                      err_msg=repr(S))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("layout", ["grid", "turned", "soup"])
def test_plan_heights_are_the_least_over_every_triangle_holding_the_point(seed, layout):
    """Read from the plan view's grid of cells (``_plan_grid``): a DEM's regular triangles, the same turned and
    sheared (a DEM in another CRS), and a soup of overlapping triangles from slivers to wider than the whole (whose
    cells are widened until the listing stays small)."""
    rng = np.random.default_rng(200 + seed)
    V, F = _height_field(rng, *rng.integers(3, 40, 2))
    if layout == "turned":
        V[:, :2] = V[:, :2] @ np.array([[0.8, 0.3], [-0.6, 1.1]]) + [1e5, -3e4]
    elif layout == "soup":
        size = np.exp(rng.uniform(-5, 4, (300, 1, 1)))
        V = (rng.uniform(0, 40, (300, 1, 3)) + size * rng.normal(size=(300, 3, 3))).reshape(-1, 3)
        F = np.arange(900).reshape(300, 3)
    S = TriangleSurface(V, F, kind="height_field")
    lo, hi = V[:, :2].min(axis=0), V[:, :2].max(axis=0)
    xy = lo - 0.1 * (hi - lo) + rng.random((400, 2)) * 1.2 * (hi - lo)
    xy[:100] = V[rng.integers(0, len(V), 100), :2]                 # on vertices and so on edges: the tolerance
    D = S._plan_list()[0].data
    x = xy[:, None, :] - D[None, :, 0:2]
    v = D[:, 2] * x[..., 0] + D[:, 3] * x[..., 1]
    w = D[:, 4] * x[..., 0] + D[:, 5] * x[..., 1]
    h = D[:, 6] + v * (D[:, 7] - D[:, 6]) + w * (D[:, 8] - D[:, 6])
    inside = (v >= -_PLAN_TOL) & (w >= -_PLAN_TOL) & (v + w <= 1 + _PLAN_TOL)
    expected = np.where(inside, h, np.inf).min(axis=1)
    assert np.isfinite(expected).sum() > 100
    np.testing.assert_array_equal(S.height(xy), np.where(np.isfinite(expected), expected, np.nan))
    start, items = S._plan_list()[0].index.grid()[5:]
    assert len(items) <= 16 * len(D) + 1024 and start[-1] == len(items)


def test_the_kernels_compile_without_a_cache_folder(monkeypatch):
    """Where Numba can keep no cache (it refuses ``cache=True`` with a RuntimeError: a read-only install without a
    home folder) the kernels are compiled for the process instead, and give the same numbers."""
    import numba

    from apf import _jit
    from apf.obstacles import _kernels

    asked = []

    def njit(f, cache=False, **options):
        asked.append(cache)
        if cache:
            raise RuntimeError(f"cannot cache function {f.__name__!r}: no locator available for file")
        return numba.njit(f, **options)

    monkeypatch.setattr(_jit, "njit", njit)

    @_jit.compiled()
    def twice(x: float) -> float:
        return 2.0 * _kernels._dot3(x, 0.0, 0.0, 1.0, 0.0, 0.0)

    assert twice(1.5) == 3.0 and asked == [True, False]
    assert len(twice.signatures) == 1                                   # compiled by Numba, not run as Python


@pytest.mark.parametrize("d", [2, 3])
def test_the_compiled_morton_codes_are_the_trees(d):
    """The queries' sweep order (compiled Morton codes) uses the codes the tree's numpy ``_morton`` gives: points in
    and far outside the triangles' grid (clamped), on its corner."""
    from apf.obstacles import _kernels
    from apf.obstacles.triangles import _Tree

    rng = np.random.default_rng(d)
    tri = rng.uniform(-50, 80, (300, 3, d))
    tree = _Tree(tri)
    x = np.concatenate([rng.uniform(-200, 300, (2000, d)), tri[:, 0], tree.c0[None]])
    np.testing.assert_array_equal(_kernels.morton_codes(x, tree.c0, tree._scale), tree._morton(x))


def test_plan_heights_far_outside_the_grid_are_none():
    """Points beyond the grid, infinitely far or past what an integer holds, fall in its edge cells and are over no
    triangle; in a batch sorted along the Morton curve as in one of a few."""
    V = np.array([[0, 0, 1.0], [10, 0, 2], [0, 10, 3], [10, 10, 4]])
    S = TriangleSurface(V, np.array([[0, 1, 2], [1, 3, 2]]), kind="height_field")
    far = np.array([[np.inf, 5], [-np.inf, 2], [1e300, 1e300], [-1e300, 5], [5, 1e19]])
    for n in (1, 30):
        h = S.height(np.vstack([np.tile(far, (n, 1)), [[5.0, 5.0]]]))
        assert np.isnan(h[:-1]).all() and h[-1] == 2.5
