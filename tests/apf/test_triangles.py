"""Exact distances to triangle surfaces (apf/obstacles/triangles.py): against a brute-force reference over every
triangle, against dense samples of the surface and of the segments, and the sides of height fields and solids."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from apf.errors import ArgumentError
from apf.obstacles.triangles import TriangleSurface, closing_fans, components, hole_fractions, outward, solid_angles

SEEDS = st.integers(0, 2**32 - 1)
FAST = settings(max_examples=25, deadline=None)


# -- references ---------------------------------------------------------------------------------------------------
def _point_segment(p, a, b):
    d = b - a
    dd = d @ d
    t = np.zeros(len(p)) if dd == 0 else np.clip((p - a) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(p - a - t[:, None] * d, axis=1)


def brute_distance(p, V, F):
    """Distance from points to the union of the triangles, one triangle at a time in closed form: the plane's
    distance where the projection falls in the triangle (barycentric coordinates from the normal equations),
    else the nearest edge."""
    best = np.full(len(p), np.inf)
    for f in F:
        a, b, c = V[f]
        best = np.minimum(best, _point_segment(p, a, b))
        best = np.minimum(best, _point_segment(p, b, c))
        best = np.minimum(best, _point_segment(p, c, a))
        E = np.column_stack([b - a, c - a])
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) < 1e-12:
            continue
        vw = np.linalg.solve(E.T @ E, E.T @ (p - a).T).T
        inside = (vw[:, 0] >= 0) & (vw[:, 1] >= 0) & (vw.sum(axis=1) <= 1)
        plane = np.abs((p - a) @ n) / np.linalg.norm(n)
        best = np.where(inside, np.minimum(best, plane), best)
    return best


def surface_samples(V, F, per_edge=40):
    """Points on every triangle on a barycentric lattice; returns them and the largest gap (a lattice cell's
    longest edge: every surface point is within it of a sample)."""
    i, j = np.array([(i, j) for i in range(per_edge + 1) for j in range(per_edge + 1 - i)]).T / per_edge
    tri = V[F]
    pts = tri[:, None, 0] + i[None, :, None] * (tri[:, None, 1] - tri[:, None, 0]) \
        + j[None, :, None] * (tri[:, None, 2] - tri[:, None, 0])
    edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max()
    return pts.reshape(-1, 3), edges / per_edge


def nearest_sample(p, samples):
    from scipy.spatial import cKDTree

    return cKDTree(samples).query(p)[0]


# -- random surfaces ----------------------------------------------------------------------------------------------
def height_field(rng, nx=None, ny=None):
    """A TIN over a grid of ``nx x ny`` vertices (1 m cells, each split along its 00-11 diagonal)."""
    nx = nx or int(rng.integers(2, 5))
    ny = ny or int(rng.integers(2, 5))
    x, y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float), indexing="ij")
    z = rng.uniform(-1.0, 1.0, (nx, ny))
    V = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    k = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = k[:-1, :-1].ravel(), k[1:, :-1].ravel(), k[1:, 1:].ravel(), k[:-1, 1:].ravel()
    F = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return V, F, z


def tin_height(z, xy):
    """The TIN's height at plan points, from the cell and the side of its diagonal (independent of the code)."""
    i = np.clip(np.floor(xy[:, 0]).astype(int), 0, z.shape[0] - 2)
    j = np.clip(np.floor(xy[:, 1]).astype(int), 0, z.shape[1] - 2)
    u, v = xy[:, 0] - i, xy[:, 1] - j
    z00, z10, z11, z01 = z[i, j], z[i + 1, j], z[i + 1, j + 1], z[i, j + 1]
    return np.where(u >= v, z00 + u * (z10 - z00) + v * (z11 - z10), z00 + v * (z01 - z00) + u * (z11 - z01))


def rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def cube(rng):
    """A random box (random size, rotation and place) as 12 triangles, with its half sizes, rotation, centre."""
    half = rng.uniform(0.3, 1.5, 3)
    R, c = rotation(rng), rng.uniform(-1, 1, 3)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    V = (corners * half) @ R.T + c
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return V, F, half, R, c


def box_signed(p, half, R, c):
    q = np.abs((p - c) @ R) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def tetrahedron(rng):
    while True:
        V = rng.uniform(-1, 1, (4, 3))
        if abs(np.linalg.det(V[1:] - V[0])) > 0.2:
            return V, np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])


