"""Flights in RotorPy: a gentle trajectory is tracked, a wall is hit, a too-fast trajectory is caught."""

from __future__ import annotations

import numpy as np
import pytest

from apf import load_scene, point_box_distance
from optplan.errors import InputError
from optplan.fly import FlightResult, FlightSettings, FlightStatus, fly, plot_flight, rotorpy_params
from optplan.fly.model import RotorpyMissing, hover_rotor_speed
from optplan.fly.simulators import SimExit
from optplan.vehicle import load_vehicle
from tests.common import SCENES
from tests.optplan.fly.trajectories import rest_to_rest

rotorpy = pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra: pip install 'optplan[sim]') is not "
                                                "installed, so no flight can be simulated")

SUMMARY_KEYS = {"exit", "collision", "tracking_error_mean_m", "tracking_error_max_m", "min_clearance_m"}


@pytest.fixture(scope="module")
def scene3d():
    return load_scene(SCENES / "paper-3d.yaml")


@pytest.fixture(scope="module")
def gentle(scene3d):
    """3.5 s, 4.1 m, clear of every box by 0.75 m or more."""
    traj = rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.5)
    return traj, fly(traj, scene3d, "px4-default")


def test_rotorpy_params_take_mass_and_thrust_range_from_the_profile():
    v = load_vehicle("intel-aero")
    p = rotorpy_params(v)
    weight = v.mass * 9.81
    assert p["mass"] == v.mass
    n, k = p["num_rotors"], p["k_eta"]
    assert n * k * hover_rotor_speed(p) ** 2 == pytest.approx(weight)
    assert n * k * p["rotor_speed_max"] ** 2 == pytest.approx(weight * v.max_thrust / v.hover_thrust)
    assert n * k * p["rotor_speed_min"] ** 2 == pytest.approx(weight * v.min_thrust / v.hover_thrust)
    from rotorpy.vehicles.hummingbird_params import quad_params as base

    r = v.mass / base["mass"]
    assert p["Ixx"] == pytest.approx(base["Ixx"] * r ** (5 / 3))
    assert base["mass"] == 0.5  # RotorPy's own parameter set is left untouched


def test_gentle_flight_tracks_and_keeps_clearance(gentle, scene3d):
    traj, r = gentle
    assert isinstance(r, FlightResult)
    assert r.status is FlightStatus.OK and r.success, r.reason
    assert r.exit == SimExit.COMPLETE.value
    assert not r.collision and not r.rotorpy_collision
    assert r.tracking_error_mean_m < 0.05
    assert r.tracking_error_max_m < r.tracking_bound_m == 0.10
    assert r.collision_margin_m == pytest.approx(scene3d.clearance - 0.10)
    # clearance as flown is the exact distance of the flown polyline, not of the plan
    assert r.min_clearance_m == pytest.approx(scene3d.geometry.path_clearance(r.flown))
    planned_clear = scene3d.geometry.path_clearance(traj.evaluate(np.linspace(0, traj.duration, 400)))
    assert abs(r.min_clearance_m - planned_clear) <= r.tracking_error_max_m + 1e-6
    np.testing.assert_allclose(r.flown[-1], [2, 6, 1.5], atol=0.03)
    np.testing.assert_allclose(r.planned, traj.evaluate(r.t), atol=1e-12)
    assert r.flown.shape == r.planned.shape == (len(r.t), 3)
    assert 1.0 < r.peak_speed_mps < 3.0 and 0 < r.peak_tilt_deg < 45 and 0.45 < r.peak_thrust < 1.0
    assert r.limits_exceeded == ()
    assert r.build_time_s > 0 and r.solve_time_s > 0


def test_summary_has_the_flight_keys(gentle):
    s = gentle[1].summary()
    assert SUMMARY_KEYS <= set(s)
    assert s["collision"] is False and s["status"] == "ok" and s["exit"] == SimExit.COMPLETE.value
    import json

    json.dumps(s)  # serialisable as it is


def test_plot_flight(gentle, scene3d, tmp_path):
    out = plot_flight(gentle[1], scene3d, tmp_path / "f" / "flight.png")
    assert out.is_file() and out.stat().st_size > 10_000


def test_flight_through_a_box_is_a_collision(scene3d):
    traj = rest_to_rest([1.5, 3.5, 1], [5.0, 3.5, 1], 3.0)       # straight through obstacles[0]
    r = fly(traj, scene3d, "px4-default")                        # RotorPy stops at the margin
    assert r.status is FlightStatus.COLLISION and r.collision and r.rotorpy_collision
    assert r.exit == SimExit.COLLISION.value
    assert "obstacles[0]" in r.reason and r.min_clearance_m < r.collision_margin_m
    assert r.t[-1] < traj.duration

    r0 = fly(traj, scene3d, "px4-default", FlightSettings(collision_margin_m=0.0))  # flies on into the box
    assert r0.status is FlightStatus.COLLISION and not r0.rotorpy_collision
    assert r0.min_clearance_m < 0 and "entered obstacles[0]" in r0.reason
    assert r0.summary()["collision"] is True


def test_2d_scene_is_flown_at_its_altitude_and_judged_in_x_y():
    scene = load_scene(SCENES / "paper-2d.yaml")
    z = scene.altitude
    traj = rest_to_rest([1, 5, z], [2.5, 8, z], 3.0)
    r = fly(traj, scene, "intel-aero")
    assert r.success, r.reason
    assert abs(r.flown[:, 2] - z).max() < 0.05
    assert r.min_clearance_m == pytest.approx(scene.geometry.path_clearance(r.flown[:, :2]))
    d = point_box_distance(r.flown[:, :2], scene.geometry.lo, scene.geometry.hi).min()
    assert r.min_clearance_m <= d + 1e-12


def test_too_fast_trajectory_is_caught_before_and_during_flight(scene3d):
    from optplan.minsnap import check_feasibility

    vehicle = load_vehicle("px4-default")
    fast = rest_to_rest([1, 2, 1], [2, 6, 1.5], 0.9)             # about 9 m/s^2 sideways, 4 m in 0.9 s
    report = check_feasibility(fast, scene3d, vehicle)
    assert not report.feasible and report.violations
    slow = rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.5)
    assert check_feasibility(slow, scene3d, vehicle).feasible     # the check is not blanket

    r = fly(fast, scene3d, vehicle)
    assert not r.success
    assert r.status in (FlightStatus.POOR_TRACKING, FlightStatus.DIVERGED, FlightStatus.COLLISION)
    assert r.tracking_error_max_m > r.tracking_bound_m
    assert {"tilt", "accel_xy"} & set(r.limits_exceeded)


def test_missing_rotorpy_is_a_status(monkeypatch, scene3d):
    import optplan.fly.flight as flight

    def missing():
        raise RotorpyMissing("rotorpy is not installed (test): pip install 'optplan[sim]'")

    monkeypatch.setattr(flight, "rotorpy_params", lambda *a: missing())
    r = fly(rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.0), scene3d)
    assert r.status is FlightStatus.NOT_INSTALLED and not r.success
    assert "pip install 'optplan[sim]'" in r.status.value and r.t.size == 0
    assert r.summary()["tracking_error_mean_m"] is None


def test_bad_input_raises(scene3d):
    traj = rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.0)
    with pytest.raises(InputError, match="trajectory"):
        fly("trajectory.json", scene3d)
    with pytest.raises(InputError, match="scene"):
        fly(traj, "scene.yaml")
    with pytest.raises(InputError, match="settings"):
        fly(traj, scene3d, settings={"aero": True})
    with pytest.raises(InputError):
        fly(traj, scene3d, vehicle="no-such-vehicle")
