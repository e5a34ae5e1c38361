"""Terrain from a DEM GeoTIFF (apf/obstacles/terrain.py): ENU placement, exact distance, the safe zone's proof,
errors, summary, pictures, and the DEM writers and shipped terrain scenes (comparisons/terrain_scenes.py)."""

from __future__ import annotations

import json
import math
import time

import casadi as ca
import numpy as np
import pymap3d
import pyproj
import pytest
import rasterio
import yaml
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apf.errors import SceneError
from apf.obstacles.base import ParseContext
from apf.obstacles.terrain import Terrain, bspline_function
from apf.scene import Origin
from comparisons.terrain_scenes import hills_3arcsec_dem, sea_cliff_dem, write_dem
from tests.common import SCENES

LON, LAT = 17.5, 60.0          # 2.5 degrees east of UTM 33N's central meridian: a convergence of ~2.2 degrees
ORIGIN = Origin(LAT, LON, 0.0)
HYPO = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


# -- helpers ------------------------------------------------------------------------------------------------------
def cliff(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """A 15 m face at ~70 degrees across y ~ 0 (wavy), a gentle beach south of it, a plateau north."""
    run = 15.0 / math.tan(math.radians(70.0))
    foot = 1.5 * np.sin(X / 4.0) - run / 2
    t = np.clip((Y - foot) / run, 0.0, 1.0)
    return 1.0 + 0.05 * X + 15.0 * t + 0.3 * np.sin(X / 3.0) * np.cos(Y / 5.0)


def utm_dem(path, fn=cliff, *, rows=40, cols=36, cell=1.0, nodata=None, holes=()):
    """Write a UTM 33N float32 DEM centred at (LAT, LON) with heights ``fn(east, north)`` (metres from the centre),
    ``rows x cols`` cells of ``cell`` metres, ``nodata`` at the ``(row, col)`` cells in ``holes``."""
    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True).transform(LON, LAT)
    x = (np.arange(cols) + 0.5) * cell - cols * cell / 2
    y = rows * cell / 2 - (np.arange(rows) + 0.5) * cell
    Z = fn(*np.meshgrid(x, y)).astype("float32")
    for r, c in holes:
        Z[r, c] = nodata
    transform = Affine(cell, 0.0, e0 - cols * cell / 2, 0.0, -cell, n0 + rows * cell / 2)
    write_dem(path, Z, transform, "EPSG:32633", nodata)
    return path


def context(folder, bmin=(-12.0, -14.0, -5.0), bmax=(12.0, 14.0, 30.0), *, origin=ORIGIN,
            dimension=3, beta=1.0, gamma=4.0) -> ParseContext:
    return ParseContext(source=str(folder / "scene.yaml"), key="obstacles[0]", dimension=dimension, beta=beta,
                        gamma=gamma, base_dir=folder, origin=origin,
                        bounds_min=None if bmin is None else np.array(bmin, float),
                        bounds_max=None if bmax is None else np.array(bmax, float))


def load(folder, file="dem.tif", **kw) -> Terrain:
    return Terrain.from_dict({"type": "terrain", "file": file}, context(folder, **kw))


def tin_triangles(xyz: np.ndarray) -> np.ndarray:
    """The TIN of a vertex grid ``(rows, cols, 3)`` as the module documents it, ``(F, 3, 3)``: two triangles a cell,
    (r, c) (r+1, c) (r, c+1) and (r+1, c) (r+1, c+1) (r, c+1)."""
    a, b, c, d = xyz[:-1, :-1], xyz[1:, :-1], xyz[:-1, 1:], xyz[1:, 1:]
    return np.concatenate([np.stack([a, b, c], 2).reshape(-1, 3, 3), np.stack([b, d, c], 2).reshape(-1, 3, 3)])


