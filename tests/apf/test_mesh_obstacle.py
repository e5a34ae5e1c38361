"""The mesh obstacle (apf/obstacles/mesh.py): files, errors, exact geometry, and the field's safe-zone bound."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from apf.errors import SceneError
from apf.obstacles import mesh as mesh_module
from apf.obstacles.base import ParseContext
from apf.obstacles.mesh import Mesh


def ctx(tmp_path, dimension=3, beta=1.0, gamma=6.0):
    return ParseContext(str(tmp_path / "scene.yaml"), "obstacles[0]", dimension, beta, gamma, base_dir=tmp_path)


def write(tmp_path, m: trimesh.Trimesh, name: str) -> str:
    m.export(str(tmp_path / name))
    return name


@pytest.fixture(scope="module")
def cube_mesh(tmp_path_factory):
    """A 1 x 2 x 1.5 box at (0.5, -0.25, 1.0), from a PLY file."""
    tmp = tmp_path_factory.mktemp("cube")
    box = trimesh.creation.box(extents=[1.0, 2.0, 1.5])
    box.apply_translation([0.5, -0.25, 1.0])          # float32-exact (PLY keeps float32)
    name = write(tmp, box, "cube.ply")
    return Mesh.from_dict({"type": "mesh", "file": name}, ctx(tmp))


def box_signed(p, lo, hi):
    c, half = (lo + hi) / 2, (hi - lo) / 2
    q = np.abs(p - c) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


CUBE_LO, CUBE_HI = np.array([0.0, -1.25, 0.25]), np.array([1.0, 0.75, 1.75])


def field_term(obstacle):
    p = ca.SX.sym("p", 3)
    u = type(obstacle).field_terms((obstacle,), p)
    g = ca.gradient(u, p)
    return ca.Function("U", [p], [u, g, ca.jacobian(g, p)])


def values(fn, P):
    out = fn.map(len(P))(P.T)
    return np.asarray(out[0]).ravel(), np.asarray(out[1]).T


# -- files ----------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", ["ply", "obj", "stl"])
def test_closed_mesh_loads_from_each_format(tmp_path, suffix):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    name = write(tmp_path, sphere, f"rock.{suffix}")
    m = Mesh.from_dict({"type": "mesh", "file": name, "beta": 2.0, "name": "rock"}, ctx(tmp_path))
    assert m.watertight and m.solid and m.surface.kind == "closed" and m.dimension == 3
    assert len(m.surface.faces) == len(sphere.faces)
    info = m.describe()
    assert info["type"] == "mesh" and info["file"] == name and info["faces"] == 320 and info["watertight"] is True
    assert info["solid"] is True and info["holes_closed"] == 0
    assert info["vertices"] == 162 and np.allclose(info["extent_m"], sphere.extents, atol=1e-6)
    entry = m.to_dict()
    assert entry == {"type": "mesh", "file": name, "beta": 2.0, "gamma": 6.0, "name": "rock"}
    assert Mesh.from_dict(entry, ctx(tmp_path)) == m
    lo, hi = m.bounding_box
    assert np.allclose(lo, sphere.bounds[0]) and np.allclose(hi, sphere.bounds[1])
    inside = m.distance((m,), np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]]))
    assert inside[0] < -0.9 and inside[1] == pytest.approx(2.0, abs=1e-9)


def test_open_mesh_is_a_surface(tmp_path):
    grid = trimesh.creation.box(extents=[2, 2, 2])
    half = trimesh.Trimesh(grid.vertices, grid.faces[:6])             # three sides missing: holes of 67 %
    m = Mesh.from_dict({"type": "mesh", "file": write(tmp_path, half, "open.ply")}, ctx(tmp_path))
    assert not m.watertight and m.surface.kind == "open" and not m.solid
    assert m.distance((m,), np.zeros((1, 3)))[0] == pytest.approx(1.0)    # unsigned: no inside
    cup = trimesh.Trimesh(grid.vertices, grid.faces[:10])              # one side missing: closed up, a solid
    m = Mesh.from_dict({"type": "mesh", "file": write(tmp_path, cup, "cup.ply")}, ctx(tmp_path))
    assert not m.watertight and m.solid and m.describe()["holes_closed"] == pytest.approx(0.2)
    assert m.distance((m,), np.zeros((1, 3)))[0] == pytest.approx(-1.0)


def test_relative_to_the_scene_folder_and_absolute(tmp_path):
    (tmp_path / "meshes").mkdir()
    name = write(tmp_path / "meshes", trimesh.creation.box(), "b.stl")
    assert Mesh.from_dict({"type": "mesh", "file": f"meshes/{name}"}, ctx(tmp_path)).watertight
    absolute = str(tmp_path / "meshes" / name)
    other = ParseContext("<mapping>", "obstacles[0]", 3, 1.0, 6.0, base_dir=None)
    assert Mesh.from_dict({"type": "mesh", "file": absolute}, other).to_dict()["file"] == absolute


# -- errors ---------------------------------------------------------------------------------------------------------
def expect_error(raw, c, match):
    with pytest.raises(SceneError, match=match) as e:
        Mesh.from_dict(raw, c)
    assert e.value.key == f"{c.key}.file" and e.value.source == c.source
    return e.value


def test_errors_name_the_key(tmp_path, monkeypatch):
    c = ctx(tmp_path)
    expect_error({"type": "mesh", "file": "nowhere.ply"}, c, "no such file")
    expect_error({"type": "mesh"}, c, "is required")
    expect_error({"type": "mesh", "file": 3}, c, "expected a file name")
    (tmp_path / "junk.ply").write_bytes(b"this is not a mesh at all\n\x00\x01")
    expect_error({"type": "mesh", "file": "junk.ply"}, c, "mesh")
    (tmp_path / "points.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    expect_error({"type": "mesh", "file": "points.obj"}, c, "no triangles")
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n")
    expect_error({"type": "mesh", "file": "nan.obj"}, c, "finite")
    name = write(tmp_path, trimesh.creation.icosphere(subdivisions=1), "ico.ply")
    expect_error({"type": "mesh", "file": name}, ctx(tmp_path, dimension=2), "3-D scene")
    monkeypatch.setattr(mesh_module, "MAX_FACES", 50)
    err = expect_error({"type": "mesh", "file": name}, c, "at most 50")
    assert err.value == name
    with pytest.raises(SceneError) as e:
        Mesh.from_dict({"type": "mesh", "file": "x.ply", "beta": -1}, c)
    assert e.value.key == "obstacles[0].beta"


# -- exact geometry -------------------------------------------------------------------------------------------------
@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_box_mesh_signed_distance_is_exact(cube_mesh, seed):
    rng = np.random.default_rng(seed)
    p = rng.uniform(CUBE_LO - 1.5, CUBE_HI + 1.5, (300, 3))
    ref = box_signed(p, CUBE_LO, CUBE_HI)
    clear = np.abs(ref) > 1e-6
    assert np.allclose(Mesh.distance((cube_mesh,), p)[clear], ref[clear], atol=1e-9)
    grown = cube_mesh.inflated(0.25)
    assert np.allclose(Mesh.distance((grown,), p)[clear], ref[clear] - 0.25, atol=1e-9)


def test_sphere_mesh_distance_against_dense_samples(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    m = Mesh.from_dict({"type": "mesh", "file": write(tmp_path, sphere, "s.ply")}, ctx(tmp_path))
    sphere = trimesh.Trimesh(m.surface.vertices, m.surface.faces)       # as read (PLY keeps float32)
    rng = np.random.default_rng(0)
    samples, _ = trimesh.sample.sample_surface_even(sphere, 20000, seed=1)
    samples = np.vstack([samples, sphere.vertices])
    p = rng.uniform(-2.0, 2.0, (500, 3))
    d = np.abs(Mesh.distance((m,), p))
    from scipy.spatial import cKDTree

    near = cKDTree(samples).query(p)[0]
    assert np.all(d <= near + 1e-9) and np.all(near - d <= 0.05)
    assert np.array_equal(Mesh.distance((m,), p) < 0, sphere.contains(p))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_segment_distance_on_the_box(cube_mesh, seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(CUBE_LO - 1.5, CUBE_HI + 1.5, (60, 3))
    b = a + rng.normal(size=a.shape)
    seg = Mesh.segment_distance((cube_mesh,), a, b)
    t = np.linspace(0.0, 1.0, 401)
    along = box_signed((a[:, None] + t[None, :, None] * (b - a)[:, None]).reshape(-1, 3), CUBE_LO, CUBE_HI)
    least = along.reshape(60, -1).min(axis=1)
    step = np.linalg.norm(b - a, axis=1) / 400
    assert np.all(seg <= np.maximum(least, 0.0) + 1e-9)
    outside = least > 1e-6
    assert np.all(least[outside] - seg[outside] <= step[outside] / 2 + 1e-9)
    assert np.all(seg[least < -1e-6] <= 0)


# -- field ----------------------------------------------------------------------------------------------------------
@settings(max_examples=6, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.6))
def test_field_below_u_safe_keeps_the_margin(cube_mesh, seed, margin):
    rng = np.random.default_rng(seed)
    grown = cube_mesh.inflated(margin)
    u_safe = 0.9 * grown.least_inside_level()
    p = rng.uniform(CUBE_LO - margin - 1.5, CUBE_HI + margin + 1.5, (3000, 3))
    U, _ = values(field_term(grown), p)
    s = box_signed(p, CUBE_LO, CUBE_HI)
    safe = U <= u_safe
    assert safe.sum() > 100                      # not vacuous
    assert np.all(s[safe] > margin)
    assert np.all(U[s <= margin] >= grown.least_inside_level() - 1e-12)


def test_spline_is_a_lower_bound_of_the_distance(cube_mesh):
    rng = np.random.default_rng(4)
    for margin in (0.0, 0.3):
        grown = cube_mesh.inflated(margin)
        spline = grown.data.spline(grown.margin, grown.gamma)
        p = rng.uniform(CUBE_LO - 2, CUBE_HI + 2, (4000, 3))
        S = np.asarray(grown.spline().map(len(p))(p.T)).ravel()
        s = box_signed(p, CUBE_LO, CUBE_HI)
        assert np.all(S <= s + 1e-12)
        band = np.abs(s) < margin + 0.5
        assert np.all(s[band] - S[band] <= 2.25 * spline.h + 1e-9)     # close to it near the surface
        assert spline.n.prod() <= mesh_module.MAX_NODES


def test_field_far_away_decays(cube_mesh):
    fn = field_term(cube_mesh)
    U, g = values(fn, np.array([[0.5, -0.25, 9.0], [30.0, 0.0, 1.0], [0.5, -0.25, 1.0]]))
    assert U[0] < 1e-6 and U[1] <= 5e-18 * cube_mesh.beta and U[2] > 0.9 * cube_mesh.beta
    assert np.all(np.isfinite(g))


def test_gradient_and_hessian_match_finite_differences(cube_mesh):
    fn = field_term(cube_mesh.inflated(0.2))
    rng = np.random.default_rng(5)
    eps = 1e-5
    for p in rng.uniform(CUBE_LO - 0.6, CUBE_HI + 0.6, (25, 3)):
        u, g, H = (np.asarray(x) for x in fn(p))
        assert np.all(np.isfinite(g)) and np.all(np.isfinite(H))
        fd_g = np.array([(float(fn(p + eps * e)[0]) - float(fn(p - eps * e)[0])) / (2 * eps) for e in np.eye(3)])
        fd_H = np.array([(np.asarray(fn(p + eps * e)[1]) - np.asarray(fn(p - eps * e)[1])).ravel() / (2 * eps)
                         for e in np.eye(3)])
        scale = 1.0 + np.abs(g).max()
        assert np.allclose(g.ravel(), fd_g, atol=1e-6 * scale)
        assert np.allclose(H, fd_H, atol=1e-4 * (1.0 + np.abs(H).max()))
        assert np.allclose(H, H.T, atol=1e-9 * (1.0 + np.abs(H).max()))


def test_inflated_copies_share_the_surface_and_cache_the_spline(cube_mesh):
    a, b = cube_mesh.inflated(0.3), cube_mesh.inflated(0.3)
    assert a.surface is cube_mesh.surface and a == b and a != cube_mesh
    assert a.spline() is b.spline()
    assert a.spline() is not cube_mesh.spline()
    assert a.least_inside_level() == pytest.approx(0.5 * a.beta)
    lo, hi = a.bounding_box
    assert np.allclose(lo, CUBE_LO - 0.3) and np.allclose(hi, CUBE_HI + 0.3)


def test_large_mesh_field_builds_quickly():
    import time

    sphere = trimesh.creation.icosphere(subdivisions=5, radius=3.0)       # 20,480 faces
    m = Mesh.from_arrays(sphere.vertices, sphere.faces)
    t0 = time.perf_counter()
    spline = m.data.spline(0.0, m.gamma)
    assert time.perf_counter() - t0 < 5.0         # about 0.3 s on an idle machine; loose for shared runners
    rng = np.random.default_rng(2)
    p = rng.uniform(-4.5, 4.5, (2000, 3))
    S = np.asarray(m.spline().map(len(p))(p.T)).ravel()
    s = m.distance((m,), p)
    assert np.all(S <= s + 1e-12) and spline.h < 0.35


# -- pictures -------------------------------------------------------------------------------------------------------
def test_outline_faces_blocks(cube_mesh):
    (poly,) = cube_mesh.outlines((0, 1))
    assert np.allclose(poly.min(axis=0), CUBE_LO[:2]) and np.allclose(poly.max(axis=0), CUBE_HI[:2])
    (grown,) = cube_mesh.inflated(0.5).outlines((0, 2))
    assert np.all(grown.min(axis=0) <= CUBE_LO[[0, 2]] - 0.5 + 1e-9)
    faces = cube_mesh.faces()
    assert len(faces) == 12 and all(f.shape == (3, 3) for f in faces)
    big = trimesh.creation.icosphere(subdivisions=4)
    many = Mesh.from_arrays(big.vertices, big.faces).faces()
    assert 0 < len(many) <= mesh_module.MAX_DRAWN
    blocks = cube_mesh.blocks()
    assert blocks
    for lo, hi in blocks:                          # inside the solid: every corner is
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        assert np.all(box_signed(corners, CUBE_LO, CUBE_HI) <= 1e-9)
    volume = sum(float(np.prod(hi - lo)) for lo, hi in blocks)
    assert volume > 0.3 * float(np.prod(CUBE_HI - CUBE_LO))
    grid = trimesh.creation.box(extents=[2, 2, 2])
    assert Mesh.from_arrays(grid.vertices, grid.faces[:6]).blocks() == []      # a surface holds no box


def test_pickles_with_its_field(cube_mesh):
    import pickle

    grown = cube_mesh.inflated(0.2)
    p = np.random.default_rng(3).uniform(CUBE_LO - 1, CUBE_HI + 1, (20, 3))
    before = values(field_term(grown), p)[0]
    copy = pickle.loads(pickle.dumps(grown))
    assert copy == grown and np.array_equal(Mesh.distance((copy,), p), Mesh.distance((grown,), p))
    assert np.allclose(values(field_term(copy), p)[0], before, rtol=0, atol=1e-15)
