import dataclasses
import math

import numpy as np
import pytest

from optplan.setpoints import SetpointLimitError, check_setpoints, sample_setpoints
from optplan.vehicle import load_vehicle
from tests.optplan.setpoints.helpers import dogleg, line, rest_to_rest


def test_within_limits_passes():
    check_setpoints(sample_setpoints(dogleg(), 50.0))
    check_setpoints(sample_setpoints(line(4.0), 50.0, vehicle="intel-aero"))


def test_fast_trajectory_names_the_first_violation():
    sp = sample_setpoints(line(0.8), 50.0)  # 2.5 m in 0.8 s
    with pytest.raises(SetpointLimitError) as err:
        check_setpoints(sp)
    e = err.value
    assert e.limit > 0 and e.value > e.limit and 0 < e.time < 0.8
    assert e.quantity in str(e) and f"{e.time:.3f} s" in str(e)


@pytest.mark.parametrize(("field", "quantity"), [
    ("max_speed_xy", "horizontal speed"), ("max_speed_up", "climb speed"), ("max_accel_xy", "horizontal acceleration"),
    ("max_accel_up", "upward acceleration"), ("max_accel_down", "downward acceleration"), ("max_jerk", "jerk"),
    ("max_tilt_deg", "tilt"), ("max_yaw_rate_deg", "yaw rate")])
def test_each_limit_is_checked(field, quantity):
    from optplan.vehicle import _PLAUSIBLE

    sp = sample_setpoints(dogleg(), 50.0)
    lowest = _PLAUSIBLE[field][0]          # the tightest limit a profile may have
    tight = dataclasses.replace(load_vehicle("px4-default"), **{field: lowest})
    with pytest.raises(SetpointLimitError, match=quantity) as err:
        check_setpoints(sp, tight)
    assert err.value.limit == pytest.approx(lowest)


def test_descent_speed_and_the_sampled_vehicle_is_the_default():
    down = rest_to_rest([[0.0, 0.0, 3.0], [0.0, 0.0, 0.5]], [2.0])  # peak 2.7 m/s down
    loose = dataclasses.replace(load_vehicle("px4-default"), max_jerk=1e3, max_accel_up=100.0, max_accel_down=100.0)
    sp = sample_setpoints(down, 50.0, vehicle=loose)
    with pytest.raises(SetpointLimitError, match="descent speed") as err:
        check_setpoints(sp)
    e = err.value
    assert e.limit == 1.5 and e.value > 1.5
    k = int(np.flatnonzero(sp.t == e.time)[0])  # the first sample faster than 1.5 m/s down
    assert e.value == pytest.approx(-sp.velocity[k, 2]) and np.all(-sp.velocity[:k, 2] <= 1.5)
    # the slow survey profile is stored with the setpoints and used when no vehicle is given
    sp = sample_setpoints(line(), 50.0, vehicle="intel-aero")
    with pytest.raises(SetpointLimitError):
        check_setpoints(sp)
    check_setpoints(sp, "px4-default")
    assert math.isclose(np.degrees(np.abs(sp.yaw_rate)).max(), 0.0, abs_tol=1e-9)
