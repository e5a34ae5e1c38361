"""The cylinder type: exact distances, the safe-zone implication, the field's derivatives, the scene file."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from apf import Cylinder, SafeZone, SceneError, scene_from_dict
from apf.obstacles import ParseContext, obstacle_from_dict


def _surface_samples(c: Cylinder, n: int = 4000, seed: int = 0) -> np.ndarray:
    """Points on the cylinder's surface (side and caps), dense."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 2 * np.pi, n)
    z0, z1 = c.z
    side = np.column_stack([c.center[0] + c.radius * np.cos(t), c.center[1] + c.radius * np.sin(t),
                            rng.uniform(z0, z1, n)])
    r, s = c.radius * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
    caps = np.column_stack([c.center[0] + r * np.cos(s), c.center[1] + r * np.sin(s), np.where(t < np.pi, z0, z1)])
    return np.vstack([side, caps])


cylinders = st.builds(lambda x, y, r, z0, h: Cylinder(np.array([x, y]), r, (z0, z0 + h)),
                      st.floats(-3, 3), st.floats(-3, 3), st.floats(0.1, 2.0), st.floats(-1, 1), st.floats(0.2, 4))


@settings(max_examples=30, deadline=None)
@given(cylinders, st.integers(0, 10_000))
def test_point_distance_matches_dense_sampling(cyl, seed):
    rng = np.random.default_rng(seed)
    P = rng.uniform(-6, 6, (200, 3))
    d = Cylinder.distance((cyl,), P)
    surf = _surface_samples(cyl, seed=seed)
    sampled = np.min(np.linalg.norm(P[:, None] - surf[None], axis=2), axis=1)
    assert np.all(np.abs(d) <= sampled + 1e-9)               # never farther than a surface point
    assert np.all(np.abs(d) >= sampled - 0.25)               # and within the sampling's spacing of it
    radial = np.hypot(P[:, 0] - cyl.center[0], P[:, 1] - cyl.center[1])
    inside = (radial < cyl.radius) & (P[:, 2] > cyl.z[0]) & (P[:, 2] < cyl.z[1])
    assert np.all((d < 0) == inside)


@settings(max_examples=30, deadline=None)
@given(cylinders, st.integers(0, 10_000))
def test_segment_distance_is_the_least_along_the_segment(cyl, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-6, 6, (40, 3)), rng.uniform(-6, 6, (40, 3))
    seg = Cylinder.segment_distance((cyl,), a, b)
    t = np.linspace(0, 1, 2001)
    dense = np.array([Cylinder.distance((cyl,), a[i] + t[:, None] * (b[i] - a[i])).min() for i in range(len(a))])
    step = np.linalg.norm(b - a, axis=1) / 2000
    assert np.all(seg <= dense + 1e-9)
    assert np.all(seg >= dense - step - 1e-9)


@settings(max_examples=25, deadline=None)
@given(cylinders, st.floats(0.0, 1.0), st.floats(2.0, 12.0), st.integers(0, 10_000))
def test_safe_zone_implies_the_clearance(cyl, clearance, gamma, seed):
    cyl = Cylinder(cyl.center, cyl.radius, cyl.z, 1.0, gamma)
    scene = scene_from_dict({"bounds": {"min": [-10, -10, -10], "max": [10, 10, 10]}, "start": [9, 9, 9],
                             "goal": [-9, -9, -9], "clearance": clearance,
                             "obstacles": [cyl.to_dict()]})
    sz = SafeZone.from_scene(scene)
    rng = np.random.default_rng(seed)
    lo, hi = cyl.bounding_box
    X = rng.uniform(lo - clearance - 1.5, hi + clearance + 1.5, (20_000, 3))
    safe = sz.contains(X)
    assert np.all(Cylinder.distance((cyl,), X[safe]) > clearance)


def test_field_has_exact_derivatives_everywhere_the_axis_included():
    cyl = Cylinder(np.array([1.0, 2.0]), 0.7, (0.0, 3.0))
    p = ca.SX.sym("p", 3)
    u = Cylinder.field_terms((cyl,), p)
    f = ca.Function("f", [p], [u, ca.gradient(u, p), ca.hessian(u, p)[0]])
    for q in ([1.0, 2.0, 1.5], [1.7, 2.0, 3.0], [5.0, -3.0, 9.0], [1.0, 2.0, -50.0]):
        val, g, h = (np.asarray(v, dtype=float) for v in f(q))
        assert np.all(np.isfinite(val)) and np.all(np.isfinite(g)) and np.all(np.isfinite(h))
        eps = 1e-6
        fd = [(float(f(np.add(q, eps * e))[0]) - float(f(np.subtract(q, eps * e))[0])) / (2 * eps) for e in np.eye(3)]
        np.testing.assert_allclose(g.ravel(), fd, atol=1e-6)


def test_scene_file_entries_and_errors():
    ctx3 = ParseContext("s.yaml", "obstacles[0]", 3, 1.0, 6.0)
    cyl = obstacle_from_dict({"type": "cylinder", "center": [1, 2], "radius": 0.5, "z": [0, 8]}, ctx3)
    assert isinstance(cyl, Cylinder) and cyl.z == (0.0, 8.0) and cyl.describe()["radius"] == 0.5
    assert obstacle_from_dict(cyl.to_dict(), ctx3) == cyl
    disc = obstacle_from_dict({"type": "cylinder", "center": [1, 2], "radius": 0.5},
                              ParseContext("s.yaml", "obstacles[0]", 2, 1.0, 6.0))
    assert disc.dimension == 2
    for raw, key, words in [
        ({"type": "cylinder", "center": [1, 2], "radius": -0.5, "z": [0, 8]}, "obstacles[0].radius", "> 0"),
        ({"type": "cylinder", "center": [1, 2], "radius": 0.5}, "obstacles[0].z", "required"),
        ({"type": "cylinder", "center": [1, 2], "radius": 0.5, "z": [8, 0]}, "obstacles[0].z", "bottom < top"),
        ({"type": "cylinder", "center": [1, 2, 3], "radius": 0.5, "z": [0, 8]}, "obstacles[0].center", "2 numbers"),
        ({"type": "cylinder", "center": [1, 2], "radius": 0.5, "z": [0, 8], "height": 3}, "obstacles[0].height",
         "unknown key"),
    ]:
        with pytest.raises(SceneError) as e:
            obstacle_from_dict(raw, ctx3)
        assert e.value.key == key and words in str(e.value), str(e.value)


def test_a_start_inside_a_cylinder_is_refused_with_its_index():
    with pytest.raises(SceneError, match=r"inside obstacles\[1\] \(cylinder\)"):
        scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [10, 10, 5]}, "start": [5, 5, 1], "goal": [9, 9, 1],
                         "clearance": 0.2, "obstacles": [{"type": "box", "min": [0, 0, 0], "max": [1, 1, 1]},
                                                         {"type": "cylinder", "center": [5, 5], "radius": 1,
                                                          "z": [0, 4]}]})
