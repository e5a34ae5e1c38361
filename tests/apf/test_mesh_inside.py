"""The inside of a mesh (issue 28, item 2): several shells, nested shells, duplicated and flipped faces, small holes.

Judged against references written here, independently of apf's geometry: the generalised winding number summed
triangle by triangle (van Oosterom-Strackee), and for unions of convex solids the half-spaces of each piece
(``scipy.spatial.ConvexHull``). Through the command line, a start inside such a solid is refused (exit 2).
"""

from __future__ import annotations

import os

import casadi as ca
import numpy as np
import pytest
import trimesh
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from apf.errors import SceneError
from apf.judge import judge_path
from apf.obstacles.base import ParseContext
from apf.obstacles.mesh import Mesh
from apf.obstacles.triangles import TriangleSurface
from apf.scene import load_scene
from optplan.cli import main

SEEDS = st.integers(0, 2**32 - 1)


# -- references -----------------------------------------------------------------------------------------------------
def reference_winding(V, F, P):
    """Generalised winding number of the triangles at the points: the sum of their signed solid angles over 4 pi,
    each from tan(omega / 2) = a . (b x c) / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|), one triangle at a time."""
    w = np.zeros(len(P))
    for f in F:
        a, b, c = V[f[0]] - P, V[f[1]] - P, V[f[2]] - P
        la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
        num = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb \
            + np.einsum("ij,ij->i", b, c) * la
        w += 2.0 * np.arctan2(num, den)
    return w / (4.0 * np.pi)


def rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def convex_piece(rng, kind, centre, size):
    """A convex solid: its vertices, outward faces and half-spaces ``A x + b <= 0`` (from its convex hull)."""
    if kind == "box":
        pts = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * rng.uniform(0.3, 1.0, 3)
    elif kind == "tetrahedron":
        pts = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) * rng.uniform(0.5, 1.0, 3)
    elif kind == "octahedron":
        pts = np.vstack([np.eye(3), -np.eye(3)]) * rng.uniform(0.5, 1.0, 3)
    else:
        pts = rng.normal(size=(int(rng.integers(8, 40)), 3))
        pts /= np.abs(pts).max()
    pts = pts * size @ rotation(rng).T + centre
    hull = ConvexHull(pts)
    V = hull.points[hull.vertices]
    index = {int(v): k for k, v in enumerate(hull.vertices)}
    F = []
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        f = [index[int(v)] for v in simplex]
        n = np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])
        F.append(f if n @ eq[:3] > 0 else f[::-1])             # outward
    return V, np.array(F), hull.equations


def random_union(rng):
    """1 to 4 convex pieces in one mesh, overlapping, nested or apart, any winding, with defects: duplicated faces,
    a face flipped, one triangle removed or a duplicate of a face reversed (which cancels it; in a piece of eight
    faces or more)."""
    Vs, Fs, eqs, count = [], [], [], 0
    for _ in range(int(rng.integers(1, 5))):
        kind = ["box", "tetrahedron", "octahedron", "hull"][int(rng.integers(4))]
        if eqs and rng.random() < 0.3:                           # nested in the previous piece
            V0 = Vs[-1]
            centre, size = V0.mean(axis=0), 0.25 * float(np.ptp(V0, axis=0).min())
        else:
            centre, size = rng.uniform(-1.0, 1.0, 3), rng.uniform(0.5, 1.5)
        V, F, eq = convex_piece(rng, kind, centre, size)
        if rng.random() < 0.3:
            F = F[:, ::-1]                                       # inverted: w = -1 inside
        defect = rng.integers(5)
        if defect == 1:
            F = np.vstack([F, F[rng.choice(len(F), int(rng.integers(1, 3)))]])
        elif defect == 2 and len(F) >= 8:
            F = np.delete(F, int(rng.integers(len(F))), axis=0)
        elif defect == 3:
            k = int(rng.integers(len(F)))
            F = F.copy()
            F[k] = F[k, ::-1]
        elif defect == 4 and len(F) >= 8:
            F = np.vstack([F, F[rng.choice(len(F), 1)], F[rng.choice(len(F), 1)][:, ::-1]])
        Vs.append(V)
        Fs.append(F + count)
        eqs.append(eq)
        count += len(V)
    return np.vstack(Vs), np.vstack(Fs), eqs