def dense_samples(tris: np.ndarray, n: int) -> np.ndarray:
    """Points on every triangle, a barycentric lattice of step 1/n, ``(F * k, 3)``."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = i + j <= n
    u, v = i[keep] / n, j[keep] / n
    w = np.column_stack([1 - u - v, u, v])
    return np.einsum("kt,ftd->fkd", w, tris).reshape(-1, 3)


def field_function(terrains) -> ca.Function:
    p = ca.SX.sym("p", 3)
    U = Terrain.field_terms(terrains, p)
    return ca.Function("U", [p], [U, ca.gradient(U, p), ca.hessian(U, p)[0]])


def tin_height_max(terrain: Terrain, xy: np.ndarray, half: float, n: int = 9) -> np.ndarray:
    """The largest surface height over the square of half-width ``half`` about each point, sampled on an n x n
    lattice (a lower bound of the true maximum)."""
    s = np.linspace(-half, half, n)
    dx, dy = (g.ravel() for g in np.meshgrid(s, s))
    q = (xy[:, None, :] + np.stack([dx, dy], -1)[None]).reshape(-1, 2)
    return terrain.height(q).reshape(len(xy), -1).max(axis=1) - terrain.margin


@pytest.fixture(scope="module")
def cliff_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cliff")
    utm_dem(folder / "dem.tif")
    return folder


@pytest.fixture(scope="module")
def terrain(cliff_dir) -> Terrain:
    return load(cliff_dir)


# -- placement ----------------------------------------------------------------------------------------------------
def test_vertices_are_placed_exactly_in_enu(terrain, cliff_dir):
    dem = terrain.dem
    r0, c0, rows, cols = dem.window
    with rasterio.open(cliff_dir / "dem.tif") as src:
        T, Z = src.transform, src.read(1).astype(float)
    to_geo = pyproj.Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True)
    for r, c in [(r0, c0), (r0 + rows - 1, c0 + cols - 1), (r0 + 7, c0 + 11), (r0 + rows // 2, c0 + 3)]:
        e, n = T.c + T.a * (c + 0.5) + T.b * (r + 0.5), T.f + T.d * (c + 0.5) + T.e * (r + 0.5)
        lon, lat = to_geo.transform(e, n)
        expect = pymap3d.geodetic2enu(lat, lon, Z[r, c], LAT, LON, 0.0)
        np.testing.assert_allclose(dem.xyz[r - r0, c - c0], expect, atol=1e-6)


def test_utm_grid_is_rotated_against_enu_by_the_meridian_convergence(terrain):
    xyz = terrain.dem.xyz
    east = (xyz[:, 1:, :2] - xyz[:, :-1, :2]).reshape(-1, 2).mean(axis=0)        # along a row: grid east
    south = (xyz[1:, :, :2] - xyz[:-1, :, :2]).reshape(-1, 2).mean(axis=0)       # down a column: grid south
    convergence = math.degrees(math.atan(math.tan(math.radians(LON - 15.0)) * math.sin(math.radians(LAT))))
    assert 2.0 < convergence < 2.3
    # east of the central meridian grid north lies east of true north: grid east points a little south of ENU east
    assert math.degrees(math.atan2(east[1], east[0])) == pytest.approx(-convergence, abs=0.05)
    assert math.degrees(math.atan2(-south[0], -south[1])) == pytest.approx(convergence, abs=0.05)
    # and scaled: 1 m of UTM is 1 / k metres on the ground (k ~ 0.9996 + a little 2.5 degrees off the meridian)
    assert 0.999 < np.linalg.norm(east) < 1.0005 and 0.999 < np.linalg.norm(south) < 1.0005


def test_window_covers_the_bounds_plus_two_cells(terrain):
    dem = terrain.dem
    xy = dem.xyz[..., :2]
    inner = dem.xyz[2:-2, 2:-2, :2]
    assert inner[..., 0].min() <= -12 + 1.1 and inner[..., 0].max() >= 12 - 1.1
    assert xy[..., 0].min() < -12 - 1.5 and xy[..., 1].max() > 14 + 1.5
    assert dem.window[2] < 40 and dem.window[3] < 36            # not the whole DEM


# -- exact distance -----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Terrain:
    folder = tmp_path_factory.mktemp("small")
    rng = np.random.default_rng(3)
    bumps = rng.normal(0.0, 1.5, (14, 12))
    utm_dem(folder / "dem.tif", lambda X, Y: bumps + 0.3 * X, rows=14, cols=12, cell=2.0)
    return load(folder, bmin=(-7.0, -8.0, -10.0), bmax=(7.0, 8.0, 20.0))


@pytest.fixture(scope="module")
def small_samples(small) -> tuple[np.ndarray, float]:
    n = 24
    tris = tin_triangles(small.dem.xyz)
    longest = float(np.max(np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2)))
    return dense_samples(tris, n), longest / n          # every surface point is within longest / n of a sample


@HYPO
@given(u=st.floats(0, 1), v=st.floats(0, 1), dz=st.floats(0.05, 6.0))
def test_distance_is_the_euclidean_distance_to_the_tin(small, small_samples, u, v, dz):
    samples, spacing = small_samples
    xy = np.array([-7 + 14 * u, -8 + 16 * v])
    p = np.append(xy, small.height(xy[None])[0] + dz)
    d = float(Terrain.distance([small], p[None])[0])
    sampled = float(np.linalg.norm(samples - p, axis=1).min())
    assert 0 < d <= sampled + 1e-9
    assert sampled - d <= spacing


@HYPO
@given(u=st.floats(0, 1), v=st.floats(0, 1), dz=st.floats(0.05, 6.0))
def test_points_below_ground_are_negative(small, small_samples, u, v, dz):
    samples, spacing = small_samples
    xy = np.array([-7 + 14 * u, -8 + 16 * v])
    p = np.append(xy, small.height(xy[None])[0] - dz)
    d = float(Terrain.distance([small], p[None])[0])
    assert d < 0
    assert -d == pytest.approx(float(np.linalg.norm(samples - p, axis=1).min()), abs=spacing)


def test_segment_distance(small, small_samples):
    samples, spacing = small_samples
    rng = np.random.default_rng(0)
    xy = rng.uniform([-7, -8], [7, 8], (40, 2))
    a = np.column_stack([xy[:20], small.height(xy[:20]) + rng.uniform(0.5, 4, 20)])
    b = np.column_stack([xy[20:], small.height(xy[20:]) + rng.uniform(0.5, 4, 20)])
    seg = Terrain.segment_distance([small], a, b)
    t = np.linspace(0, 1, 200)
    for k in range(20):
        pts = a[k] + t[:, None] * (b[k] - a[k])
        along = Terrain.distance([small], pts)
        if along.min() > 0:
            assert seg[k] <= along.min() + 1e-9
            assert seg[k] >= along.min() - np.linalg.norm(b[k] - a[k]) / 199
        else:
            assert seg[k] <= 0
    grown = small.inflated(0.5)
    np.testing.assert_allclose(Terrain.segment_distance([grown], a, b), seg - 0.5)
    np.testing.assert_allclose(Terrain.distance([grown], a), Terrain.distance([small], a) - 0.5)


# -- the field and its safe zone ----------------------------------------------------------------------------------
def test_spline_reproduces_constants_and_lines():
    gx, gy = np.linspace(-3.0, 9.0, 13), np.linspace(2.0, 4.5, 11)
    rng = np.random.default_rng(1)
    f, (x0, x1, y0, y1) = bspline_function(gx, gy, np.full((13, 11), 7.25), "const")
    assert (x0, x1) == pytest.approx((-2.0, 8.0)) and (y0, y1) == pytest.approx((2.25, 4.25))
    pts = rng.uniform([x0, y0], [x1, y1], (50, 2))
    np.testing.assert_allclose(np.array(f.map(50)(pts.T)).ravel(), 7.25, rtol=1e-12)
    line = 0.5 * gx[:, None] - 2.0 * gy[None, :] + 3.0
    f, _ = bspline_function(gx, gy, line, "line")
    np.testing.assert_allclose(np.array(f.map(50)(pts.T)).ravel(), 0.5 * pts[:, 0] - 2.0 * pts[:, 1] + 3.0,
                               atol=1e-10)
    # control point i sits at the centre of its support: a bump at node (6, 5) peaks there
    bump = np.zeros((13, 11))
    bump[6, 5] = 1.0
    f, _ = bspline_function(gx, gy, bump, "bump")
    assert float(f([gx[6], gy[5]])) == pytest.approx((2 / 3) ** 2)


@pytest.mark.parametrize("shape", [(1, 1), (5, 3), (17, 40)])
def test_window_max_is_scipys_maximum_filter(shape):
    from scipy.ndimage import maximum_filter

    from apf.obstacles.terrain import _window_max

    rng = np.random.default_rng(sum(shape))
    z = rng.normal(size=shape)
    z[rng.random(shape) < 0.2] = -np.inf
    for size in (1, 2, 3, 4, 7, 8, 45):
        for axis in (0, 1):
            want = maximum_filter(z, size=(size, 1) if axis == 0 else (1, size), mode="constant", cval=-np.inf)
            np.testing.assert_array_equal(_window_max(z, size, axis), want)


@pytest.mark.parametrize("margin", [0.0, 1.5])
def test_spline_bounds_the_largest_height_over_the_square(terrain, margin):
    grown = terrain.inflated(margin)
    S, (x0, x1, y0, y1) = grown.spline()
    assert x0 <= -12 and x1 >= 12 and y0 <= -14 and y1 >= 14
    rng = np.random.default_rng(2)
    xy = np.vstack([rng.uniform([-12, -14], [12, 14], (300, 2)), rng.uniform([-12, -4], [12, 4], (300, 2))])
    s = np.array(S.map(len(xy))(xy.T)).ravel()
    assert np.all(s >= tin_height_max(grown, xy, margin) + margin - 1e-9)


def _safe_points(terrain, rng, n):
    xy = np.vstack([rng.uniform([-12, -14], [12, 14], (n // 2, 2)), rng.uniform([-12, -5], [12, 5], (n // 2, 2))])
    z = terrain.height(xy) + rng.uniform(-1.0, 8.0, len(xy))
    return np.column_stack([xy, z])


@pytest.mark.parametrize("c", [0.6, 1.5])
def test_safe_zone_keeps_the_clearance(terrain, c):
    grown = terrain.inflated(c)
    u_safe = 0.9 * grown.least_inside_level()
    assert grown.least_inside_level() == pytest.approx(0.5 * grown.beta)
    U = field_function([grown])
    P = _safe_points(terrain, np.random.default_rng(4), 6000)
    u = np.array(U.map(len(P))(P.T)[0]).ravel()
    d = Terrain.distance([terrain], P)
    safe = u <= u_safe
    assert np.all(d[safe] > c)
    face = np.abs(P[:, 1]) < 4                                           # on and over the steep face
    assert safe.sum() > 1000 and (safe & face).sum() > 100
    assert np.all(u[d <= c] >= grown.least_inside_level())               # within c: at least the level


@settings(max_examples=60, deadline=None)
@given(u=st.floats(0, 1), v=st.floats(0, 1), dz=st.floats(-1.0, 10.0), on_face=st.booleans())
def test_safe_zone_keeps_the_clearance_hypothesis(terrain, u, v, dz, on_face):
    c = 1.5
    grown = terrain.inflated(c)
    U = _U_CACHE.setdefault(id(grown.dem), field_function([grown]))
    xy = np.array([-12 + 24 * u, (-4 + 8 * v) if on_face else (-14 + 28 * v)])
    p = np.append(xy, terrain.height(xy[None])[0] + dz)
    if float(U(p)[0]) <= 0.9 * grown.least_inside_level():
        assert Terrain.distance([terrain], p[None])[0] > c


_U_CACHE: dict[int, ca.Function] = {}


def test_gradient_and_hessian_match_finite_differences(terrain):
    grown = terrain.inflated(1.0)
    U = field_function([grown])
    S, _ = grown.spline()
    rng = np.random.default_rng(5)
    xy = rng.uniform([-11, -13], [11, 13], (12, 2))
    outside = np.array([[-20.0, 3.0], [15.0, -30.0]])                       # clamped into the spline's domain
    xy = np.vstack([xy, outside])
    P = np.column_stack([xy, [float(S(q)) + rng.uniform(-0.5, 0.5) for q in xy]])
    h = 1e-5
    for p in P:
        u, g, H = (np.array(v, dtype=float) for v in U(p))
        g, H = g.ravel(), H.reshape(3, 3)
        assert np.all(np.isfinite(g)) and np.all(np.isfinite(H))
        np.testing.assert_allclose(H, H.T, atol=1e-12)
        fd = np.array([(float(U(p + h * e)[0]) - float(U(p - h * e)[0])) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(g, fd, atol=1e-7 + 1e-5 * np.abs(g).max())
        fdH = np.column_stack([(np.array(U(p + h * e)[1]).ravel() - np.array(U(p - h * e)[1]).ravel()) / (2 * h)
                               for e in np.eye(3)])
        np.testing.assert_allclose(H, fdH, atol=1e-6 + 1e-4 * np.abs(H).max())
    assert float(U(P[0])[1][2]) < 0                                           # the field falls upwards


def test_inflated_shares_the_surface_and_caches_the_spline(terrain):
    a, b = terrain.inflated(1.0), terrain.inflated(1.0)
    assert a.dem is terrain.dem and a.surface is terrain.surface and a.margin == 1.0
    assert a.spline()[0] is b.spline()[0]
    assert a.spline()[0] is not terrain.spline()[0]
    assert a.inflated(0.5).margin == 1.5
    lo, hi = a.bounding_box
    lo0, hi0 = terrain.bounding_box
    np.testing.assert_allclose(hi - hi0, 1.0)
    assert lo[2] <= -5 - 1.0 + 1e-9                                           # down to the bounds' floor


def test_to_dict_round_trips(terrain, cliff_dir):
    raw = {"type": "terrain", "file": "dem.tif", "beta": 2.0, "gamma": 3.0, "name": "cliff"}
    t = Terrain.from_dict(raw, context(cliff_dir))
    assert t.to_dict() == raw
    assert Terrain.from_dict(t.to_dict(), context(cliff_dir)) == t
    assert terrain.to_dict() == {"type": "terrain", "file": "dem.tif", "beta": 1.0, "gamma": 4.0}


# -- errors -------------------------------------------------------------------------------------------------------
def _error(folder, raw=None, **kw) -> SceneError:
    raw = {"type": "terrain", "file": "dem.tif"} if raw is None else raw
    with pytest.raises(SceneError) as e:
        Terrain.from_dict(raw, context(folder, **kw))
    return e.value


def test_missing_file(cliff_dir):
    e = _error(cliff_dir, {"type": "terrain", "file": "nowhere.tif"})
    assert e.key == "obstacles[0].file" and "nowhere.tif" in str(e) and "cannot be read" in str(e)
    assert _error(cliff_dir, {"type": "terrain"}).key == "obstacles[0].file"
    assert _error(cliff_dir, {"type": "terrain", "file": 3}).key == "obstacles[0].file"


def test_a_text_file_named_tif(tmp_path):
    (tmp_path / "dem.tif").write_text("not a raster\n")
    e = _error(tmp_path)
    assert e.key == "obstacles[0].file" and "not a raster" in str(e)


def test_a_nodata_hole_inside_the_bounds(tmp_path):
    utm_dem(tmp_path / "dem.tif", nodata=-9999.0, holes=[(23, 15)])
    e = _error(tmp_path)
    assert e.key == "obstacles[0].file"
    msg = str(e)
    assert "dem.tif" in msg and "row 23, col 15" in msg and "ENU x = " in msg and "nodata" in msg


def test_nodata_in_the_rim_outside_the_bounds_drops_triangles(tmp_path, terrain):
    r0, c0, rows, cols = terrain.dem.window                            # the window over the default bounds
    corners = [(r0, c0), (r0 + rows - 1, c0 + cols - 1)]
    utm_dem(tmp_path / "dem.tif", nodata=-9999.0, holes=corners)
    t = load(tmp_path)
    assert t.dem.window == terrain.dem.window
    assert not t.dem.valid[0, 0] and not t.dem.valid[-1, -1] and t.dem.valid.sum() == rows * cols - 2
    assert len(t.surface.faces) == len(terrain.surface.faces) - 2    # a corner vertex is in one triangle
    assert t.describe()["nodata"] == -9999.0
    P = np.array([[0.0, 0.0, 40.0], [-11.0, 13.0, 20.0]])
    np.testing.assert_allclose(Terrain.distance([t], P), Terrain.distance([terrain], P))


def test_bounds_outside_the_dem(cliff_dir):
    e = _error(cliff_dir, bmax=(40.0, 14.0, 30.0))
    assert e.key == "bounds" and "dem.tif" in str(e) and "east" in str(e)
    assert _error(cliff_dir, bmin=(-12.0, -25.0, -5.0)).key == "bounds"


def test_no_origin_and_two_d(cliff_dir):
    e = _error(cliff_dir, origin=None)
    assert e.key == "origin" and "terrain" in str(e)
    e = _error(cliff_dir, dimension=2, bmin=(-12.0, -14.0), bmax=(12.0, 14.0))
    assert e.key == "dimension" and "3-D" in str(e)


def test_bad_field_values_and_keys(cliff_dir):
    assert _error(cliff_dir, {"type": "terrain", "file": "dem.tif", "beta": -1}).key == "obstacles[0].beta"
    assert _error(cliff_dir, {"type": "terrain", "file": "dem.tif", "gamma": "x"}).key == "obstacles[0].gamma"
    assert _error(cliff_dir, {"type": "terrain", "file": "dem.tif", "size": 1}).key == "obstacles[0].size"
    assert _error(cliff_dir, {"type": "terrain", "file": "dem.tif", "name": ""}).key == "obstacles[0].name"


# -- summary and pictures -----------------------------------------------------------------------------------------
def test_describe_utm(terrain, cliff_dir):
    info = terrain.describe()
    json.dumps(info)
    with rasterio.open(cliff_dir / "dem.tif") as src:
        r0, c0, rows, cols = terrain.dem.window
        z = src.read(1)[r0:r0 + rows, c0:c0 + cols]
    assert info["type"] == "terrain" and info["file"] == "dem.tif" and info["crs"] == "EPSG:32633"
    assert info["cells"] == [40, 36] and info["window"] == [rows, cols]
    assert info["resolution"] == [1.0, 1.0] and info["resolution_units"] == "metre"
    assert info["resolution_m"] == pytest.approx([1.0, 1.0], abs=2e-3)
    assert info["height_range_m"] == pytest.approx([float(z.min()), float(z.max())])
    assert info["nodata"] is None


def test_describe_geographic_int16(tmp_path):
    hills_3arcsec_dem(tmp_path / "dem.tif")
    t = load(tmp_path, bmin=(-1300, -800, 250), bmax=(1300, 800, 1000), origin=Origin(32.7, -116.8, 0.0))
    info = t.describe()
    assert info["crs"] == "EPSG:4326" and info["resolution_units"] == "degree"
    assert info["resolution"] == pytest.approx([1 / 1200, 1 / 1200])
    assert info["resolution_m"] == pytest.approx([78.1, 92.4], abs=0.5)
    assert info["nodata"] == -32768.0 and 300 <= info["height_range_m"][0] < info["height_range_m"][1] <= 710


def test_pictures(terrain):
    assert terrain.outlines((0, 1)) == []
    x, y, z = terrain.grid_xy()
    assert z.shape == (y.size, x.size) and x[0] == -12 and x[-1] == 12 and y[-1] == 14 and np.isfinite(z).all()
    for axes in [(0, 2), (1, 2), (2, 0)]:
        (poly,) = terrain.outlines(axes)
        shown = axes[0] if axes[1] == 2 else axes[1]
        zcol = 1 if axes[1] == 2 else 0
        assert poly[0, zcol] == -5 and poly[-1, zcol] == -5                # closed down to the floor
        top = z.max(axis=0 if shown == 0 else 1)                           # the grid's max along the hidden axis
        g = x if shown == 0 else y
        assert np.all(np.interp(g, poly[1:-1, 1 - zcol], poly[1:-1, zcol]) >= top - 0.6)
    faces = terrain.faces()
    assert 100 < len(faces) <= 420 and all(f.shape == (4, 3) for f in faces)


def test_blocks_lie_under_the_surface_and_holding_blocks_hold_it(terrain):
    rng = np.random.default_rng(6)
    xy = rng.uniform([-12, -14], [12, 14], (3000, 2))
    z = terrain.height(xy)
    for blocks, below in ((terrain.holding_blocks(), True), (terrain.blocks(), False)):
        assert 50 < len(blocks) <= 400
        lo = np.array([b[0] for b in blocks])
        hi = np.array([b[1] for b in blocks])
        assert np.all(lo[:, 2] == -5) and np.all(hi[:, 2] > lo[:, 2])
        inside = np.all((xy[:, None] >= lo[None, :, :2]) & (xy[:, None] <= hi[None, :, :2]), axis=2)
        assert np.all(inside.any(axis=1))
        if below:
            assert np.all((z[:, None] <= hi[None, :, 2] + 1e-9) | ~inside)
        else:
            assert np.all((z[:, None] >= hi[None, :, 2] - 1e-9) | ~inside)


# -- DEM writers and shipped scenes -------------------------------------------------------------------------------
def test_sea_cliff_dem(tmp_path):
    with rasterio.open(sea_cliff_dem(tmp_path / "c.tif")) as src:
        z = src.read(1)
        assert (src.height, src.width) == (260, 220) and src.dtypes[0] == "float32"
        assert src.crs.to_epsg() == 32633 and src.res == (1.0, 1.0)
        assert src.profile["compress"].lower() == "deflate"
    assert 1.5 < z.min() < 2.5 and 46 < np.percentile(z, 99) < 51
    col = z[::-1, 40].astype(float)                                    # a column away from the gullies, south up
    steepest = math.degrees(math.atan(np.abs(np.diff(col)).max()))
    assert 65 < steepest < 80


def test_hills_dem(tmp_path):
    with rasterio.open(hills_3arcsec_dem(tmp_path / "h.tif")) as src:
        z = src.read(1, masked=True)
        assert src.crs.to_epsg() == 4326 and src.dtypes[0] == "int16" and src.nodata == -32768
        assert src.res == pytest.approx((1 / 1200, 1 / 1200))
    assert z.mask.any() and 300 <= z.min() and z.max() <= 710


@pytest.mark.parametrize("name", ["sea-cliff", "hills-3arcsec"])
def test_shipped_terrain_scene(name):
    data = yaml.safe_load((SCENES / f"{name}.yaml").read_text())
    (raw,) = data["obstacles"]
    ctx = ParseContext(source=f"{name}.yaml", key="obstacles[0]", dimension=3, beta=data["field"]["beta"],
                       gamma=data["field"]["gamma"], base_dir=SCENES, origin=Origin(**data["origin"]),
                       bounds_min=np.array(data["bounds"]["min"], float),
                       bounds_max=np.array(data["bounds"]["max"], float))
    from apf.obstacles import terrain as module

    module._LOADED.clear()
    t0 = time.perf_counter()
    t = Terrain.from_dict(raw, ctx)
    loaded = time.perf_counter() - t0
    grown = t.inflated(data["clearance"])
    grown.spline()
    built = time.perf_counter() - t0 - loaded
    assert loaded < 2.0 and built < 2.0          # measured ~0.3 s and ~0.05 s for the cliff (loose: shared machines)
    ends = np.array([data["start"], data["goal"]])
    d = Terrain.distance([t], ends)
    assert np.all(d > data["clearance"])
    u = np.array(field_function([grown]).map(2)(ends.T)[0]).ravel()
    assert np.all(u <= 0.9 * grown.least_inside_level())          # both ends in the safe zone
    assert Terrain.segment_distance([t], ends[:1], ends[1:])[0] <= 0    # the straight line goes through the ground


# -- the window's size: the cap and decimate ----------------------------------------------------------------------
def sparse_dem(path, cells: int, cell: float):
    """A tiled, sparse UTM DEM of ``cells`` x ``cells`` cells of ``cell`` metres centred at (LAT, LON): one block
    written, the rest never stored (the issue's case: a file of a few hundred kB over kilometres of tiny cells)."""
    from rasterio.windows import Window

    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True).transform(LON, LAT)
    with rasterio.open(path, "w", driver="GTiff", height=cells, width=cells, count=1, dtype="float32",
                       crs="EPSG:32633", transform=Affine(cell, 0.0, e0 - cells * cell / 2, 0.0, -cell,
                                                          n0 + cells * cell / 2),
                       tiled=True, blockxsize=512, blockysize=512, sparse_ok=True, compress="deflate") as dst:
        dst.write(np.full((512, 512), 100.0, "float32"), 1, window=Window(0, 0, 512, 512))
    return path


