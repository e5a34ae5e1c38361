"""Mission legs against the scene: a quarter circle of radius 0.5 m around a box corner, sampled exactly.

Every sample lies exactly 0.5 m from the corner, the nearest point of the box. Ramer-Douglas-Peucker at 0.1 m
keeps the samples at 0, 45 and 90 degrees (the arc's sagitta over the 90-degree chord is 0.5 (1 - cos 45) =
0.146 m > 0.1, over a 45-degree chord 0.5 (1 - cos 22.5) = 0.038 m < 0.1): two chords whose midpoints are
0.5 cos 22.5 = 0.4619 m from the corner. With a clearance of 0.48 m that cuts the corner; halving the tolerance
to 0.05 m changes nothing (0.038 < 0.05), at 0.025 m the 22.5-degree points join (sagitta over 22.5 degrees:
0.5 (1 - cos 11.25) = 0.0096 m < 0.025), and the legs' closest approach is 0.5 cos 11.25 = 0.4904 m >= 0.48.
"""

import json
import math

import numpy as np
import pymap3d
import pytest

from apf import path_min_clearance, scene_from_dict
from optplan.setpoints import MissionClearanceError, Setpoints, write_qgc_plan, write_wpl
from optplan.setpoints.mission import MissionOptions, clear_decimation, decimate

HOME = (47.397742, 8.545594, 488.0)
LAND = MissionOptions(end="land")
"""The scenes here are low: a return to launch would climb beyond their bounds (checked elsewhere)."""
R, T, RATE, Z = 0.5, 2.0, 50.0, 1.5


def arc() -> Setpoints:
    """Constant-speed quarter circle of radius R about the origin (the box corner), 0 to 90 degrees in T s."""
    t = np.arange(int(T * RATE) + 1) / RATE
    w = (math.pi / 2) / T
    th = w * t
    c, s, zero = np.cos(th), np.sin(th), np.zeros_like(th)
    return Setpoints(t=t, position=np.column_stack([R * c, R * s, np.full_like(th, Z)]),
                     velocity=np.column_stack([-R * w * s, R * w * c, zero]),
                     acceleration=np.column_stack([-R * w**2 * c, -R * w**2 * s, zero]),
                     jerk=np.column_stack([R * w**3 * s, -R * w**3 * c, zero]),
                     yaw=zero, yaw_rate=zero, rate_hz=RATE)


def corner_scene(dimension: int, clearance: float):
    """A 2 m box whose corner (2-D) or vertical edge (3-D, spanning the flight height) is the origin."""
    if dimension == 2:
        box, bounds = {"type": "box", "min": [-2, -2], "max": [0, 0]}, {"min": [-3, -3], "max": [3, 3]}
        ends = {"start": [2.5, 0.0], "goal": [0.0, 2.5], "altitude": Z}
    else:
        box, bounds = {"type": "box", "min": [-2, -2, 0], "max": [0, 0, 3]}, {"min": [-3, -3, 0], "max": [3, 3, 3]}
        ends = {"start": [2.5, 0.0, Z], "goal": [0.0, 2.5, Z]}
    return scene_from_dict({"name": f"corner-{dimension}d", "dimension": dimension, "bounds": bounds,
                            "clearance": clearance, "obstacles": [box], **ends})


def arc_points(degrees):
    th = np.radians(degrees)
    return np.column_stack([R * np.cos(th), R * np.sin(th), np.full(len(th), Z)])


def test_coarse_decimation_cuts_the_corner():
    sp = arc()
    idx = decimate(sp.position, 0.1)
    np.testing.assert_array_equal(idx, [0, 50, 100])
    assert path_min_clearance(sp.position[idx, :2], np.array([[-2, -2]]), np.array([[0, 0]])) == pytest.approx(
        R * math.cos(math.pi / 8), abs=1e-12)   # 0.4619 m < 0.48 m


@pytest.mark.parametrize("dimension", [2, 3])
def test_refined_until_the_legs_clear(dimension):
    check = clear_decimation(arc().position, corner_scene(dimension, 0.48), 0.1)
    np.testing.assert_array_equal(check.indices, [0, 25, 50, 75, 100])
    assert check.tolerance_m == 0.025
    assert check.min_clearance_m == pytest.approx(R * math.cos(math.pi / 16), abs=1e-12)
    assert check.required_m == 0.48