def inside_any(eqs, P):
    return np.any([np.all(P @ eq[:, :3].T + eq[:, 3] < 0, axis=1) for eq in eqs], axis=0)


def box_mesh(lo, hi):
    b = trimesh.creation.box(extents=np.subtract(hi, lo))
    b.apply_translation(np.add(lo, hi) / 2)
    return np.asarray(b.vertices), np.asarray(b.faces)


def join(*parts):
    Vs, Fs, n = [], [], 0
    for V, F in parts:
        Vs.append(V)
        Fs.append(F + n)
        n += len(V)
    return np.vstack(Vs), np.vstack(Fs)


def issue_meshes():
    """The meshes of issue 28 item 2 and their kin, each a solid holding the box [25, 35] x [18, 27] x [8, 16]."""
    big = box_mesh([5, 5, 0], [55, 45, 25])
    V, F = big
    sheet_V = np.array([[0, 0, -0.5], [60, 0, -0.5], [60, 50, -0.5], [0, 50, -0.5]], dtype=float)
    return {
        "two overlapping boxes": join(box_mesh([5, 5, 0], [45, 35, 25]), box_mesh([20, 12, 2], [55, 45, 25])),
        "a box nested in another": join(big, box_mesh([15, 15, 5], [45, 35, 20])),
        "a box nested in another, inverted": join(big, (box_mesh([15, 15, 5], [45, 35, 20])[0],
                                                        box_mesh([15, 15, 5], [45, 35, 20])[1][:, ::-1])),
        "two overlapping boxes, one inverted": join(box_mesh([5, 5, 0], [45, 35, 25]),
                                                    (box_mesh([20, 12, 2], [55, 45, 25])[0],
                                                     box_mesh([20, 12, 2], [55, 45, 25])[1][:, ::-1])),
        "three nested boxes": join(big, box_mesh([15, 15, 5], [45, 35, 20]), box_mesh([20, 17, 6], [40, 30, 18])),
        "a face duplicated": (V, np.vstack([F, F[:2]])),
        "a triangle duplicated twice": (V, np.vstack([F, F[:1], F[:1]])),
        "one triangle missing": (V, F[1:]),
        "two triangles of two faces missing": (V, np.delete(F, [0, 4], axis=0)),
        "a face flipped": (V, np.vstack([F[:2, ::-1], F[2:]])),
        "inverted winding": (V, F[:, ::-1]),
        "a double-sided face": (V, np.vstack([F, F[:1, ::-1], F[:1]])),
        "a box beside a ground sheet": join(big, (sheet_V, np.array([[0, 1, 2], [0, 2, 3]]))),
    }


INSIDE_START, INSIDE_GOAL = [30.0, 22.0, 12.0], [32.0, 26.0, 12.0]


def ctx(tmp_path):
    return ParseContext(str(tmp_path / "scene.yaml"), "obstacles[0]", 3, 1.0, 6.0, base_dir=tmp_path)


def write_scene(tmp_path, V, F, start=INSIDE_START, goal=INSIDE_GOAL, name="rock.ply", extra=None):
    trimesh.Trimesh(V, F, process=False).export(str(tmp_path / name))
    data = {"name": "rock", "bounds": {"min": [0, 0, 0], "max": [60, 50, 30]}, "start": start, "goal": goal,
            "clearance": 1.0, "obstacles": [{"type": "mesh", "file": name, **(extra or {})}]}
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