def soup(rng):
    V = rng.uniform(-1, 1, (int(rng.integers(3, 13)), 3))
    F = np.array([rng.choice(len(V), 3, replace=False) for _ in range(int(rng.integers(1, 7)))])
    return V, F


def any_surface(rng):
    which = int(rng.integers(4))
    if which == 0:
        V, F, _ = height_field(rng)
        return TriangleSurface(V, F, kind="height_field"), V, F
    if which == 1:
        V, F, *_ = cube(rng)
        return TriangleSurface(V, F, kind="closed"), V, F
    if which == 2:
        V, F = tetrahedron(rng)
        return TriangleSurface(V, F, kind="closed"), V, F
    V, F = soup(rng)
    return TriangleSurface(V, F), V, F


def points_near(rng, V, n, spread=1.5):
    lo, hi = V.min(axis=0) - spread, V.max(axis=0) + spread
    return rng.uniform(lo, hi, (n, 3))


# -- distances ----------------------------------------------------------------------------------------------------
@FAST
@given(SEEDS)
def test_distance_equals_brute_force_and_dense_samples(seed):
    rng = np.random.default_rng(seed)
    S, V, F = any_surface(rng)
    p = points_near(rng, V, 200)
    d = S.distance(p)
    assert np.allclose(d, brute_distance(p, V, F), rtol=0, atol=1e-9)
    samples, gap = surface_samples(V, F)
    near = nearest_sample(p, samples)
    assert np.all(d <= near + 1e-9)            # never above a distance to a point of the surface
    assert np.all(near - d <= gap + 1e-9)      # and within the sampling gap of their least


@FAST
@given(SEEDS)
def test_distance_exact_on_many_triangles(seed):
    """A larger TIN (hundreds of triangles: the k-d tree's pruning at work) against brute force."""
    rng = np.random.default_rng(seed)
    V, F, _ = height_field(rng, 10, 9)
    V[:, 2] *= rng.uniform(0.1, 4.0)
    S = TriangleSurface(V, F, kind="height_field")
    p = points_near(rng, V, 100, spread=4.0)
    assert np.allclose(S.distance(p), brute_distance(p, V, F), rtol=0, atol=1e-9)


def test_distance_with_mixed_triangle_sizes():
    """A few huge triangles among many small ones (their own k-d tree) stay exact."""
    rng = np.random.default_rng(7)
    V1, F1, _ = height_field(rng, 10, 10)
    big = np.array([[-40.0, -40.0, 3.0], [60.0, -40.0, 5.0], [0.0, 70.0, -2.0]])
    V = np.vstack([V1, big])
    F = np.vstack([F1, [[len(V1), len(V1) + 1, len(V1) + 2]]])
    S = TriangleSurface(V, F)
    p = points_near(rng, V1, 300, spread=6.0)
    assert np.allclose(S.distance(p), brute_distance(p, V, F), rtol=0, atol=1e-9)


@pytest.mark.parametrize("count", [1, 2, 7, 9, 33, 257, 1031])
def test_distance_exact_whatever_the_number_of_triangles(count):
    """The box hierarchy pads its last leaf and its last groups (repeated triangles, empty boxes): any number of
    triangles, in one cluster or scattered, gives the brute-force distance; with a tolerance an upper bound within
    it."""
    rng = np.random.default_rng(count)
    centres = rng.uniform(-50, 50, (count, 3)) * (rng.random((count, 1)) < 0.5)
    V = (centres[:, None, :] + rng.normal(size=(count, 3, 3)) * rng.uniform(0.1, 5.0, (count, 1, 1))).reshape(-1, 3)
    F = np.arange(3 * count).reshape(-1, 3)
    S = TriangleSurface(V, F)
    p = np.vstack([points_near(rng, V, 150, spread=3.0), rng.uniform(-200, 200, (50, 3))])
    exact = brute_distance(p, V, F)
    assert np.allclose(S.distance(p), exact, rtol=0, atol=1e-9)
    tol = rng.uniform(0.0, 2.0, len(p))
    d = S.distance(p, tol)
    assert np.all(d >= exact - 1e-9) and np.all(d <= exact + tol + 1e-9)


