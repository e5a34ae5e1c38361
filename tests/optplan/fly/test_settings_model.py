"""Settings validation, the world built from a scene, and the setpoints wrapper (no RotorPy needed)."""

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
    return RotorpyTrajectory(sp), sp


def test_wrapper_interpolates_the_setpoints_and_holds_the_ends():
    """The setpoints' position, velocity and acceleration at every sample; between samples the quintic Hermite
    interpolant, within round-off of the polynomial they were sampled from (degree 7 here: close, not exact)."""
    traj = curve()
    ref, sp = _wrapper(traj)
    out = ref.update(1.3)
    assert set(out) >= {"x", "x_dot", "x_ddot", "x_dddot", "x_ddddot", "yaw", "yaw_dot", "yaw_ddot"}
    for k, name in enumerate(("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")):
        np.testing.assert_allclose(out[name], traj.evaluate(1.3, k)[0], atol=(1e-7, 1e-5, 1e-3, 0.05, 5.0)[k])
        assert out[name].shape == (3,)
    for k, column in enumerate((sp.position, sp.velocity, sp.acceleration)):
        np.testing.assert_allclose(ref.evaluate(sp.t, k), column, atol=1e-9)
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

    for wrong in (np.zeros((3, 3)), None, curve(), "setpoints.csv"):
        with pytest.raises(InputError, match="Setpoints to fly"):
            RotorpyTrajectory(wrong)
    one = sample_setpoints(curve(), 50.0)
    with pytest.raises(InputError, match="at least two"):
        RotorpyTrajectory(type(one)(one.t[:1], one.position[:1], one.velocity[:1], one.acceleration[:1],
                                    one.jerk[:1], one.yaw[:1], one.yaw_rate[:1], 50.0))


@pytest.mark.parametrize("seed", range(8))
def test_wrapper_is_c2_and_its_derivatives_are_consistent_for_any_setpoints(seed):
    """Random (even inconsistent) samples at uneven times: the interpolant passes through each one's position,
    velocity and acceleration, is continuous to the acceleration across samples, and each returned derivative is
    the derivative of the one before (central differences)."""
    from optplan.setpoints import Setpoints

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 30))
    t = np.cumsum(np.concatenate([[0.0], rng.uniform(0.05, 0.3, n - 1)]))
    p, v, a, j = (rng.normal(scale=s, size=(n, 3)) for s in (3.0, 1.0, 1.0, 1.0))
    sp = Setpoints(t, p, v, a, j, rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), 50.0)
    ref = RotorpyTrajectory(sp)
    for k, column in enumerate((p, v, a)):
        np.testing.assert_allclose(ref.evaluate(t, k), column, atol=1e-9)
        np.testing.assert_allclose(ref.evaluate(t[1:-1] - 1e-12, k), ref.evaluate(t[1:-1] + 1e-12, k), atol=1e-5)
    tt = rng.uniform(t[0] + 1e-3, t[-1] - 1e-3, 40)
    tt = tt[np.min(np.abs(tt[:, None] - t[None, :]), axis=1) > 2e-5]      # away from the knots
    h = 1e-6
    for k in range(5):
        fd = (ref.evaluate(tt + h, k) - ref.evaluate(tt - h, k)) / (2 * h)
        scale = 1.0 + np.abs(ref.evaluate(tt, k + 1))
        np.testing.assert_allclose(fd / scale, ref.evaluate(tt, k + 1) / scale, atol=1e-3)
    end = ref.update(np.inf)
    np.testing.assert_allclose(end["x"], p[-1]) and np.testing.assert_allclose(end["x_dot"], v[-1])