@pytest.fixture
def no_reading(monkeypatch):
    """Any read of raster cells fails the test: refusals must come before anything is read."""
    def read(*args, **kwargs):
        raise AssertionError("a raster was read")

    monkeypatch.setattr(rasterio.io.DatasetReader, "read", read)


def _decimated(folder, n, **kw) -> Terrain:
    from apf.obstacles import terrain as module

    module._LOADED.clear()
    return Terrain.from_dict({"type": "terrain", "file": "dem.tif", "decimate": n}, context(folder, **kw))


def test_the_issues_case_is_refused_fast_before_reading(tmp_path, no_reading):
    """A 0.2 MB GeoTIFF of 80,000 x 80,000 cells of 0.1 m, bounds of 5.8 km: refused before a cell is read, in
    bounded memory, saying how many cells, the cap and the decimate that fits."""
    import tracemalloc

    from apf.obstacles.terrain import MAX_CELLS

    sparse_dem(tmp_path / "dem.tif", 80_000, 0.1)
    assert (tmp_path / "dem.tif").stat().st_size < 400_000
    tracemalloc.start()
    e = _error(tmp_path, bmin=(-2900.0, -2900.0, 0.0), bmax=(2900.0, 2900.0, 300.0))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6
    msg = str(e)
    assert e.key == "obstacles[0].file" and "dem.tif" in msg
    rows, cols = _window_in(msg)
    gamma = math.atan(math.tan(math.radians(LON - 15.0)) * math.sin(math.radians(LAT)))   # the grid's turn
    assert rows == cols and abs(rows - 58_000 * (math.cos(gamma) + math.sin(gamma))) < 30
    assert f"{rows * cols:,} cells" in msg
    k = _suggested(msg)
    assert f"cap of {MAX_CELLS:,}" in msg and "gdalwarp -r max" in msg
    wide = {"bmin": (-2900.0, -2900.0, 0.0), "bmax": (2900.0, 2900.0, 300.0)}
    with pytest.raises(SceneError) as e1:                                   # the least that fits
        _decimated(tmp_path, k - 1, **wide)
    assert f"cap of {MAX_CELLS:,}" in str(e1.value) and f"decimate: {k}`" in str(e1.value)
    # the suggested decimate fits the window, but reading 3.6e9 cells is refused too (before reading)
    with pytest.raises(SceneError) as e2:
        _decimated(tmp_path, k, **wide)
    assert e2.value.key == "obstacles[0].decimate" and "cells read" in str(e2.value) and "gdalwarp" in str(e2.value)