def test_distance_and_segments_on_a_long_cliff():
    """A height field with a cliff (long steep triangles among flat ones, split into pieces) and points and
    segments at every distance from it: the brute-force values."""
    rng = np.random.default_rng(5)
    x, y = np.meshgrid(np.arange(30.0), np.arange(24.0), indexing="ij")
    z = 40.0 / (1.0 + np.exp(-(x - 15.0) * 2.5)) + 0.3 * np.sin(y)
    V = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange(V.shape[0]).reshape(x.shape)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[:-1, 1:], idx[1:, 1:]
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([b, d, c], -1).reshape(-1, 3)])
    S = TriangleSurface(V, F, kind="height_field")
    p = np.column_stack([rng.uniform(-5, 35, 300), rng.uniform(-5, 28, 300), rng.uniform(-10, 80, 300)])
    assert np.allclose(S.distance(p), brute_distance(p, V, F), rtol=0, atol=1e-9)
    q = p[:40] + rng.normal(size=(40, 3)) * 4.0
    seg = S.segment_distance(p[:40], q)
    t = np.linspace(0.0, 1.0, 401)
    along = brute_distance((p[:40, None] + t[None, :, None] * (q - p[:40])[:, None]).reshape(-1, 3), V, F)
    along = along.reshape(40, -1).min(axis=1)
    assert np.all(seg <= along + 1e-9)
    assert np.all(along - seg <= np.linalg.norm(q - p[:40], axis=1) / 800 + 1e-9)


def test_degenerate_triangles_are_their_edges():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2], [0, 3, 4]])          # collinear; two equal vertices
    S = TriangleSurface(V, F)
    p = np.random.default_rng(0).uniform(-1, 3, (200, 3))
    ref = np.minimum(_point_segment(p, V[0], V[2]), _point_segment(p, V[0], V[4]))
    assert np.allclose(S.distance(p), ref, atol=1e-12)


def test_thin_triangle_far_from_the_origin():
    """Conditioning: a sliver 1e-5 wide, 1 km from the origin, against the closed form in long double."""
    a = np.array([1000.0, 2000.0, 300.0])
    V = np.array([a, a + [2.0, 0.5, 0.1], a + [1.0, 0.25, 0.05] + [0.0, 1e-5, -2e-5]])
    S = TriangleSurface(V, np.array([[0, 1, 2]]))
    p = a + np.random.default_rng(1).normal(size=(300, 3))
    assert np.allclose(S.distance(p), brute_distance(p, V, np.array([[0, 1, 2]])), atol=1e-9)


def test_tolerance_gives_an_upper_bound_within_it():
    rng = np.random.default_rng(3)
    V, F, *_ = cube(rng)
    S = TriangleSurface(V, F, kind="closed")
    p = points_near(rng, V, 400)
    d = S.distance(p)
    for tol in (0.05, 0.5):
        u = S.distance(p, tol=tol)
        assert np.all(u >= d - 1e-12) and np.all(u <= d + tol + 1e-12)


# -- segments -----------------------------------------------------------------------------------------------------
@FAST
@given(SEEDS)
def test_segment_distance_against_dense_samples_along_it(seed):
    rng = np.random.default_rng(seed)
    S, V, F = any_surface(rng)
    a = points_near(rng, V, 40)
    b = a + rng.normal(size=a.shape) * rng.uniform(0.0, 2.0, (40, 1))
    b[:5] = a[:5]                                 # zero-length segments are points
    b[5:10] = a[5:10] + 1e-3 * (V[F[0, 1]] - V[F[0, 0]])   # parallel to an edge
    seg = S.segment_distance(a, b)
    t = np.linspace(0.0, 1.0, 401)
    along = S.distance((a[:, None] + t[None, :, None] * (b - a)[:, None]).reshape(-1, 3)).reshape(40, -1)
    step = np.linalg.norm(b - a, axis=1) / 400
    assert np.all(seg <= along.min(axis=1) + 1e-9)          # never above a point of the segment
    assert np.all(along.min(axis=1) - seg <= step / 2 + 1e-9)   # within the sampling step (1-Lipschitz)
    assert np.allclose(seg[:5], S.distance(a[:5]), atol=1e-12)