# -- the cases of the issue, through the command line ---------------------------------------------------------------
@pytest.mark.parametrize("case", list(issue_meshes()))
def test_a_start_inside_the_solid_is_refused(tmp_path, capsys, case):
    V, F = issue_meshes()[case]
    scene = write_scene(tmp_path, V, F)
    assert main(["check", str(scene)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "start" in err and "inside obstacles[0] (mesh)" in err, err
    depth = float(err.split("(mesh), ")[1].split(" m from")[0])
    assert depth >= 5.0 - 1e-6                       # 5 m or more from every face (inner ones included)
    out = tmp_path / "out"
    assert main(["plan", str(scene), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "inside obstacles[0] (mesh)" in err and "Traceback" not in err
    assert not (out / "setpoints.csv").exists() and not (out / "trajectory.json").exists()


@pytest.mark.parametrize("case", list(issue_meshes()))
def test_distance_judge_and_field_agree_inside(tmp_path, case):
    V, F = issue_meshes()[case]
    m = Mesh.from_arrays(V, F)
    assert m.surface.kind == "closed"
    rng = np.random.default_rng(7)
    P = rng.uniform([25, 18, 8], [35, 27, 16], (200, 3))
    s = Mesh.distance((m,), P)
    assert np.all(s < -0.9), s.max()                  # 1 m or more from every face, inner ones included
    assert m.surface.negative_side(P).all()
    ref = reference_winding(m.surface.vertices, m.surface.faces, P)
    assert np.all(np.abs(ref) >= 0.5)                 # the generalised winding number says inside as well
    scene = load_scene(write_scene(tmp_path, V, F, start=[2, 2, 28], goal=[58, 48, 28]))
    verdict = judge_path(scene, np.array([[2, 2, 28], [30, 22, 12], [58, 48, 28]], dtype=float))
    assert not verdict.ok and verdict.min_clearance_m < 0
    p = ca.SX.sym("p", 3)
    U = ca.Function("U", [p], [Mesh.field_terms((m.inflated(1.0),), p)])
    u = np.asarray(U.map(20)(P[:20].T)).ravel()
    assert np.all(u >= m.least_inside_level() - 1e-12)     # the field's inside agrees


def test_a_plan_goes_round_a_box_with_holes_on_its_way(tmp_path, capsys):
    """A 10 m box with one triangle missing on each end, both on the straight line from start to goal: `optplan
    plan` goes round it, every setpoint outside the box by the clearance (the box's own distance, in closed form).
    Read as an open surface the straight line through the holes kept 2.8 m from every face."""
    lo, hi = np.array([10.0, 5.0, 0.0]), np.array([20.0, 15.0, 10.0])
    V = lo + (hi - lo) * np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    holed = np.delete(F, [1, 2], axis=0)              # the x = 10 and x = 20 triangles below their diagonal
    scene = write_scene(tmp_path, V, holed, start=[2.0, 12.0, 3.0], goal=[28.0, 12.0, 3.0])
    data = yaml.safe_load(scene.read_text())
    data["bounds"] = {"min": [0, 0, 0], "max": [30, 20, 14]}
    scene.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(["plan", str(scene), "--out", str(out), "--no-plot"]) == 0
    capsys.readouterr()
    P = np.loadtxt(out / "setpoints.csv", delimiter=",", skiprows=1)[:, 1:4]
    gap = np.maximum(np.maximum(lo - P, P - hi), 0.0)
    outside = np.linalg.norm(gap, axis=1)
    assert outside.min() >= 1.0 - 1e-6


# -- property tests: random unions of convex solids -----------------------------------------------------------------
@settings(max_examples=20, deadline=None)
@given(SEEDS)
def test_unions_of_convex_solids_against_their_half_spaces(seed):
    rng = np.random.default_rng(seed)
    V, F, eqs = random_union(rng)
    S = TriangleSurface(V, F, kind="closed")
    lo, hi = V.min(axis=0), V.max(axis=0)
    P = np.vstack([rng.uniform(lo - 0.3, hi + 0.3, (300, 3)), rng.uniform(lo, hi, (200, 3))])
    d = S.distance(P)
    clear = d > 1e-6
    truth = inside_any(eqs, P)
    assert np.array_equal(S.negative_side(P)[clear], truth[clear])
    s = S.signed_distance(P)
    assert np.all((s < 0)[clear] == truth[clear])


@settings(max_examples=15, deadline=None)
@given(SEEDS)
def test_meshes_of_unions_are_solids_whatever_the_defects(seed):
    """By the rule (a hole of one large triangle in a small piece may be refused: then told solid: true)."""
    rng = np.random.default_rng(seed)
    V, F, eqs = random_union(rng)
    try:
        m = Mesh.from_arrays(V, F)
    except SceneError as e:
        assert "of its area" in str(e) and "solid: true" in str(e)
        m = Mesh.from_arrays(V, F, solid=True)
    assert m.surface.kind == "closed"
    lo, hi = V.min(axis=0), V.max(axis=0)
    P = rng.uniform(lo - 0.3, hi + 0.3, (300, 3))
    s = Mesh.distance((m,), P)
    clear = np.abs(s) > 1e-6
    assert np.array_equal((s < 0)[clear], inside_any(eqs, P)[clear])


@settings(max_examples=25, deadline=None)
@given(SEEDS)
def test_winding_number_equals_the_sum_of_solid_angles(seed):
    """Of any triangles (closed unions, holes, duplicates, a random soup), as the surface holds them: turned to
    agree with their neighbours and to point out of each piece."""
    rng = np.random.default_rng(seed)
    if rng.random() < 0.7:
        V, F, _ = random_union(rng)
    else:
        V = rng.uniform(-1, 1, (int(rng.integers(3, 15)), 3))
        F = np.array([rng.choice(len(V), 3, replace=False) for _ in range(int(rng.integers(1, 12)))])
    S = TriangleSurface(V, F, kind="closed")
    P = rng.uniform(V.min(axis=0) - 0.5, V.max(axis=0) + 0.5, (200, 3))
    P = P[S.distance(P) > 1e-4]
    assert np.allclose(S.winding_number(P), reference_winding(V, S.faces, P), atol=1e-9)


def test_segments_through_holes_are_not_clear():
    """A box with one triangle missing on each of two opposite faces: a vertical segment in through one hole and
    out through the other meets no triangle, yet crosses the solid."""
    V = 10.0 * np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    i, j = 10, 9                                      # the top's [1, 5, 7] above the bottom's [0, 6, 4]
    holed = np.delete(F, [i, j], axis=0)
    m = Mesh.from_arrays(V, holed)
    assert m.surface.kind == "closed"
    a = np.random.default_rng(3).dirichlet(np.ones(3), 50) @ V[F[i]] + [0, 0, 5]
    b = a - [0, 0, 20]
    assert np.all(TriangleSurface(V, holed).segment_distance(a, b) > 1e-6)     # no face is met
    assert np.all(Mesh.segment_distance((m,), a, b) <= 0)           # but the solid is
    assert Mesh.distance((m,), np.array([[5.0, 5.0, 5.0]]))[0] == pytest.approx(-5.0)


@settings(max_examples=20, deadline=None)
@given(SEEDS)
def test_any_soup_is_a_solid_a_surface_or_refused(seed):
    """Random triangles, some repeated, reversed or degenerate: a mesh or a SceneError naming the holes, never
    another exception. The signed distance is 1-Lipschitz (its sign changes only on the surface, faces and fans),
    and a segment the judge finds clear has every point of it clear."""
    rng = np.random.default_rng(seed)
    V = rng.uniform(-1, 1, (int(rng.integers(3, 25)), 3))
    F = rng.integers(0, len(V), (int(rng.integers(1, 40)), 3))
    F = np.vstack([F, F[: int(rng.integers(0, 3))], F[: int(rng.integers(0, 3))][:, ::-1]])
    try:
        m = Mesh.from_arrays(V, F, solid=[None, True][int(rng.integers(2))])
    except SceneError as e:
        assert "of its area" in str(e)
        return
    P, Q = rng.uniform(-1.5, 1.5, (2, 100, 3))
    sp, sq = Mesh.distance((m,), P), Mesh.distance((m,), Q)
    assert np.all(np.abs(sp - sq) <= np.linalg.norm(P - Q, axis=1) + 1e-9)
    assert np.array_equal(sp < 0, m.surface.negative_side(P) & (m.surface.distance(P) > 0))
    if not m.solid:
        assert np.all(sp >= 0)
    clear = Mesh.segment_distance((m,), P, Q) > 0
    t = np.linspace(0, 1, 21)
    along = (P[clear, None] + t[None, :, None] * (Q - P)[clear, None]).reshape(-1, 3)
    assert np.all(Mesh.distance((m,), along) > -1e-12)


# -- the rule: solids, surfaces and what cannot be told --------------------------------------------------------------
def hemisphere():
    s = trimesh.creation.icosphere(subdivisions=3, radius=5.0)
    keep = s.vertices[s.faces].mean(axis=1)[:, 2] > 0
    return np.asarray(s.vertices), np.asarray(s.faces[keep])


def terrain_patch(rng):
    x, y = np.meshgrid(np.arange(12.0), np.arange(10.0), indexing="ij")
    V = np.column_stack([x.ravel(), y.ravel(), rng.uniform(-1, 1, x.size)])
    k = np.arange(x.size).reshape(x.shape)
    a, b, c, d = k[:-1, :-1].ravel(), k[1:, :-1].ravel(), k[1:, 1:].ravel(), k[:-1, 1:].ravel()
    return V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def test_open_surfaces_stay_surfaces():
    rng = np.random.default_rng(1)
    wall = (np.array([[0, 0, 0], [10, 0, 0], [10, 0, 5], [0, 0, 5]], dtype=float), np.array([[0, 1, 2], [0, 2, 3]]))
    for V, F in (wall, terrain_patch(rng), hemisphere()):
        m = Mesh.from_arrays(V, F)
        assert m.surface.kind == "open" and not m.describe()["solid"]
        P = rng.uniform(V.min(axis=0) - 1, V.max(axis=0) + 1, (100, 3))
        assert np.all(Mesh.distance((m,), P) >= 0)


def test_a_box_with_a_face_missing_is_closed_up():
    V, F = box_mesh([0, 0, 0], [2, 2, 2])
    top = [k for k, f in enumerate(F) if np.all(V[f][:, 2] == 2)]
    m = Mesh.from_arrays(V, np.delete(F, top, axis=0))
    assert m.surface.kind == "closed" and m.describe()["holes_closed"] == pytest.approx(0.2)
    assert Mesh.distance((m,), np.array([[1.0, 1.0, 1.0]]))[0] == pytest.approx(-1.0)
    assert Mesh.distance((m,), np.array([[1.0, 1.0, 2.5]]))[0] == pytest.approx(0.5)   # the fill is its lid


def cup(height):
    """A cylinder of radius 1 open at its top: holes of pi / (2 pi h + pi) of its area."""
    c = trimesh.creation.cylinder(radius=1.0, height=height, sections=32)
    top = c.vertices[c.faces].mean(axis=1)[:, 2] >= height / 2 - 1e-9
    return np.asarray(c.vertices), np.asarray(c.faces[~top])


def test_holes_between_small_and_open_are_refused_unless_the_scene_says(tmp_path):
    V, F = cup(1.0)                                   # the rim's disc is a third of the cup's area
    scene = write_scene(tmp_path, V * 10 + [30, 25, 10], F, start=[2, 2, 2], goal=[58, 48, 28])
    with pytest.raises(SceneError) as e:
        load_scene(scene)
    assert e.value.key == "obstacles[0].file" and e.value.value == "rock.ply"
    assert "33%" in str(e.value) and "solid" in str(e.value)
    for solid, kind in ((True, "closed"), (False, "open")):
        scene = write_scene(tmp_path, V * 10 + [30, 25, 10], F, start=[2, 2, 2], goal=[58, 48, 28],
                            extra={"solid": solid})
        m = load_scene(scene).obstacles[0]
        assert m.surface.kind == kind and m.to_dict()["solid"] is solid
        assert Mesh.from_dict(m.to_dict(), ctx(tmp_path)) == m
    V, F = cup(6.0)                                   # small holes: closed up
    assert Mesh.from_arrays(V, F).surface.kind == "closed"
    for bad in ("yes", 1, None, [True]):
        with pytest.raises(SceneError) as e:
            Mesh.from_dict({"type": "mesh", "file": "rock.ply", "solid": bad}, ctx(tmp_path))
        assert e.value.key == "obstacles[0].solid"


def test_pieces_are_told_apart():
    """A solid box and an open sheet in one file: the box keeps its inside, the sheet stays a surface."""
    V, F = issue_meshes()["a box beside a ground sheet"]
    m = Mesh.from_arrays(V, F)
    s = Mesh.distance((m,), np.array([[30.0, 25.0, 12.0], [30.0, 25.0, -5.0], [58.0, 48.0, 0.0]]))
    assert s[0] < -9 and s[1] == pytest.approx(4.5) and s[2] == pytest.approx(0.5)


# -- files that are not regular files -------------------------------------------------------------------------------
def test_a_fifo_or_a_folder_is_not_a_mesh(tmp_path):
    os.mkfifo(tmp_path / "pipe.ply")
    (tmp_path / "folder.ply").mkdir()
    for name in ("pipe.ply", "folder.ply"):
        with pytest.raises(SceneError, match="not a regular file") as e:
            Mesh.from_dict({"type": "mesh", "file": name}, ctx(tmp_path))
        assert e.value.key == "obstacles[0].file" and e.value.value == name
    with pytest.raises(SceneError, match="no such file"):
        Mesh.from_dict({"type": "mesh", "file": "nowhere.ply"}, ctx(tmp_path))
