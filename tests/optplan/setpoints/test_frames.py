import numpy as np
import pytest

from optplan.errors import InputError
from optplan.setpoints import enu_to_ned, ned_to_enu, wrap_angle, yaw_enu_to_ned, yaw_ned_to_enu


def test_vectors_swap_axes_and_flip_z():
    enu = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, -6.0]])  # 1 m east, 2 m north, 3 m up ...
    ned = enu_to_ned(enu)
    np.testing.assert_array_equal(ned, [[2.0, 1.0, -3.0], [0.5, -4.0, 6.0]])
    np.testing.assert_array_equal(ned_to_enu(ned), enu)
    np.testing.assert_array_equal(enu_to_ned([0.0, 0.0, 9.81]), [0.0, 0.0, -9.81])  # up is -z in NED


def test_round_trip_both_ways_random():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(50, 3))
    np.testing.assert_allclose(ned_to_enu(enu_to_ned(v)), v, atol=0)
    np.testing.assert_allclose(enu_to_ned(ned_to_enu(v)), v, atol=0)


@pytest.mark.parametrize(("enu", "ned"), [(0.0, np.pi / 2),            # facing east
                                          (np.pi / 2, 0.0),            # facing north
                                          (np.pi, -np.pi / 2),         # facing west
                                          (-np.pi / 2, -np.pi),        # facing south (wrapped to [-pi, pi))
                                          (np.pi / 4, np.pi / 4)])     # north-east is the same in both
def test_yaw_known_headings(enu, ned):
    assert float(yaw_enu_to_ned(enu)) == pytest.approx(ned)
    assert float(wrap_angle(yaw_ned_to_enu(ned) - enu)) == pytest.approx(0.0, abs=1e-12)


def test_yaw_round_trip_and_wrap():
    yaw = np.linspace(-10, 10, 201)
    ned = yaw_enu_to_ned(yaw)
    assert np.all((ned >= -np.pi) & (ned < np.pi))
    np.testing.assert_allclose(wrap_angle(yaw_ned_to_enu(ned) - yaw), 0.0, atol=1e-12)
    # a heading vector in ENU and its NED yaw agree: NED yaw is atan2(east, north)
    east, north = np.cos(yaw), np.sin(yaw)
    np.testing.assert_allclose(wrap_angle(ned - np.arctan2(east, north)), 0.0, atol=1e-12)


def test_bad_shape_is_an_input_error():
    with pytest.raises(InputError, match="3-vectors"):
        enu_to_ned(np.zeros((4, 2)))