@FAST
@given(SEEDS)
def test_segment_crossing_a_triangle_gives_zero(seed):
    rng = np.random.default_rng(seed)
    S, V, F = any_surface(rng)
    f = F[int(rng.integers(len(F)))]
    w = rng.dirichlet(np.ones(3))
    x = w @ V[f]
    n = np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])
    if np.linalg.norm(n) < 1e-6:
        return
    n /= np.linalg.norm(n)
    s, t = rng.uniform(0.1, 2.0, 2)
    assert S.segment_distance(x + s * n, x - t * n)[0] <= 1e-12
    assert S.distance(x[None])[0] <= 1e-12


def test_segment_distance_on_a_large_tin_against_brute_force_samples():
    rng = np.random.default_rng(11)
    V, F, _ = height_field(rng, 12, 12)
    S = TriangleSurface(V, F, kind="height_field")
    a = points_near(rng, V, 30, spread=3.0)
    b = a + rng.normal(size=a.shape) * 3.0
    seg = S.segment_distance(a, b)
    t = np.linspace(0.0, 1.0, 601)
    along = brute_distance((a[:, None] + t[None, :, None] * (b - a)[:, None]).reshape(-1, 3), V, F).reshape(30, -1)
    step = np.linalg.norm(b - a, axis=1) / 600
    assert np.all(seg <= along.min(axis=1) + 1e-9)
    assert np.all(along.min(axis=1) - seg <= step / 2 + 1e-9)


# -- sides --------------------------------------------------------------------------------------------------------
@FAST
@given(SEEDS)
def test_height_field_height_and_sign(seed):
    rng = np.random.default_rng(seed)
    V, F, z = height_field(rng)
    S = TriangleSurface(V, F, kind="height_field")
    nx, ny = z.shape
    xy = rng.uniform([0, 0], [nx - 1, ny - 1], (200, 2))
    h = S.height(xy)
    assert np.allclose(h, tin_height(z, xy), atol=1e-12)
    assert np.all(np.isnan(S.height(np.array([[-0.5, 0.5], [nx - 0.5, 0.5], [0.5, ny + 1.0]]))))
    gap = rng.uniform(0.05, 3.0, 200)
    above = S.signed_distance(np.column_stack([xy, h + gap]))
    below = S.signed_distance(np.column_stack([xy, h - gap]))
    assert np.all(above > 0) and np.all(below < 0)
    assert np.allclose(np.abs(below), S.distance(np.column_stack([xy, h - gap])))
    outside = np.column_stack([rng.uniform(nx, nx + 3, 50), rng.uniform(-3, ny + 3, 50), rng.uniform(-5, 5, 50)])
    assert np.all(S.signed_distance(outside) > 0)      # outside the footprint counts as above


@FAST
@given(SEEDS)
def test_closed_box_signed_distance_is_exact(seed):
    rng = np.random.default_rng(seed)
    V, F, half, R, c = cube(rng)
    S = TriangleSurface(V, F, kind="closed")
    p = points_near(rng, V, 300, spread=1.0)
    ref = box_signed(p, half, R, c)
    clear = np.abs(ref) > 1e-6
    assert np.allclose(S.signed_distance(p)[clear], ref[clear], atol=1e-9)


