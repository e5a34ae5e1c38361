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


def _consistent(sp: Setpoints, max_rate: float):
    """Yaw rate within the limit and equal to the derivative of the yaw samples."""
    assert np.all(np.abs(sp.yaw_rate) <= max_rate * (1 + 1e-9))
    yaw = np.unwrap(sp.yaw)
    steps = np.diff(yaw)
    assert np.all(np.abs(steps) <= max_rate * np.diff(sp.t) * (1 + 1e-9))
    # integrating the rate gives back the yaw (trapezoid rule, error O(dt^2) where the rate is smooth)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (sp.yaw_rate[1:] + sp.yaw_rate[:-1]) * np.diff(sp.t))])
    np.testing.assert_allclose(yaw[0] + integral, yaw, atol=0.05)
    assert np.all((sp.yaw >= -np.pi) & (sp.yaw < np.pi))


def test_fixed_yaw():
    sp = sample_setpoints(dogleg(), 50.0, YawSettings(mode="fixed", fixed_yaw_rad=4.0))
    np.testing.assert_allclose(sp.yaw, wrap_angle(4.0))
    np.testing.assert_allclose(sp.yaw_rate, 0.0, atol=1e-12)


def test_velocity_yaw_follows_heading_and_holds_when_hovering():
    hover = 0.3
    sp = sample_setpoints(dogleg(), 50.0, YawSettings(mode="velocity", hover_speed_mps=hover))
    limit = math.radians(load_vehicle("px4-default").max_yaw_rate_deg)
    _consistent(sp, limit)
    speed = np.hypot(sp.velocity[:, 0], sp.velocity[:, 1])
    heading = np.arctan2(sp.velocity[:, 1], sp.velocity[:, 0])
    first_leg = np.arctan2(3.0, 4.0)
    # at rest at the start: already pointed along the first leg; at the end: pointed north (second leg)
    assert sp.yaw[0] == pytest.approx(first_leg)
    assert sp.yaw[-1] == pytest.approx(np.pi / 2)
    moving = speed >= hover
    np.testing.assert_allclose(wrap_angle(sp.yaw[moving] - heading[moving]), 0.0, atol=1e-9)
    # stopping at the corner, it turns to the new leg (within the rate limit) before it moves on, then holds
    corner = (sp.t > 4.0) & (sp.t < 5.0) & ~moving
    assert corner.any() and np.abs(sp.yaw_rate[corner]).max() > 0.5 * limit
    assert sp.yaw[corner][-1] == pytest.approx(np.pi / 2)


def test_velocity_yaw_rate_limited_turn():
    slow = math.radians(30.0)
    sp = sample_setpoints(dogleg(), 50.0, YawSettings(mode="velocity", max_yaw_rate_rad_s=slow))
    _consistent(sp, slow)
    assert np.abs(sp.yaw_rate).max() == pytest.approx(slow, rel=1e-6)  # the turn at the corner uses the limit
    assert sp.yaw[-1] == pytest.approx(np.pi / 2)


def test_look_at_points_at_target_at_every_sample_when_reachable():
    target = (6.0, -4.0, 1.0)
    sp = sample_setpoints(line(3.0), 50.0, YawSettings(mode="look-at", target=target))
    bearing = np.arctan2(target[1] - sp.position[:, 1], target[0] - sp.position[:, 0])
    np.testing.assert_allclose(wrap_angle(sp.yaw - bearing), 0.0, atol=1e-12)
    limit = math.radians(sp.vehicle.max_yaw_rate_deg)
    _consistent(sp, limit)
    # the rate matches the bearing's analytic rate d/dt atan2(r_y, r_x) with r = target - p, r_dot = -v
    r = np.asarray(target[:2]) - sp.position[:, :2]
    r_dot = -sp.velocity[:, :2]
    analytic = (r[:, 0] * r_dot[:, 1] - r[:, 1] * r_dot[:, 0]) / (r ** 2).sum(axis=1)
    np.testing.assert_allclose(sp.yaw_rate, analytic, atol=2e-3)


def test_look_at_beyond_the_rate_limit_lags_but_keeps_the_limit():
    target = (1.0, 1.0)  # passes close by: the bearing swings fast
    slow = math.radians(20.0)
    sp = sample_setpoints(line(2.0), 50.0, YawSettings(mode="look-at", target=target, max_yaw_rate_rad_s=slow))
    _consistent(sp, slow)
    bearing = np.arctan2(target[1] - sp.position[:, 1], target[0] - sp.position[:, 0])
    error = np.abs(wrap_angle(sp.yaw - bearing))
    assert error[0] == pytest.approx(0.0, abs=1e-12) and error.max() > 0.1


@pytest.mark.parametrize(("kwargs", "key"), [({"mode": "spin"}, "mode"), ({"mode": "look-at"}, "target"),
                                             ({"target": (1.0,)}, "target"), ({"hover_speed_mps": -1.0}, "hover"),
                                             ({"max_yaw_rate_rad_s": 0.0}, "max_yaw_rate"),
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