@pytest.mark.parametrize("fmt", ["plan", "wpl"])
@pytest.mark.parametrize("dimension", [2, 3])
def test_written_missions_fly_the_refined_legs(tmp_path, fmt, dimension):
    scene = corner_scene(dimension, 0.48)
    path = tmp_path / f"m.{fmt}"
    if fmt == "plan":  # the waypoints: between the take-off and the return to launch
        items = json.loads(write_qgc_plan(arc(), path, HOME, scene=scene, options=LAND).read_text())["mission"][
            "items"][1:-1]
        latlonalt = [it["params"][4:7] for it in items]
    else:
        rows = [r.split("\t") for r in write_wpl(arc(), path, HOME, scene=scene, options=LAND).read_text()
                .splitlines()[3:-1]]
        latlonalt = [[float(r[8]), float(r[9]), float(r[10])] for r in rows]
    lat, lon, alt = np.array(latlonalt).T
    e, n, u = pymap3d.geodetic2enu(lat, lon, alt + HOME[2], *HOME, ell=pymap3d.Ellipsoid.from_name("wgs84"))
    back = np.column_stack([e, n, u])
    np.testing.assert_allclose(back, arc_points([0, 22.5, 45, 67.5, 90]), atol=0.01)
    lo, hi = scene.geometry.lo, scene.geometry.hi
    assert path_min_clearance(back[:, :dimension], lo, hi) >= 0.48 - 0.01
    # without the scene: the corner-cutting three waypoints, as before
    write_qgc_plan(arc(), tmp_path / "unchecked.plan", HOME)
    assert len(json.loads((tmp_path / "unchecked.plan").read_text())["mission"]["items"]) == 1 + 3 + 1


@pytest.mark.parametrize("writer", [write_qgc_plan, write_wpl])
def test_refused_when_even_the_samples_are_too_close(tmp_path, writer):
    path = tmp_path / "m.out"
    path.write_text("old")
    with pytest.raises(MissionClearanceError, match=r"mission leg \d+ .* below the scene clearance 0.510") as err:
        writer(arc(), path, HOME, scene=corner_scene(2, 0.51))
    e = err.value
    # every chord of the 100 samples (0.9 degrees each) has its midpoint at 0.5 cos(0.45 deg) from the corner
    assert e.clearance_m == pytest.approx(R * math.cos(math.pi / 400), abs=1e-12)
    assert e.required_m == 0.51 and e.tolerance_m == 0.0 and 0 <= e.leg < 100
    assert path.read_text() == "old"


def test_no_obstacles_is_plain_decimation():
    scene = scene_from_dict({"name": "empty", "dimension": 3, "bounds": {"min": [-3, -3, 0], "max": [3, 3, 3]},
                             "start": [R, 0, Z], "goal": [0, R, Z], "clearance": 0.3, "obstacles": []})
    check = clear_decimation(arc().position, scene, 0.1)
    np.testing.assert_array_equal(check.indices, [0, 50, 100])
    assert check.min_clearance_m == math.inf


def test_mission_legs_keep_the_ground_rule_of_a_low_start():
    """Issue 13: a leg from the climb column to a point just above the flight band, far out, cuts below the band
    outside the column: the decimation is refined until no leg does (the samples themselves keep the rule)."""
    import apf.judge

    scene = scene_from_dict({"bounds": {"min": [0, -2, 0], "max": [4, 2, 3]}, "start": [0, 0, 0.05],
                             "goal": [3, 0, 1.02], "clearance": 0.3, "ground_clearance": 1.0})
    corners = np.array([[0, 0, 0.05], [0, 0, 0.9], [0.45, 0, 0.95], [0.5, 0, 1.02], [3, 0, 1.02]])
    steps = [np.linspace(a, b, max(int(np.linalg.norm(b - a) / 0.01), 1), endpoint=False)
             for a, b in zip(corners[:-1], corners[1:], strict=True)]
    points = np.vstack([*steps, corners[-1:]])
    assert apf.judge.bounds_problem(scene, points) is None
    assert apf.judge.bounds_problem(scene, points[decimate(points, 0.1)]) is not None
    check = clear_decimation(points, scene, 0.1)
    assert apf.judge.bounds_problem(scene, points[check.indices]) is None and check.tolerance_m < 0.1


def test_a_low_start_mission_takes_off_to_the_top_of_the_climb(tmp_path):
    """Planned and exported as the user does (``optplan plan``, then ``optplan export DIR --out m.plan``): from a
    start 5 cm above the floor, the take-off goes to the take-off point's height and the first waypoint is there,
    not back down at the start."""
    import yaml

    from optplan.cli import main

    scene_file = tmp_path / "low.yaml"
    scene_file.write_text(yaml.safe_dump({
        "name": "low", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 5]}, "start": [1, 1, 0.05],
        "goal": [9, 9, 2.0], "clearance": 0.3, "ground_clearance": 1.0,
        "obstacles": [{"min": [4, 4, 0], "max": [6, 6, 5]}]}))
    assert main(["plan", str(scene_file), "--out", str(tmp_path / "out")]) == 0
    assert main(["export", str(tmp_path / "out"), "--out", str(tmp_path / "m.plan"),
                 "--home", ",".join(map(str, HOME)), "--end", "land"]) == 0     # RTL's climb: above the bounds
    items = json.loads((tmp_path / "m.plan").read_text())["mission"]["items"]
    takeoff, first = items[0], items[1]
    assert takeoff["command"] == 22 and first["command"] == 16
    assert takeoff["params"][6] == first["params"][6] >= 1.0 - 1e-3            # the band's floor, 1 m
    assert min(it["params"][6] for it in items[1:-1]) >= 1.0 - 1e-3        # the goal is in the band