def test_closed_box_on_a_grid_of_nice_coordinates():
    """Rays through edges and diagonals: a unit cube and grid nodes on x = y planes and the like."""
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    F = cube(np.random.default_rng(0))[1]
    S = TriangleSurface(V, F, kind="closed")
    g = np.stack(np.meshgrid(*[np.linspace(-0.5, 1.5, 21)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    ref = box_signed(g, np.full(3, 0.5), np.eye(3), np.full(3, 0.5))
    clear = np.abs(ref) > 1e-9
    assert np.allclose(S.signed_distance(g)[clear], ref[clear], atol=1e-12)


@FAST
@given(SEEDS)
def test_tetrahedron_inside_and_outside(seed):
    rng = np.random.default_rng(seed)
    V, F = tetrahedron(rng)
    S = TriangleSurface(V, F, kind="closed")
    w = rng.dirichlet(np.full(4, 4.0), 100)
    inside = w @ V
    depth = S.distance(inside)
    sd = S.signed_distance(inside)
    assert np.all(sd[depth > 1e-6] < 0)
    centre = V.mean(axis=0)
    far = centre + 3.0 * np.abs(V - centre).max() * rng.normal(size=(100, 3)) / 0.3
    far = far[np.linalg.norm(far - centre, axis=1) > 2 * np.linalg.norm(V - centre, axis=1).max()]
    assert np.all(S.signed_distance(far) > 0)


def test_open_surface_is_unsigned():
    V, F = soup(np.random.default_rng(5))
    S = TriangleSurface(V, F)
    p = np.random.default_rng(6).uniform(-2, 2, (100, 3))
    assert np.array_equal(S.signed_distance(p), S.distance(p))
    assert np.array_equal(S.signed_segment_distance(p[:50], p[50:]), S.segment_distance(p[:50], p[50:]))
    assert not S.negative_side(p).any()


# -- signed segments ----------------------------------------------------------------------------------------------
@FAST
@given(SEEDS)
def test_signed_segment_distance_on_a_box(seed):
    rng = np.random.default_rng(seed)
    V, F, half, R, c = cube(rng)
    S = TriangleSurface(V, F, kind="closed")
    a = points_near(rng, V, 80, spread=2.0)
    b = a + rng.normal(size=a.shape)
    sa, sb = box_signed(a, half, R, c), box_signed(b, half, R, c)
    out = S.signed_segment_distance(a, b)
    plain = S.segment_distance(a, b)
    clear = (sa > 1e-6) & (sb > 1e-6) & (plain > 1e-9)
    assert np.allclose(out[clear], plain[clear], atol=1e-12)
    assert np.all(out[~clear] <= 1e-12)
    reach = (np.minimum(sa, sb) < -1e-6)
    assert np.all(out[reach] < 0)


def test_signed_segment_under_the_rim_of_a_height_field():
    rng = np.random.default_rng(2)
    V, F, z = height_field(rng, 4, 4)
    S = TriangleSurface(V, F, kind="height_field")
    # both ends outside the footprint (above by convention), passing under the surface's corner region
    a, b = np.array([[-1.0, 1.5, -5.0]]), np.array([[1.5, -1.0, -5.0]])
    assert S.signed_distance(a)[0] > 0 and S.signed_distance(b)[0] > 0 and S.segment_distance(a, b)[0] > 0
    assert S.signed_segment_distance(a, b)[0] <= 0
    # the same segment over the surface keeps its distance
    a2, b2 = a + [0, 0, 9.0], b + [0, 0, 9.0]
    assert S.signed_segment_distance(a2, b2)[0] == pytest.approx(S.segment_distance(a2, b2)[0])
    # a segment from above to below is <= 0
    xy = np.array([[1.3, 1.7]])
    h = S.height(xy)[0]
    assert S.signed_segment_distance(np.array([[1.3, 1.7, h + 1]]), np.array([[1.3, 1.7, h - 1]]))[0] <= 0


# -- the object ---------------------------------------------------------------------------------------------------
def test_immutable_and_checked():
    V, F, _ = height_field(np.random.default_rng(0), 3, 3)
    S = TriangleSurface(V, F, kind="height_field")
    with pytest.raises(ValueError):
        S.vertices[0, 0] = 5.0
    with pytest.raises(AttributeError):
        S.kind = "open"
    lo, hi = S.bounding_box
    assert np.allclose(lo, V.min(axis=0)) and np.allclose(hi, V.max(axis=0))
    for bad in [dict(vertices=V[:, :2], faces=F), dict(vertices=V, faces=F + 100),
                dict(vertices=np.where(V == V[0, 0], np.nan, V), faces=F), dict(vertices=V, faces=F[:0]),
                dict(vertices=V, faces=F, kind="solid"), dict(vertices=V, faces=F + 0.5),
                dict(vertices=V, faces=F, solid=np.ones(len(F), dtype=bool)),
                dict(vertices=V, faces=F, kind="closed", solid=np.ones(len(F) - 1, dtype=bool)),
                dict(vertices=V, faces=F, kind="closed", solid=np.ones(len(F)))]:
        with pytest.raises(ArgumentError):
            TriangleSurface(**bad)
    with pytest.raises(ArgumentError):
        TriangleSurface(V, F).height(np.zeros((1, 2)))
    with pytest.raises(ArgumentError):
        S.distance(np.zeros((2, 2)))


def test_pickles():
    import pickle

    V, F, *_ = cube(np.random.default_rng(8))
    S = TriangleSurface(V, F, kind="closed")
    p = np.random.default_rng(9).uniform(-2, 2, (50, 3))
    T = pickle.loads(pickle.dumps(S))
    assert T.kind == "closed" and np.array_equal(T.signed_distance(p), S.signed_distance(p))
    W = np.vstack([V, V + 5.0])                       # a solid box beside a box-shaped sheet
    mask = np.r_[np.ones(len(F), dtype=bool), np.zeros(len(F), dtype=bool)]
    S = TriangleSurface(W, np.vstack([F, F + 8]), kind="closed", solid=mask)
    T = pickle.loads(pickle.dumps(S))
    assert np.array_equal(T.solid, mask) and np.array_equal(T.signed_distance(p), S.signed_distance(p))


# -- the inside of solids: orientation, fans, winding numbers -------------------------------------------------------
def edge_balance(F, tri=None, w=None):
    """Net uses of every undirected edge ``(lo, hi)`` of the faces (+1 from lo to hi, -1 back), the nonzero ones:
    an independent count over Python tuples."""
    net = {}
    for f in F:
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            if a != b:                                 # an edge from a vertex to itself is none
                key, s = ((a, b), 1) if a < b else ((b, a), -1)
                net[key] = net.get(key, 0) + s
    return {k: v for k, v in net.items() if v}


@FAST
@given(SEEDS)
def test_outward_mends_flips_and_turns_inverted_pieces(seed):
    rng = np.random.default_rng(seed)
    pieces = [cube(rng)[:2] for _ in range(int(rng.integers(1, 4)))]
    V = np.vstack([p[0] for p in pieces])
    F = np.vstack([p[1] + 8 * k for k, p in enumerate(pieces)])
    assert np.array_equal(outward(V, F), F) and not edge_balance(F)       # already outward: as it was
    G = F.copy()
    flip = rng.random(len(G)) < rng.uniform(0.05, 0.95)
    G[flip] = G[flip][:, ::-1]
    H = outward(V, G)
    assert not edge_balance(H)                                         # every edge used once each way
    assert {tuple(sorted(f)) for f in H} == {tuple(sorted(f)) for f in F}
    centres = np.array([p[0].mean(axis=0) for p in pieces])
    w = solid_angles(V[H], centres)                                   # 1 inside each, more where they overlap
    assert np.allclose(w, np.round(w), atol=1e-9) and np.all(np.round(w) >= 1)


@FAST
@given(SEEDS)
def test_fans_close_any_soup(seed):
    """Faces less their weighted fans use every edge as often each way, whatever the triangles."""
    rng = np.random.default_rng(seed)
    V = rng.uniform(-1, 1, (int(rng.integers(3, 20)), 3))
    F = rng.integers(0, len(V), (int(rng.integers(1, 30)), 3))
    tri, w, face = closing_fans(V, F)
    assert len(tri) == len(w) == len(face) and np.all(w == np.round(w)) and np.all(w != 0)
    index = {tuple(v): k for k, v in enumerate(V)}
    net = edge_balance(F)
    for t, m in zip(tri, w, strict=True):                              # each fan (o, i, j) of weight m
        i, j = index[tuple(t[1])], index[tuple(t[2])]
        o = index.setdefault(("apex", *t[0]), len(index))
        for a, b in ((o, i), (i, j), (j, o)):
            key, s = ((a, b), 1) if a < b else ((b, a), -1)
            net[key] = net.get(key, 0) - m * s
    assert not {k: v for k, v in net.items() if v}                     # every edge balanced, the apexes' too
    labels = components(F)
    assert labels.shape == (len(F),) and np.all(labels[face] >= 0)


def test_hole_fractions_of_known_shapes():
    V, F, *_ = cube(np.random.default_rng(4))
    piece, holes = hole_fractions(V, F)
    assert np.all(piece == 0) and holes.tolist() == [0.0]
    area = 0.5 * np.linalg.norm(np.cross(V[F][:, 1] - V[F][:, 0], V[F][:, 2] - V[F][:, 0]), axis=1)
    _, holes = hole_fractions(V, F[1:])
    assert holes[0] == pytest.approx(area[0] / area[1:].sum())
    _, holes = hole_fractions(V, np.vstack([F, F[:3]]))                 # duplicates are no holes
    assert holes.tolist() == [0.0]
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    assert hole_fractions(flat, np.array([[0, 1, 2]]))[1][0] == pytest.approx(1.0)     # a sheet: its own lid
    assert hole_fractions(flat, np.array([[0, 1, 1]]))[1][0] == np.inf                 # no area
