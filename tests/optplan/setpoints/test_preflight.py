"""The pre-flight decision (optplan/setpoints/preflight.py) from a vehicle state, without a network; the checks on
a live link are in test_stream.py."""

import pytest

from optplan.setpoints import StreamSettings, sample_setpoints
from optplan.setpoints.link import VehicleState
from optplan.setpoints.preflight import judge
from tests.optplan.setpoints.helpers import rest_to_rest

IN_AIR, ON_GROUND = 2, 1   # MAV_LANDED_STATE_IN_AIR, MAV_LANDED_STATE_ON_GROUND


@pytest.fixture
def short():
    return sample_setpoints(rest_to_rest([[0.0, 0.0, 1.0], [0.8, 0.6, 1.0]], [2.0]), 50.0)


def test_hovering_near_the_first_setpoint_passes(short):
    check = judge(short, StreamSettings(), VehicleState((0.3, 0.0, -1.0), IN_AIR, True, (0.0, 0.0, 0.0)), 0.2)
    assert check.passed and check.checked and not check.takeoff and check.notes == ()
    assert check.distance_m == pytest.approx(0.3) and check.wait_s == 0.2 and check.first_setpoint_ned == (0, 0, -1)
    assert "landed state MAV_LANDED_STATE_IN_AIR; armed; home NED (0.00, 0.00, 0.00) m" in check.summary()


@pytest.mark.parametrize(("vehicle", "refusal"), [
    (VehicleState(), "no LOCAL_POSITION_NED"),
    (VehicleState((0.0, 0.0, 0.0), ON_GROUND), "not airborne (landed state MAV_LANDED_STATE_ON_GROUND"),
    (VehicleState((0.0, 2.0, -1.0), IN_AIR), "2.00 m from the first setpoint, more than 1 m"),
    (VehicleState((0.0, 2.0, -1.0)), "2.00 m from the first setpoint"),
])
def test_refusals(short, vehicle, refusal):
    check = judge(short, StreamSettings(), vehicle, 0.0)
    assert not check.passed and refusal in check.refusal


def test_no_landed_state_is_noted(short):
    check = judge(short, StreamSettings(), VehicleState((0.0, 0.0, -1.0)), 0.0)
    assert check.passed and "airborne judged from the position only" in check.notes[0]


def test_takeoff_plans_the_ramp_and_needs_arm_on_the_ground(short):
    ground = VehicleState((0.0, 0.0, 0.0), ON_GROUND, armed=False)
    refused = judge(short, StreamSettings(takeoff=True), ground, 0.0)
    assert "needs --arm" in refused.refusal and not refused.takeoff
    check = judge(short, StreamSettings(takeoff=True, arm=True), ground, 0.0)
    assert check.passed and check.takeoff and check.ramp_s > 1.0
    armed = judge(short, StreamSettings(takeoff=True), VehicleState((0.0, 0.0, 0.0), ON_GROUND, armed=True), 0.0)
    assert armed.passed and armed.ramp_s == pytest.approx(check.ramp_s)
