import math

import numpy as np
import pytest

from optplan.errors import InputError
from optplan.setpoints import Setpoints, YawSettings, sample_setpoints, wrap_angle
from optplan.vehicle import load_vehicle
from tests.optplan.setpoints.helpers import dogleg, line


@pytest.mark.parametrize(("duration", "rate"), [(2.0, 50.0), (2.37, 50.0), (1.05, 10.0), (3.3, 7.0)])
def test_sample_count_and_times(duration, rate):
    tr = line(duration)
    sp = sample_setpoints(tr, rate)
    assert len(sp) == math.floor(duration * rate + 1e-9) + 1
    assert sp.t[0] == 0.0 and sp.t[-1] == tr.duration
    np.testing.assert_allclose(sp.t[:-1], np.arange(len(sp) - 1) / rate)
    assert sp.rate_hz == rate


def test_shorter_than_one_period_gives_both_ends():
    sp = sample_setpoints(line(0.015), 50.0, YawSettings(mode="fixed"))
    np.testing.assert_array_equal(sp.t, [0.0, 0.015])


def test_samples_are_the_trajectory_and_its_derivatives():
    tr = dogleg()
    sp = sample_setpoints(tr, 20.0)
    for arr, order in ((sp.position, 0), (sp.velocity, 1), (sp.acceleration, 2), (sp.jerk, 3)):
        np.testing.assert_allclose(arr, tr.evaluate(sp.t, order), atol=1e-12)
    assert not sp.position.flags.writeable
    assert sp.vehicle.name == "px4-default"


DEFAULT_RATE = math.radians(45.0)
DEFAULT_ACCEL = math.radians(60.0)


def _consistent(sp: Setpoints, max_rate: float, max_accel: float = DEFAULT_ACCEL):
    """The acceptance of issue 11: the yaw is continuous within the rate and acceleration limits, and ``yaw_rate``
    is its derivative (central differences exactly, forward differences to 0.05 rad/s)."""
    yaw = np.unwrap(sp.yaw)
    dt = np.diff(sp.t)
    assert np.all(np.abs(sp.yaw_rate) <= max_rate * (1 + 1e-9))
    assert np.all(np.abs(np.diff(yaw)) <= max_rate * dt * (1 + 1e-9))
    np.testing.assert_allclose(sp.yaw_rate, np.gradient(yaw, sp.t), atol=1e-9)
    np.testing.assert_allclose(sp.yaw_rate[:-1], np.diff(yaw) / dt, atol=0.05)
    assert np.all(np.abs(np.diff(yaw, 2)) <= max_accel * dt[1:] ** 2 * (1 + 1e-6))
    assert np.all((sp.yaw >= -np.pi) & (sp.yaw < np.pi))


def test_fixed_yaw():
    sp = sample_setpoints(dogleg(), 50.0, YawSettings(mode="fixed", fixed_yaw_rad=4.0))
    np.testing.assert_allclose(sp.yaw, wrap_angle(4.0))
    np.testing.assert_allclose(sp.yaw_rate, 0.0, atol=1e-12)


def test_velocity_yaw_follows_the_path_ahead_and_turns_smoothly_at_a_stop():
    sp = sample_setpoints(dogleg(), 50.0, YawSettings(mode="velocity"))
    _consistent(sp, DEFAULT_RATE)
    first_leg = np.arctan2(3.0, 4.0)
    # at rest at the start: already pointed along the first leg; at the end: pointed north (second leg)
    assert sp.yaw[0] == pytest.approx(first_leg, abs=1e-3)
    assert sp.yaw[-1] == pytest.approx(np.pi / 2, abs=1e-3)
    speed = np.hypot(sp.velocity[:, 0], sp.velocity[:, 1])
    heading = np.arctan2(sp.velocity[:, 1], sp.velocity[:, 0])
    # along each leg, away from the corner, the heading is the direction of travel
    straight = (speed > 0.5) & ((sp.t < 2.0) | (sp.t > 7.5))
    np.testing.assert_allclose(wrap_angle(sp.yaw[straight] - heading[straight]), 0.0, atol=0.03)
    # the turn to the second leg is spread around the stop (not a whip-round while stopped): it starts before
    # the vehicle reaches the corner and the yaw moves less than half of it while the vehicle is stopped
    stopped = (speed < 0.05) & (sp.t > 3.0) & (sp.t < 6.0)
    yaw = np.unwrap(sp.yaw)
    assert yaw[stopped][0] - first_leg > 0.5 * (np.pi / 2 - first_leg)
    assert yaw[stopped][-1] - yaw[stopped][0] < 0.5 * (np.pi / 2 - first_leg)


