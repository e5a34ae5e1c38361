"""Coverage on planes with a known answer (``optplan/photogrammetry/coverage.py``): the GSD on the rock, the views a
point needs, its triangulation angle, and the overlaps achieved."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import apf
from optplan.photogrammetry import CAMERAS, compute_coverage
from optplan.photogrammetry.camera import camera_axes
from optplan.photogrammetry.coverage import MIN_TRIANGULATION_DEG, photo_overlaps, rock_gsd_m
from optplan.photogrammetry.spec import MIN_VIEWS, PolygonTarget, SurveySpec
from optplan.photogrammetry.target import Target, build_target

P4P = CAMERAS["dji-p4p"]
NORTH = math.pi / 2
DEPTH = 10 / 3
"""At this depth a P4P frame is 5 m wide and 10/3 m high."""


def wall_scene(obstacles=()):
    """Open space south of a 10 m x 10 m target in the plane y = 0 (x 0..10, z 0..10), facing south."""
    return apf.scene_from_dict({"dimension": 3, "bounds": {"min": [-20, -30, 0], "max": [30, 5, 20]},
                                "start": [5, -20, 5], "goal": [5, -19, 5], "clearance": 0.5,
                                "obstacles": list(obstacles)})


def target(scene):
    return build_target(PolygonTarget(((0, 0, 0), (10, 0, 0), (10, 0, 10), (0, 0, 10))), scene)


def shots(xs, depth=DEPTH, z=5.0):
    """Photos facing the wall from ``depth`` m south of it, at ``x`` positions ``xs``, level."""
    C = np.array([[x, -depth, z] for x in xs], dtype=float)
    return C, np.full(len(C), NORTH), np.zeros(len(C))


def test_the_gsd_on_the_rock_against_a_hand_computation_on_a_tilted_plane():
    """On the optical axis the GSD on a plane tilted 50 degrees from the sensor is the slant-range GSD over cos 50;
    off the axis it is the longest distance, on the plane, between where the rays through a pixel's centre and
    through points one pixel away from it (in any image direction) meet the plane; on a plane parallel to the
    sensor it is z p / f in the whole frame."""
    f, p = P4P.focal_mm / 1000, P4P.pixel_pitch_mm / 1000
    C = np.zeros(3)
    axis, right, up = (a[0] for a in camera_axes(NORTH, 0.0))
    tilt = math.radians(50)
    n = np.array([0.0, -math.cos(tilt), math.sin(tilt)])           # tilted back about the x axis, facing the camera
    X0 = np.array([0.0, 12.0, 0.0])
    assert rock_gsd_m(X0[None], n[None], C, axis, right, up, P4P)[0] == pytest.approx(12.0 * p / (f * math.cos(tilt)))
    # off the axis: the image point (u, v) of a plane point, its neighbours a pixel away, cast back onto the plane
    u, v = 0.6 * f * P4P.half_tangents[0], -0.7 * f * P4P.half_tangents[1]
    on_plane = []
    for a in np.linspace(0, 2 * math.pi, 721)[:-1]:
        for du, dv in ((0.0, 0.0), (p * math.cos(a), p * math.sin(a))):
            D = f * axis + (u + du) * right + (v + dv) * up
            on_plane.append(C + D * ((X0 - C) @ n) / (D @ n))
    pts = np.array(on_plane).reshape(-1, 2, 3)
    by_hand = np.linalg.norm(pts[:, 1] - pts[:, 0], axis=1).max()
    assert rock_gsd_m(pts[:1, 0], n[None], C, axis, right, up, P4P)[0] == pytest.approx(by_hand, rel=1e-3)
    assert by_hand > 1.2 * P4P.gsd_m(float((pts[0, 0] - C) @ axis))  # far more than its depth GSD says
    # parallel to the sensor: z p / f at the frame's corner as at its centre
    corner = np.array([[0.99 * 8 * P4P.half_tangents[0], 8.0, 0.99 * 8 * P4P.half_tangents[1]], [0, 8.0, 0]])
    np.testing.assert_allclose(rock_gsd_m(corner, np.tile([0.0, -1, 0], (2, 1)), C, axis, right, up, P4P),
                               P4P.gsd_m(8.0), rtol=1e-9)
    # seen from behind: no GSD
    assert rock_gsd_m(X0[None], -n[None], C, axis, right, up, P4P)[0] == math.inf


def test_a_point_needs_three_views_by_default():
    """Three photos 1.5 m apart see x 4..6 of the wall; two of them cover nothing by default, all of it with
    ``min_views=2``; the three cover what all three see."""
    scene = wall_scene()
    tg = target(scene)
    assert MIN_VIEWS == 3
    three = compute_coverage(tg, shots([3.5, 5.0, 6.5]), P4P, 0.01, scene)
    inside = (np.abs(tg.points[:, 0] - 5) < 0.9) & (np.abs(tg.points[:, 2] - 5) < 1.5)
    assert three.covered[inside].all() and three.views[inside].min() == 3
    assert three.fraction == pytest.approx(2 * DEPTH / 100, abs=0.01)
    two = shots([3.5, 5.0])
    assert compute_coverage(tg, two, P4P, 0.01, scene).fraction == 0.0
    assert compute_coverage(tg, two, P4P, 0.01, scene, 2).fraction == pytest.approx(3.5 * DEPTH / 100, abs=0.01)
    # the worst GSD is the worst of the views counted: here the one depth of them all
    assert three.worst_gsd_m == pytest.approx(P4P.gsd_m(DEPTH))


def test_the_triangulation_angle_by_hand():
    """The largest angle between two of a point's counted views is that of the two outer photos; photos closer
    together than :data:`MIN_TRIANGULATION_DEG` allows cover nothing."""
    scene = wall_scene()
    tg = target(scene)
    C, yaw, pitch = shots([3.5, 5.0, 6.5])
    cov = compute_coverage(tg, (C, yaw, pitch), P4P, 0.01, scene)
    k = int(np.argmin(np.linalg.norm(tg.points - [5.0, 0.0, 5.0], axis=1)))
    a, b = C[0] - tg.points[k], C[2] - tg.points[k]
    by_hand = math.degrees(math.acos(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))))
    assert cov.triangulation_deg[k] == pytest.approx(by_hand, abs=1e-9) and by_hand > 40
    s = cov.summary()
    assert s["triangulation_deg"]["min"] <= s["triangulation_deg"]["median"] <= 2 * math.degrees(math.atan(1.5 / DEPTH))
    close = compute_coverage(tg, shots([4.9, 5.0, 5.1]), P4P, 0.01, scene)
    assert close.fraction == 0.0 and close.views.max() == 3
    assert np.nanmax(close.triangulation_deg) < MIN_TRIANGULATION_DEG


def test_one_view_coarse_gsd_or_grazing_views_do_not_count():
    scene = wall_scene()
    tg = target(scene)
    one = compute_coverage(tg, shots([2.5]), P4P, 0.01, scene, 2)
    assert one.fraction == 0.0 and one.views.max() == 1
    assert compute_coverage(tg, shots([3.5, 5.0, 6.5]), P4P, 0.5 * P4P.gsd_m(DEPTH), scene).fraction == 0.0
    # from far to the side, looking back along the wall: every view beyond 60 degrees of the normal
    side = np.array([[-20.0, -3.0, 4.0], [-20.0, -3.0, 5.0], [-20.0, -3.0, 6.0]])
    yaw = math.atan2(3.0, 25.0)
    assert compute_coverage(tg, (side, np.full(3, yaw), np.zeros(3)), P4P, 0.05, scene).fraction == 0.0


def test_incidence_makes_a_view_coarser_on_the_rock():
    """Photos pitched 40 degrees down at the wall from the range at which a level photo gives 0.9 of the GSD asked:
    where their axes meet the wall the views are 1/cos(40) coarser on the rock, more than asked, and do not count;
    level, they do."""
    scene = wall_scene()
    tg = target(scene)
    gsd = P4P.gsd_m(DEPTH) / 0.9
    k = int(np.argmin(np.linalg.norm(tg.points - [5.0, 0.0, 5.0], axis=1)))
    level = compute_coverage(tg, shots([3.5, 5.0, 6.5]), P4P, gsd, scene)
    assert level.views[k] == 3 and level.covered[k]
    r, down = DEPTH, math.radians(40)
    C = np.array([[x, -r * math.cos(down), 5 + r * math.sin(down)] for x in (3.5, 5, 6.5)])
    tilted = compute_coverage(tg, (C, np.full(3, NORTH), np.full(3, -40.0)), P4P, gsd, scene)
    axis, right, up = (a[0] for a in camera_axes(NORTH, -40.0))
    on_axis = rock_gsd_m(np.array([[5.0, 0.0, 5.0]]), tg.normals[:1], C[1], axis, right, up, P4P)[0]
    assert on_axis == pytest.approx(P4P.gsd_m(r) / math.cos(down), rel=1e-9) and on_axis > gsd
    assert tilted.views[k] == 0 and not tilted.covered[k]


def test_an_obstacle_in_between_hides_what_it_hides():
    # a 0.5 m thick box between the cameras and the left half of the frames, 1 m in front of the wall
    box = {"type": "box", "min": [0, -1.5, 0], "max": [2.5, -1.0, 10]}
    scene = wall_scene([box])
    tg = target(scene)
    C = np.array([[2.5, -DEPTH, z] for z in (4.5, 5.0, 5.5)])
    cov = compute_coverage(tg, (C, np.full(3, NORTH), np.zeros(3)), P4P, 0.01, scene)
    # a point at x is hidden when the ray from x = 2.5 at depth 10/3 crosses the box's face at y = -1 at
    # x_hit = 2.5 + (x - 2.5) * (1 - 1/(10/3)) < 2.5, that is x < 2.5; the three frames share z 3.83 .. 6.17
    seen = tg.points[cov.covered]
    assert seen[:, 0].min() >= 2.5 - 0.15
    assert cov.fraction == pytest.approx(2.5 * (2 * DEPTH / 2 - 1.0) / 100, abs=0.01)
    assert cov.occluded_views > 0


def _plane_target(width=60.0, height=8.0, gully=None, h=0.25):
    """A target on the plane y = 0 (x 0..width, z 0..height) facing south, sampled every ``h`` m; with ``gully``
    ``(x0, x1, depth)`` the part x0..x1 set back ``depth`` m into the rock."""
    x, z = np.meshgrid(np.arange(h / 2, width, h), np.arange(h / 2, height, h))
    P = np.column_stack([x.ravel(), np.zeros(x.size), z.ravel()])
    if gully is not None:
        x0, x1, depth = gully
        P[(P[:, 0] > x0) & (P[:, 0] < x1), 1] = depth
    N = np.tile([0.0, -1.0, 0.0], (len(P), 1))
    n = np.array([0.0, -1.0, 0.0])
    return Target(P, N, np.full(len(P), h * h), P.mean(axis=0), np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), n)


def test_forward_overlap_per_photo_on_a_flat_wall_and_where_a_gully_is_cut_into_it():
    """Level photos along a lane W (1 - front) apart at the standoff: each photo's forward overlap is the asked one
    on a flat wall; where a gully set back 12 m is cut into it (beyond the GSD from the lane), it drops."""
    spec = SurveySpec(PolygonTarget(((0, 0, 0), (1, 0, 0), (1, 0, 1))), 0.3, front=0.75, camera=P4P)
    R = 0.85 * P4P.depth_for_gsd(spec.gsd_m)
    W, H = P4P.footprint_m(R)
    assert H > 8.0                                  # one lane sees the whole height
    xs = np.arange(W / 2, 60 - W / 2 + 1e-9, W * (1 - spec.front))
    C = np.column_stack([xs, np.full(len(xs), -R), np.full(len(xs), 4.0)])
    views = (C, np.full(len(C), NORTH), np.zeros(len(C)))
    lane, rank = np.zeros(len(C), dtype=int), np.arange(len(C))
    flat = photo_overlaps(_plane_target(h=0.1), views, spec, lane, rank)
    np.testing.assert_allclose(flat.forward[:-1], spec.front, atol=0.01)
    assert np.isnan(flat.forward[-1]) and not flat.below()[0].any()
    cut = photo_overlaps(_plane_target(gully=(28.0, 34.0, 12.0), h=0.1), views, spec, lane, rank)
    near = np.abs(xs - 31.0) < W
    assert cut.forward[:-1][near[:-1]].min() < spec.front - 0.1 and cut.below()[0].any()
    np.testing.assert_allclose(cut.forward[:-1][~near[:-1]], spec.front, atol=0.01)
    s = cut.summary(wall_scene(), C, first_photo=1)
    assert s["front"]["worst_photo"]["photo"] - 1 in np.flatnonzero(near)
    assert s["front"]["asked"] == 0.75 and s["front"]["min"] < 0.65 and len(s["front"]["per_lane"]) == 1


def test_side_overlap_per_lane():
    """Three lanes H (1 - side) apart up a flat wall: each lane's side overlap with the next one up is the asked
    one, the top lane has none; lanes of another pass are not its neighbours."""
    spec = SurveySpec(PolygonTarget(((0, 0, 0), (1, 0, 0), (1, 0, 1))), 0.3, side=0.6, camera=P4P)
    R = 0.85 * P4P.depth_for_gsd(spec.gsd_m)
    W, H = P4P.footprint_m(R)
    zs = H / 2 + np.arange(3) * H * (1 - spec.side)
    xs = np.arange(W / 2, 30 - W / 2 + 1e-9, W / 4)
    C = np.array([[x, -R, z] for z in zs for x in xs])
    lane = np.repeat(np.arange(3), len(xs))
    tg = _plane_target(width=30.0, height=zs[-1] + H / 2, h=0.1)
    ov = photo_overlaps(tg, (C, np.full(len(C), NORTH), np.zeros(len(C))), spec, lane, np.tile(np.arange(len(xs)), 3))
    np.testing.assert_allclose(ov.side[:2], spec.side, atol=0.02)
    assert np.isnan(ov.side[2])
    # the middle lane flown at another pitch is no one's neighbour in the pitch-0 pass: lanes 0 and 2 then are
    pitch = np.where(lane == 1, -5.0, 0.0)
    other = photo_overlaps(tg, (C, np.full(len(C), NORTH), pitch), spec, lane, np.tile(np.arange(len(xs)), 3))
    assert other.side[0] < spec.side - 0.3 and np.isnan(other.side[1]) and np.isnan(other.side[2])


@pytest.mark.parametrize("seed", range(3))
def test_the_views_in_frame_are_those_of_every_point_measured(seed):
    """The compiled candidates (in frame, at the GSD on the rock, within the incidence limit:
    ``optplan/photogrammetry/_views.py``) are those of the numpy test run on every point (:func:`rock_gsd_m`), with
    the same GSD values but for the last bits of their dot products: seeded photos around a tilted target at random
    positions, headings and pitches, and the same photos over points of random normals."""
    from optplan.photogrammetry.coverage import _candidates

    rng = np.random.default_rng(seed)
    tg = target(wall_scene())
    n = 40
    C = np.column_stack([rng.uniform(-2, 12, n), rng.uniform(-9, -1, n), rng.uniform(1, 9, n)])
    yaw, pitch = NORTH + rng.uniform(-0.6, 0.6, n), rng.uniform(-40, 10, n)
    normals = rng.normal(size=tg.normals.shape)
    for P, N in ((tg.points, tg.normals), (tg.points, normals / np.linalg.norm(normals, axis=1)[:, None])):
        got = _candidates(SimpleNamespace(points=P, normals=N), C, yaw, pitch, P4P, 0.004)
        want = _views_by_numpy(P, N, C, yaw, pitch, 0.004)
        assert len(got[0]) > 100
        for a, b in zip(got[:2], want[:2], strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_allclose(got[2], want[2], rtol=1e-13, atol=0)


def _views_by_numpy(P, N, C, yaw, pitch, gsd_m):
    """The views' definition in numpy, every point tested against every photo."""
    from optplan.photogrammetry.coverage import MAX_INCIDENCE_DEG

    axis, right, up = camera_axes(yaw, pitch)
    th, tv = P4P.half_tangents
    cos_max = math.cos(math.radians(MAX_INCIDENCE_DEG))
    want = []
    for k in range(len(C)):
        v = P - C[k]
        z = v @ axis[k]
        gsd = rock_gsd_m(P, N, C[k], axis[k], right[k], up[k], P4P)
        ok = np.flatnonzero((z > 0) & (np.abs(v @ right[k]) <= z * th) & (np.abs(v @ up[k]) <= z * tv)
                            & (gsd <= gsd_m) & (-(v * N).sum(axis=1) >= cos_max * np.linalg.norm(v, axis=1)))
        want.append((ok, np.full(len(ok), k), gsd[ok]))
    return tuple(np.concatenate(w) for w in zip(*want, strict=True))


def test_one_heading_for_every_photo_is_each_photos():
    """A single heading and pitch given for many photos (broadcast, as ``photo_gsd_bounds`` is called) gives the
    views of that heading and pitch repeated for each: the compiled loop reads one row per photo, never past them."""
    from optplan.photogrammetry.coverage import _candidates

    tg = target(wall_scene())
    rng = np.random.default_rng(3)
    C = np.column_stack([rng.uniform(0, 10, 30), rng.uniform(-8, -3, 30), rng.uniform(2, 8, 30)])
    one = _candidates(tg, C, NORTH, -10.0, P4P, 0.004)
    each = _candidates(tg, C, np.full(30, NORTH), np.full(30, -10.0), P4P, 0.004)
    assert len(one[0]) > 100
    for a, b in zip(one, each, strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError):
        _candidates(tg, C, np.full(7, NORTH), np.full(7, -10.0), P4P, 0.004)
