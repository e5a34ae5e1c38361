"""Settings validation, the world built from a scene, and the trajectory wrapper (no RotorPy needed)."""

from __future__ import annotations

import numpy as np
import pytest

from apf import load_scene
from optplan.errors import InputError
from optplan.fly import FlightSettings, RotorpyTrajectory
from optplan.fly.model import world_dict
from tests.common import SCENES
from tests.optplan.fly.trajectories import curve


@pytest.mark.parametrize("kwargs", [
    {"tracking_bound_m": -0.1}, {"tracking_bound_m": float("nan")}, {"max_mean_tracking_error_m": 0},
    {"collision_margin_m": -1.0}, {"sim_rate_hz": 10}, {"settle_time_s": -1}, {"base_model": "x500"},
    {"tracking_bound_m": True},
])
def test_bad_settings_raise(kwargs):
    with pytest.raises(InputError) as e:
        FlightSettings(**kwargs)
    assert next(iter(kwargs)) in str(e.value)


def test_world_of_a_2d_scene_extrudes_boxes_above_the_altitude():
    scene = load_scene(SCENES / "paper-2d.yaml")
    s = FlightSettings()
    w = world_dict(scene, s)
    assert len(w["blocks"]) == len(scene.obstacles)
    for block, box in zip(w["blocks"], scene.obstacles, strict=True):
        e = block["extents"]
        assert e[:4] == [box.lo[0], box.hi[0], box.lo[1], box.hi[1]]
        assert e[4] == 0.0 and e[5] == pytest.approx(scene.altitude + s.extrude_height_m)
    b = w["bounds"]["extents"]
    assert b[0] == scene.bounds_min[0] - s.bounds_margin_m and b[3] == scene.bounds_max[1] + s.bounds_margin_m


def test_world_of_a_3d_scene_holds_its_boxes():
    scene = load_scene(SCENES / "paper-3d.yaml")
    w = world_dict(scene, FlightSettings(bounds_margin_m=0.0))
    assert w["bounds"]["extents"] == [0.0, 10.0, 0.0, 10.0, 0.0, 5.0]
    assert w["blocks"][0]["extents"] == [2.75, 4.25, 2.75, 4.25, 0.0, 3.0]


def _wrapper(traj, yaw=None):
    from optplan.setpoints import YawSettings, sample_setpoints

    sp = sample_setpoints(traj, 50.0, yaw or YawSettings())
    return RotorpyTrajectory(traj, sp), sp


def test_wrapper_gives_the_polynomial_and_holds_the_ends():
    traj = curve()
    ref, _ = _wrapper(traj)
    out = ref.update(1.3)
    assert set(out) >= {"x", "x_dot", "x_ddot", "x_dddot", "x_ddddot", "yaw", "yaw_dot", "yaw_ddot"}
    for k, name in enumerate(("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")):
        np.testing.assert_allclose(out[name], traj.evaluate(1.3, k)[0])
        assert out[name].shape == (3,)
    end = ref.update(np.inf)
    np.testing.assert_allclose(end["x"], traj.evaluate(traj.duration)[0])
    np.testing.assert_allclose(end["x_dot"], 0.0, atol=1e-9)
    assert end["yaw_dot"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("mode", ["velocity", "look-at", "fixed"])
def test_wrapper_flies_exactly_the_setpoints_yaw_and_rate(mode):
    """The simulator is given the heading PX4 is sent: at every sample the setpoints' yaw and yaw rate, and in
    between a spline whose derivatives are consistent."""
    from optplan.setpoints import YawSettings

    traj = curve(6.0)
    ref, sp = _wrapper(traj, YawSettings(mode=mode, target=(0.0, 5.0, 1.0) if mode == "look-at" else None,
                                         fixed_yaw_rad=1.0))
    yaw, yaw_dot, _ = ref.yaw(sp.t)
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - sp.yaw))), 0.0, atol=1e-9)
    np.testing.assert_allclose(yaw_dot, sp.yaw_rate, atol=1e-9)
    t = np.linspace(0.4, 5.6, 53) + 0.0037
    h = 1e-5
    y_p, yd_p, _ = ref.yaw(t + h)
    y_m, yd_m, _ = ref.yaw(t - h)
    y, yd, ydd = ref.yaw(t)
    np.testing.assert_allclose(yd, (y_p - y_m) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(ydd, (yd_p - yd_m) / (2 * h), atol=1e-3)


def test_wrapper_rejects_other_objects():
    from optplan.setpoints import sample_setpoints

    with pytest.raises(InputError, match="Trajectory"):
        RotorpyTrajectory(np.zeros((3, 3)), None)
    traj = curve()
    with pytest.raises(InputError, match="setpoints"):
        RotorpyTrajectory(traj, None)
    with pytest.raises(InputError, match="span"):
        RotorpyTrajectory(traj, sample_setpoints(curve(6.0), 50.0))
