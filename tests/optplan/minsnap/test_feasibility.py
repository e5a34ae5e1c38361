"""Differential flatness against hand-computed cases, and the dense check's verdicts."""

from __future__ import annotations

import math

import numpy as np
import pytest

import apf
from optplan.errors import InputError
from optplan.minsnap import check_feasibility, flat_outputs
from optplan.trajectory import Trajectory
from optplan.vehicle import GRAVITY, load_vehicle

SCENE = apf.scene_from_dict({"dimension": 3, "bounds": {"min": [-50, -50, 0], "max": [50, 50, 50]},
                             "start": [0, 0, 1], "goal": [1, 0, 1], "clearance": 0.3,
                             "obstacles": [{"type": "box", "min": [5, 5, 0], "max": [6, 6, 3]}]})


def _quadratic(acc, T=2.0, p0=(0.0, 0.0, 1.0)):
    """x(t) = p0 + acc t^2 / 2 on one segment, written in normalised time."""
    c = np.zeros((1, 3, 8))
    c[0, :, 0] = p0
    c[0, :, 2] = 0.5 * np.asarray(acc) * T ** 2
    return Trajectory([T], c)


def test_hover():
    tr = _quadratic([0, 0, 0])
    rep = check_feasibility(tr, SCENE, load_vehicle("px4-default"))
    assert rep.feasible and rep.violations == ()
    assert rep.min_thrust == pytest.approx(0.5) and rep.max_thrust == pytest.approx(0.5)
    assert rep.max_tilt_deg == pytest.approx(0.0, abs=1e-9) and rep.max_body_rate_deg == pytest.approx(0.0)


def test_constant_horizontal_acceleration_of_g():
    f = flat_outputs(np.array([[GRAVITY, 0, 0]]), np.zeros((1, 3)), 0.5)
    assert f["thrust"][0] == pytest.approx(0.5 * math.sqrt(2))
    assert f["tilt_deg"][0] == pytest.approx(45.0)
    tr = _quadratic([3.0, 4.0, 0.0], T=1.0)           # |a_xy| = 5: exactly the px4 limit
    rep = check_feasibility(tr, SCENE, load_vehicle("px4-default"))
    assert rep.max_accel_xy_mps2 == pytest.approx(5.0)
    assert rep.max_tilt_deg == pytest.approx(math.degrees(math.atan2(5.0, GRAVITY)))
    assert rep.max_thrust == pytest.approx(0.5 * math.hypot(5.0, GRAVITY) / GRAVITY)
    rep2 = check_feasibility(tr, SCENE, load_vehicle("intel-aero"))   # 2.5 m/s^2, 25 deg
    assert not rep2.feasible and any(v.startswith("horizontal acceleration") for v in rep2.violations)


def test_free_fall_breaks_min_thrust_and_climb_breaks_up_limits():
    rep = check_feasibility(_quadratic([0, 0, -GRAVITY], T=0.3, p0=(0, 0, 2)), SCENE, load_vehicle(None))
    assert rep.min_thrust == pytest.approx(0.0, abs=1e-9) and any("thrust" in v for v in rep.violations)
    rep = check_feasibility(_quadratic([0, 0, 5.0], T=1.0), SCENE, load_vehicle(None))
    assert any(v.startswith("upward acceleration") for v in rep.violations)
    assert any(v.startswith("climb speed") for v in rep.violations)


def test_body_rate_of_a_jerk():
    """Hover with horizontal jerk j: body rate |j| / g (rad/s)."""
    f = flat_outputs(np.zeros((1, 3)), np.array([[2.0, 0, 0]]), 0.5)
    assert f["body_rate_deg"][0] == pytest.approx(math.degrees(2.0 / GRAVITY))


def test_collision_is_reported_with_exact_geometry():
    c = np.zeros((1, 3, 8))
    c[0, :, 0] = [0, 5.5, 1]
    c[0, 0, 1] = 10.0                                # straight through the box at x 5..6
    rep = check_feasibility(Trajectory([20.0], c), SCENE, load_vehicle(None))
    assert rep.min_clearance_m < 0 and rep.violations[0].startswith("clearance")
    with pytest.raises(InputError):
        check_feasibility(Trajectory([20.0], c), SCENE, load_vehicle(None), dt=0.0)


def test_body_rate_when_tilted():
    """Constant horizontal acceleration a = (3, 0, 0): thrust f = (3, 0, g), z_b = f / |f|. Jerk along z_b only
    changes the thrust magnitude (no roll/pitch rate); jerk perpendicular to z_b turns it at |j_perp| / |f|."""
    a = np.array([[3.0, 0.0, 0.0]])
    f = np.array([3.0, 0.0, GRAVITY])
    fn = math.hypot(3.0, GRAVITY)
    zb = f / fn
    along = flat_outputs(a, 2.0 * zb[None], 0.5)
    assert along["body_rate_deg"][0] == pytest.approx(0.0, abs=1e-12)
    assert along["tilt_deg"][0] == pytest.approx(math.degrees(math.atan2(3.0, GRAVITY)))
    in_plane = np.array([-GRAVITY, 0.0, 3.0]) / fn          # unit, perpendicular to z_b in the x-z plane
    for j_perp in (2.0 * in_plane, np.array([0.0, 1.5, 0.0])):
        rate = flat_outputs(a, j_perp[None], 0.5)["body_rate_deg"][0]
        assert rate == pytest.approx(math.degrees(np.linalg.norm(j_perp) / fn))
        # a component along z_b on top changes nothing
        mixed = flat_outputs(a, (j_perp + 4.0 * zb)[None], 0.5)["body_rate_deg"][0]
        assert mixed == pytest.approx(rate)
    # the hover value |j| / g would be wrong here: the tilted thrust is larger than g
    assert math.degrees(2.0 / fn) < math.degrees(2.0 / GRAVITY)


def test_first_bounds_exit_time_and_axis():
    """x(t) = t from x = 40 for 20 s: the bounds end at x = 50, left just after t = 10 s."""
    c = np.zeros((1, 3, 8))
    c[0, :, 0] = [40.0, 0.0, 1.0]
    c[0, 0, 1] = 20.0
    rep = check_feasibility(Trajectory([20.0], c), SCENE, load_vehicle(None), dt=0.01)
    assert not rep.inside_bounds and not rep.feasible
    assert 10.0 < rep.bounds_exit_t_s <= 10.0 + 0.01 + 1e-9
    assert rep.violations[0].startswith("leaves the workspace bounds at t=10.01 s (x 50.01")
    inside = check_feasibility(_quadratic([0, 0, 0]), SCENE, load_vehicle(None))
    assert inside.inside_bounds and inside.bounds_exit_t_s is None


def test_summary_has_the_pipeline_figures():
    import json

    rep = check_feasibility(_quadratic([3.0, 4.0, 0.0], T=1.0), SCENE, load_vehicle("intel-aero"))
    s = rep.summary()
    assert s == {"duration_s": 1.0, "max_speed_mps": pytest.approx(5.0), "max_accel_mps2": pytest.approx(5.0),
                 "min_clearance_m": rep.min_clearance_m, "feasible": False, "violations": list(rep.violations)}
    assert s["violations"] and json.loads(json.dumps(s))["violations"] == s["violations"]
