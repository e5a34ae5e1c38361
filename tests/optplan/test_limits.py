"""The vehicle's limits, one table (issue 31, item 2): every limit of a profile is in it once, and the setpoints
check, minimum snap's dense check and the flight's report read the same quantities, bounds, labels and tolerance."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from apf.scene import scene_from_dict
from optplan.limits import LIMITS, Motion, applicable, limit
from optplan.minsnap import check_feasibility
from optplan.setpoints import SetpointLimitError, check_setpoints, sample_setpoints
from optplan.vehicle import VehicleProfile, load_vehicle
from tests.optplan.setpoints.helpers import dogleg

PX4 = load_vehicle("px4-default")
_OPEN = scene_from_dict({"dimension": 3, "bounds": {"min": [-50, -50, 0], "max": [50, 50, 20]},
                         "start": [0, 0, 1], "goal": [1, 0, 1], "clearance": 0.1, "obstacles": []})


def test_every_limit_of_a_profile_is_in_the_table_once():
    limit_fields = [f.name for f in dataclasses.fields(VehicleProfile) if f.name.startswith(("max_", "min_"))]
    numbered = SimpleNamespace(**{name: 1.0 + k for k, name in enumerate(limit_fields)})   # each bound apart
    bounds = sorted(lim.bound(numbered) for lim in LIMITS)
    assert bounds == [1.0 + k for k in range(len(limit_fields))]
    assert len({lim.key for lim in LIMITS}) == len(LIMITS) and limit("tilt").label == "tilt"


@pytest.mark.parametrize(("field", "value", "label"), [
    ("max_body_rate_deg", 1.0, "body rate"), ("max_thrust", 0.51, "thrust"), ("min_thrust", 0.499, "thrust"),
    ("max_tilt_deg", 5.0, "tilt"), ("max_accel_xy", 1.0, "horizontal acceleration"), ("max_jerk", 1.0, "jerk")])
def test_setpoints_and_the_dense_check_break_the_same_limit_by_the_same_name(field, value, label):
    """The thrust and the body rate are checked on setpoints too (once only in minimum snap's dense check)."""
    tight = dataclasses.replace(PX4, **{field: value})
    trajectory = dogleg()
    with pytest.raises(SetpointLimitError, match=label) as err:
        check_setpoints(sample_setpoints(trajectory, 50.0), tight)
    assert err.value.limit == pytest.approx(value) and err.value.lower == field.startswith("min_")
    report = check_feasibility(trajectory, _OPEN, tight)
    assert not report.feasible and any(v.startswith(f"{label} ") for v in report.violations), report.violations
    check_setpoints(sample_setpoints(trajectory, 50.0), PX4)


def test_a_lower_bound_counts_from_below():
    lim = limit("thrust_min")
    values = np.array([0.5, 0.2, 0.05])
    assert lim.broken(values, 0.12).tolist() == [False, False, True] and lim.worst(values) == 2
    assert lim.ratio(0.06, 0.12) == pytest.approx(2.0) and "<" in lim.sentence(0.05, 0.12, 1.0)
    assert "falls below" in str(SetpointLimitError(1.0, "thrust", 0.05, 0.12, "", lower=True))


def test_the_yaw_rate_is_checked_only_where_a_yaw_is_flown():
    still = np.zeros((3, 3))
    assert "yaw_rate" not in {lim.key for lim in applicable(Motion(still, still, still, 0.5))}
    assert limit("yaw_rate").value(Motion(still, still, still, 0.5, np.radians([0.0, 10.0, -20.0]))).max() == \
        pytest.approx(20.0)