def _window_in(msg: str) -> tuple[int, int]:
    """The window's rows and columns that a refusal names."""
    rows, cols = (int(s) for s in msg.split("window of ")[1].split(" =")[0].split(" x "))
    return rows, cols


def _suggested(msg: str) -> int:
    """The decimate that a refusal suggests."""
    return int(msg.split("decimate: ")[1].split("`")[0])


@pytest.mark.parametrize("cap", [100, 400, 1000])
def test_a_window_over_the_cap_is_refused_and_the_suggested_decimate_fits(tmp_path, monkeypatch, cap):
    from apf.obstacles import terrain as module

    monkeypatch.setattr(module, "MAX_CELLS", cap)
    utm_dem(tmp_path / "dem.tif", rows=60, cols=56)
    module._LOADED.clear()
    msg = str(_error(tmp_path))
    rows, cols = _window_in(msg)
    assert rows * cols > cap and f"cap of {cap:,}" in msg
    k = _suggested(msg)
    t = _decimated(tmp_path, k)
    assert t.dem.valid.size <= cap and t.dem.decimate == k
    if k > 2:                                          # the least that fits
        with pytest.raises(SceneError):
            _decimated(tmp_path, k - 1)


def rough_dem(path, rng, rows=48, cols=44, cell=1.0, crs="EPSG:32633"):
    """A rough random terrain: noise, spikes and a few pits."""
    Z = 50.0 + rng.normal(0.0, 2.0, (rows, cols))
    Z[rng.random((rows, cols)) < 0.03] += rng.uniform(5, 30)
    Z[rng.random((rows, cols)) < 0.03] -= rng.uniform(5, 30)
    if crs == "EPSG:32633":
        e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(LON, LAT)
    else:
        e0, n0 = LON, LAT
    write_dem(path, Z.astype("float32"), Affine(cell, 0.0, e0 - cols * cell / 2, 0.0, -cell, n0 + rows * cell / 2),
              crs)
    return Z.astype("float32").astype(float)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 7])
