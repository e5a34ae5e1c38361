"""Minimum snap from a low start to a low goal (issue 13): the vertical take-off and landing legs are waypoints,
the trajectory below the flight band stays in the judge's climb and descent columns, above it everywhere else."""

from __future__ import annotations

import numpy as np
import pytest

import apf
import apf.judge
from optplan.minsnap import minimum_snap
from optplan.minsnap.solve import COLUMN_SHARE
from optplan.minsnap.waypoints import column_halfspaces, select_waypoints
from optplan.vehicle import load_vehicle
from tests.optplan.minsnap.helpers import independent_check

SCENE = apf.scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [10, 10, 4]}, "start": [1, 1, 0.05],
                             "goal": [9, 8, 0.0], "clearance": 0.4, "ground_clearance": 1.0,
                             "obstacles": [{"type": "box", "min": [4, 3, 0], "max": [6, 6, 3]}]})
PATH = np.array([SCENE.start, SCENE.takeoff_point, [3, 7, 1.2], [7, 7, 1.2], SCENE.landing_point, SCENE.goal])


def test_select_waypoints_keeps_the_take_off_and_landing_points():
    up, down = SCENE.leg_indices(PATH)
    assert (up, down) == (1, 4)
    idx = select_waypoints(PATH, SCENE, 10.0, (up, down)).tolist()
    assert {0, 1, 4, 5} <= set(idx) and idx == sorted(idx)
    steep = np.array([SCENE.start, SCENE.takeoff_point, [1.2, 1.2, 1.5], [1.4, 1.4, 2.0]])   # a chord from the
    assert apf.judge_path(SCENE, steep[[0, 3]]).ok                   # start to the last point passes the judge,
    assert select_waypoints(steep, SCENE, 10.0).tolist() == [0, 3]     # so the plain simplification drops the
    assert select_waypoints(steep, SCENE, 10.0, SCENE.leg_indices(steep)).tolist() == [0, 1, 3]   # take-off point


def test_column_halfspaces_are_a_polygon_inside_the_circle():
    N, e = column_halfspaces([1.0, 2.0, 0.0], 0.5, 8)
    assert N.shape == (8, 3) and np.all(N[:, 2] == 0)
    ang = np.linspace(0, 2 * np.pi, 97)
    rim = np.column_stack([1 + 0.5 * np.cos(ang), 2 + 0.5 * np.sin(ang), np.zeros(97)])
    assert np.all((rim @ N.T).max(axis=0) >= e - 1e-12)              # the polygon lies inside the circle...
    inner = np.column_stack([1 + 0.46 * np.cos(ang), 2 + 0.46 * np.sin(ang), np.zeros(97)])
    assert np.all(inner @ N.T <= e)                                   # ...and holds the circle of 0.5 cos(pi/8)


@pytest.mark.parametrize("vehicle_name", ["px4-default", "intel-aero"])
def test_the_trajectory_climbs_and_descends_in_the_columns(vehicle_name):
    vehicle = load_vehicle(vehicle_name)
    r = minimum_snap(SCENE, PATH, vehicle)
    assert r.success, r.extras["reasons"]
    w = r.waypoints
    assert any(np.allclose(p, SCENE.takeoff_point) for p in w) and any(np.allclose(p, SCENE.landing_point) for p in w)
    independent_check(SCENE, r.trajectory, vehicle)
    tr = r.trajectory
    x = tr.evaluate(np.linspace(0, tr.duration, 20001))
    band = SCENE.flight_bounds_min[2]
    low = x[:, 2] < band - apf.TOLERANCE_M
    near_start = np.linalg.norm(x[:, :2] - SCENE.start[:2], axis=1)
    near_goal = np.linalg.norm(x[:, :2] - SCENE.goal[:2], axis=1)
    assert np.all(np.minimum(near_start, near_goal)[low] <= apf.judge.CLIMB_RADIUS_M)
    assert x[:, 2].min() >= SCENE.goal[2] - 1e-9 and x[np.argmin(near_start), 2] >= SCENE.start[2] - 1e-9
    assert apf.judge_path(SCENE, x).ok
    # the QP's polygon keeps the climb well inside the judge's column (room between its samples)
    assert near_start[low & (near_start < 2)].max() <= COLUMN_SHARE * apf.judge.CLIMB_RADIUS_M / np.cos(np.pi / 8)