def test_velocity_yaw_rate_limited_turn():
    slow = math.radians(10.0)
    sp = sample_setpoints(dogleg(), 50.0, YawSettings(mode="velocity", max_yaw_rate_rad_s=slow))
    _consistent(sp, slow)
    assert np.abs(sp.yaw_rate).max() == pytest.approx(slow, rel=0.05)  # the turn at the corner uses the limit
    assert sp.yaw[-1] == pytest.approx(np.pi / 2, abs=1e-3)


def test_yaw_rate_capped_by_the_vehicle():
    vehicle = load_vehicle({**load_vehicle("px4-default").__dict__, "name": "slow-yaw", "max_yaw_rate_deg": 5.0})
    sp = sample_setpoints(dogleg(), 50.0, YawSettings(), vehicle=vehicle)
    _consistent(sp, math.radians(5.0))


def test_look_at_points_at_a_far_target():
    target = (6.0, -4.0, 1.0)
    sp = sample_setpoints(line(3.0), 50.0, YawSettings(mode="look-at", target=target))
    _consistent(sp, DEFAULT_RATE)
    bearing = np.arctan2(target[1] - sp.position[:, 1], target[0] - sp.position[:, 0])
    np.testing.assert_allclose(wrap_angle(sp.yaw - bearing), 0.0, atol=0.05)      # smoothed: within 3 degrees
    # the rate is that of the bearing, d/dt atan2(r_y, r_x) with r = target - p, r_dot = -v (up to 0.26 rad/s
    # here), blurred by the smoothing
    r = np.asarray(target[:2]) - sp.position[:, :2]
    r_dot = -sp.velocity[:, :2]
    analytic = (r[:, 0] * r_dot[:, 1] - r[:, 1] * r_dot[:, 0]) / (r ** 2).sum(axis=1)
    np.testing.assert_allclose(sp.yaw_rate, analytic, atol=0.1)


def test_look_at_beyond_the_rate_limit_lags_but_keeps_the_limit():
    target = (1.0, 1.0)  # passes close by: the bearing swings fast
    slow = math.radians(20.0)
    sp = sample_setpoints(line(2.0), 50.0, YawSettings(mode="look-at", target=target, max_yaw_rate_rad_s=slow))
    _consistent(sp, slow)
    bearing = np.arctan2(target[1] - sp.position[:, 1], target[0] - sp.position[:, 0])
    error = np.abs(wrap_angle(sp.yaw - bearing))
    assert error.max() > 0.1


@pytest.mark.parametrize(("kwargs", "key"), [({"mode": "spin"}, "mode"), ({"mode": "look-at"}, "target"),
                                             ({"target": (1.0,)}, "target"), ({"look_ahead_m": -1.0}, "look_ahead"),
                                             ({"max_yaw_rate_rad_s": 0.0}, "max_yaw_rate"),
                                             ({"max_yaw_accel_rad_s2": float("inf")}, "max_yaw_accel"),
                                             ({"fixed_yaw_rad": float("nan")}, "fixed_yaw")])
def test_bad_yaw_settings(kwargs, key):
    with pytest.raises(InputError, match=key):
        YawSettings(**kwargs)


def test_bad_rate_and_vehicle():
    with pytest.raises(InputError, match="rate_hz"):
        sample_setpoints(line(), 0.0)
    with pytest.raises(InputError, match="vehicle"):
        sample_setpoints(line(), 50.0, vehicle="no-such-drone")


def test_setpoints_validation():
    ok = dict(t=[0.0, 0.1], position=np.zeros((2, 3)), velocity=np.zeros((2, 3)), acceleration=np.zeros((2, 3)),
              jerk=np.zeros((2, 3)), yaw=[0.0, 0.0], yaw_rate=[0.0, 0.0], rate_hz=10.0)
    assert len(Setpoints(**ok)) == 2
    for key, value, match in (("t", [0.1, 0.1], "increase"), ("velocity", np.zeros((3, 3)), "shape"),
                              ("yaw", [0.0, np.inf], "non-finite"), ("rate_hz", -1.0, "rate_hz")):
        with pytest.raises(InputError, match=match):
            Setpoints(**{**ok, key: value})