@pytest.mark.parametrize("crs", ["EPSG:32633", "EPSG:4326"])
def test_a_decimated_surface_lies_on_or_above_the_dem(tmp_path, n, crs):
    """Vertices at the blocks' centres carry the largest height of the 3n x 3n cells about them (an own numpy max
    over the raster), placed by an own pyproj + pymap3d chain; the coarse TIN is nowhere below the fine one."""
    rng = np.random.default_rng(100 + n)
    cell = 1.0 if crs == "EPSG:32633" else 2e-5
    Z = rough_dem(tmp_path / "dem.tif", rng, cell=cell, crs=crs)
    kw = {"bmin": (-10.0, -12.0, 0.0), "bmax": (10.0, 12.0, 120.0)}
    fine, coarse = _decimated(tmp_path, 1, **kw), _decimated(tmp_path, n, **kw)
    r0, c0, rows, cols = coarse.dem.window
    assert r0 % n == 0 and c0 % n == 0 and coarse.dem.decimate == n
    with rasterio.open(tmp_path / "dem.tif") as src:
        T = src.transform
    to_geo = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    for i, j in [(0, 0), (rows - 1, cols - 1), (rows // 2, cols // 3), (1, cols - 2)]:
        br, bc = r0 // n + i, c0 // n + j
        want = Z[max(0, (br - 1) * n):(br + 2) * n, max(0, (bc - 1) * n):(bc + 2) * n].max()
        if 0 < i < rows - 1 and 0 < j < cols - 1:
            assert coarse.dem.heights[i, j] == pytest.approx(want)
        px, py = bc * n + n / 2, br * n + n / 2
        lon, lat = to_geo.transform(T.c + T.a * px + T.b * py, T.f + T.d * px + T.e * py)
        expect = pymap3d.geodetic2enu(lat, lon, coarse.dem.heights[i, j], LAT, LON, 0.0)
        np.testing.assert_allclose(coarse.dem.xyz[i, j], expect, atol=1e-6)
    xy = np.vstack([rng.uniform([-10, -12], [10, 12], (3000, 2)),
                    fine.dem.xyz[fine.dem.valid][:, :2]])              # every fine vertex too
    inside = (np.abs(xy[:, 0]) <= 10) & (np.abs(xy[:, 1]) <= 12)
    assert np.all(coarse.height(xy[inside]) >= fine.height(xy[inside]) - 1e-6)
    P = np.column_stack([xy[inside][:500], fine.height(xy[inside][:500]) + rng.uniform(0.1, 20.0, 500)])
    assert np.all(Terrain.distance([coarse], P) <= Terrain.distance([fine], P) + 1e-6)   # clearances conservative
    assert coarse.describe()["decimate"] == n and coarse.to_dict()["decimate"] == n
    assert "decimate" not in fine.to_dict() and "decimate" not in fine.describe()


def test_decimate_keeps_refusing_nodata_and_undeclared_nodata(tmp_path):
    rng = np.random.default_rng(7)
    Z = rough_dem(tmp_path / "dem.tif", rng).astype("float32")
    kw = {"bmin": (-10.0, -12.0, 0.0), "bmax": (10.0, 12.0, 120.0)}
    r0, c0, rows, cols = _decimated(tmp_path, 3, **kw).dem.window
    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32633", always_xy=True).transform(LON, LAT)
    T = Affine(1.0, 0.0, e0 - 22, 0.0, -1.0, n0 + 24)
    r, c = r0 + 3 * (rows // 2) + 1, c0 + 3 * (cols // 2) + 2           # a cell inside a block inside the bounds
    holed = Z.copy()
    holed[r, c] = -9999.0
    write_dem(tmp_path / "dem.tif", holed, T, "EPSG:32633", nodata=-9999.0)
    with pytest.raises(SceneError) as e:
        _decimated(tmp_path, 3, **kw)
    br, bc = r - (r - r0) % 3, c - (c - c0) % 3
    assert f"row {br}, col {bc} (in the block of 3 x 3 cells" in str(e.value) and "nodata" in str(e.value)
    write_dem(tmp_path / "dem.tif", holed, T, "EPSG:32633")                      # undeclared: a spike down
    with pytest.raises(SceneError) as e:
        _decimated(tmp_path, 3, **kw)
    assert f"row {r}, col {c}" in str(e.value) and "undeclared nodata" in str(e.value)
    rim = Z.copy()
    rim[r0, c0] = np.nan                                                  # the rim: that block's vertex is dropped
    write_dem(tmp_path / "dem.tif", rim, T, "EPSG:32633")
    t = _decimated(tmp_path, 3, **kw)
    assert not t.dem.valid[0, 0] and t.dem.valid.sum() == t.dem.valid.size - 1


@pytest.mark.parametrize("value", [0, -1, 2.5, "3", True, None, [2], 1e9, 10 ** 30, float("nan"), 1001, 2.0])
def test_bad_decimate_values(cliff_dir, value):
    e = _error(cliff_dir, {"type": "terrain", "file": "dem.tif", "decimate": value})
    assert e.key == "obstacles[0].decimate" and "integer from 1 to 1000" in str(e)


def test_decimate_too_coarse_for_the_dem_or_the_bounds(cliff_dir):
    e = _error(cliff_dir, {"type": "terrain", "file": "dem.tif", "decimate": 30})       # 40 x 36 cells
    assert e.key == "obstacles[0].decimate" and "2 x 2 blocks of 30 x 30" in str(e)
    e = _error(cliff_dir, {"type": "terrain", "file": "dem.tif", "decimate": 10})       # centres 10 m apart
    assert e.key == "bounds" and "blocks of 10 x 10 cells" in str(e)


def test_decimate_is_cached_apart(cliff_dir):
    from apf.obstacles import terrain as module

    module._LOADED.clear()
    a = Terrain.from_dict({"type": "terrain", "file": "dem.tif"}, context(cliff_dir))
    b = Terrain.from_dict({"type": "terrain", "file": "dem.tif", "decimate": 2}, context(cliff_dir))
    c = Terrain.from_dict({"type": "terrain", "file": "dem.tif", "decimate": 2}, context(cliff_dir))
    assert c.dem is b.dem and a.dem is not b.dem and len(module._LOADED) == 2
    assert Terrain.from_dict(c.to_dict(), context(cliff_dir)) == c


def test_check_refuses_an_oversized_window_and_accepts_decimate(tmp_path, capsys, monkeypatch):
    """`optplan check`: exit 2 naming the file, the cells, the cap and the key to add; with it, ok."""
    from apf.obstacles import terrain as module
    from optplan.cli import main

    monkeypatch.setattr(module, "MAX_CELLS", 300)
    module._LOADED.clear()
    utm_dem(tmp_path / "dem.tif")
    scene = tmp_path / "scene.yaml"
    data = {"name": "big", "dimension": 3, "origin": {"lat": LAT, "lon": LON, "alt": 0.0},
            "bounds": {"min": [-12, -14, -5], "max": [12, 14, 30]}, "start": [-8, -12, 25], "goal": [8, 12, 25],
            "clearance": 1.0, "obstacles": [{"type": "terrain", "file": "dem.tif"}]}
    scene.write_text(yaml.safe_dump(data))
    assert main(["check", str(scene)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and str(scene) in err and "obstacles[0].file" in err and "dem.tif" in err
    k = _suggested(err)
    assert "cap of 300" in err and 2 <= k <= 3
    data["obstacles"][0]["decimate"] = k
    scene.write_text(yaml.safe_dump(data))
    assert main(["check", str(scene), "--json"]) == 0
    (terrain,) = json.loads(capsys.readouterr().out)["obstacle_details"]
    assert terrain["decimate"] == k and terrain["window"][0] * terrain["window"][1] <= 300


def test_the_issues_case_through_the_command_line(tmp_path, capsys, no_reading):
    from apf.obstacles.terrain import MAX_CELLS
    from optplan.cli import main

    sparse_dem(tmp_path / "dem.tif", 80_000, 0.1)
    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({
        "name": "wide", "dimension": 3, "origin": {"lat": LAT, "lon": LON, "alt": 0.0},
        "bounds": {"min": [-2900, -2900, 0], "max": [2900, 2900, 300]}, "start": [-2000, -2000, 200],
        "goal": [2000, 2000, 200], "clearance": 2.0, "obstacles": [{"type": "terrain", "file": "dem.tif"}]}))
    for command in (["check", str(scene)], ["plan", str(scene), "--out", str(tmp_path / "out")]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and f"cap of {MAX_CELLS:,}" in err and "decimate: " in err
        rows, _ = _window_in(err)
        assert (rows / _suggested(err) + 5) ** 2 <= MAX_CELLS
    assert not (tmp_path / "out" / "setpoints.csv").exists()


@pytest.mark.parametrize("chunk", [1, 7, 50, 333])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_reading_in_pieces_gives_the_same_surface(tmp_path, monkeypatch, chunk, n):
    """The window read in pieces of at most CHUNK_CELLS cells (or one block) gives the same vertices as one read."""
    from apf.obstacles import terrain as module

    rough_dem(tmp_path / "dem.tif", np.random.default_rng(chunk + n))
    kw = {"bmin": (-10.0, -12.0, 0.0), "bmax": (10.0, 12.0, 120.0)}
    whole = _decimated(tmp_path, n, **kw)
    reads = []
    real_read = rasterio.io.DatasetReader.read

    def counted(self, *args, **kwargs):
        out = real_read(self, *args, **kwargs)
        reads.append(out.size)
        return out

    monkeypatch.setattr(rasterio.io.DatasetReader, "read", counted)
    monkeypatch.setattr(module, "CHUNK_CELLS", chunk)
    pieces = _decimated(tmp_path, n, **kw)
    np.testing.assert_array_equal(pieces.dem.heights, whole.dem.heights)
    np.testing.assert_array_equal(pieces.dem.xyz, whole.dem.xyz)
    assert max(reads) <= max(chunk, n * n) and sum(reads) == whole.dem.valid.size * n * n


def test_the_read_cap(tmp_path, monkeypatch):
    from apf.obstacles import terrain as module

    rough_dem(tmp_path / "dem.tif", np.random.default_rng(5))
    kw = {"bmin": (-10.0, -12.0, 0.0), "bmax": (10.0, 12.0, 120.0)}
    cells = _decimated(tmp_path, 3, **kw).dem.valid.size * 9
    monkeypatch.setattr(module, "MAX_READ_CELLS", cells)
    assert _decimated(tmp_path, 3, **kw).dem.decimate == 3
    monkeypatch.setattr(module, "MAX_READ_CELLS", cells - 1)
    with pytest.raises(SceneError) as e:
        _decimated(tmp_path, 3, **kw)
    assert e.value.key == "obstacles[0].decimate" and f"{cells:,} cells read" in str(e.value)
