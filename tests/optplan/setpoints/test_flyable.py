"""The flight check's workspace rule is the judge's: bounds, then the ground with the take-off and landing columns."""

import numpy as np

from apf import scene_from_dict
from optplan.setpoints.flyable import scene_violation

SCENE = scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [10, 10, 4]}, "start": [1, 1, 0.05],
                         "goal": [9, 9, 1.5], "clearance": 0.3, "ground_clearance": 1.0})


def test_low_flight_outside_the_columns_is_refused_and_the_climb_is_not():
    climb = np.array([[1, 1, 0.05], [1, 1, 0.5], [1.2, 1, 1.0], [5, 5, 1.5], [9, 9, 1.5]])
    assert scene_violation(climb, SCENE) is None
    along = np.array([[1, 1, 0.05], [3, 1, 0.1], [3, 1, 1.5], [9, 9, 1.5]])          # skims the floor
    k, why = scene_violation(along, SCENE)
    assert k == 0 and "flies lower than 1.0 m above the floor" in why and "climb column of the start" in why
    k, why = scene_violation(np.array([[1, 1, 0.05], [1, 1, 1.5], [9, 9, 1.5], [9, 12, 1.5]]), SCENE)
    assert k == 3 and "outside the scene" in why and "bounds" in why


def test_a_takeoff_ramp_along_the_floor_is_refused_with_where_to_place_the_vehicle():
    from optplan.setpoints import sample_setpoints
    from optplan.setpoints.preflight import ramp_refusal, takeoff_ramp
    from tests.optplan.setpoints.helpers import rest_to_rest

    sp = sample_setpoints(rest_to_rest([[1, 1, 0.05], [1, 1, 1.5], [9, 9, 1.5]], [3.0, 8.0]), 50.0)
    near = takeoff_ramp([1.2, 1.0, 0.0], sp)                          # 0.2 m from the start: in its column
    assert ramp_refusal(near, SCENE) == ""
    far = takeoff_ramp([4.0, 1.0, 0.0], sp)                           # 3 m along the floor at 5 cm
    assert "too close to the ground" in ramp_refusal(far, SCENE) and "place the vehicle at the start" in \
        ramp_refusal(far, SCENE)
