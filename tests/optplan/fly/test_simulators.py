"""The CasADi simulator against RotorPy's own loop: the same flights, the same verdicts, the same states.

Each case is flown by both (``FlightSettings(simulator=...)``) through :func:`optplan.fly.fly`, the path
``optplan plan --fly`` and ``optplan fly`` take: a shipped plan, drag on, a collision, a trajectory too fast to
follow, a 2-D scene, another vehicle and base model, and seeded random flights among random boxes.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from apf import load_scene, scene_from_dict
from optplan.errors import InputError
from optplan.fly import FlightResult, FlightSettings, FlightStatus, fly
from optplan.fly.simulators import REGISTRY, SimExit
from tests.common import SCENES
from tests.optplan.fly.trajectories import curve, rest_to_rest

pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra: pip install 'optplan[sim]') is not installed")

AGREE_M = 1e-3
"""The issue's figure: tracking errors and clearance within 1 mm of RotorPy's."""


def both(trajectory, scene, vehicle="px4-default", **settings) -> tuple[FlightResult, FlightResult]:
    return tuple(fly(trajectory, scene, vehicle, FlightSettings(simulator=name, **settings))  # type: ignore[return-value]
                 for name in ("casadi", "rotorpy"))


def assert_agree(fast: FlightResult, ref: FlightResult, positions_m: float = AGREE_M) -> None:
    assert (fast.simulator, ref.simulator) == ("casadi", "rotorpy")
    assert fast.status is ref.status, (fast.reason, ref.reason)
    assert fast.exit == ref.exit and fast.collision == ref.collision
    assert fast.rotorpy_collision == ref.rotorpy_collision and fast.limits_exceeded == ref.limits_exceeded
    assert len(fast.t) == len(ref.t)
    np.testing.assert_allclose(fast.t, ref.t, atol=1e-12)
    np.testing.assert_allclose(fast.flown, ref.flown, atol=positions_m)
    for key in ("tracking_error_max_m", "tracking_error_mean_m", "min_clearance_m"):
        assert getattr(fast, key) == pytest.approx(getattr(ref, key), abs=AGREE_M), key
    assert fast.peak_tilt_deg == pytest.approx(ref.peak_tilt_deg, abs=0.05)
    assert fast.peak_thrust == pytest.approx(ref.peak_thrust, abs=1e-3)


@pytest.fixture(scope="module")
def scene3d():
    return load_scene(SCENES / "paper-3d.yaml")


@pytest.fixture(scope="module")
def shipped_plan(scene3d):
    from optplan import plan

    result = plan(scene3d)
    assert result.setpoints is not None, result.reason
    return result.setpoints


def test_a_shipped_plan_flies_the_same_in_both(shipped_plan, scene3d):
    fast, ref = both(shipped_plan, scene3d)
    assert fast.success and fast.exit == SimExit.COMPLETE.value
    assert_agree(fast, ref)
    assert np.abs(fast.flown - ref.flown).max() < 1e-4              # micrometres in fact, not just 1 mm
    assert fast.solve_time_s < ref.solve_time_s


def test_with_drag_both_lag_alike(shipped_plan, scene3d):
    fast, ref = both(shipped_plan, scene3d, aero=True)
    assert fast.status is FlightStatus.POOR_TRACKING             # SE3Control has no integrator against drag
    assert_agree(fast, ref)


def test_a_collision_stops_both_at_the_same_step(scene3d):
    fast, ref = both(rest_to_rest([1.5, 3.5, 1], [5.0, 3.5, 1], 3.0), scene3d)
    assert fast.status is FlightStatus.COLLISION and fast.exit == SimExit.COLLISION.value
    assert fast.t[-1] < 3.0
    assert_agree(fast, ref)


def test_too_fast_to_follow_fails_alike(scene3d):
    fast, ref = both(rest_to_rest([1, 2, 1], [2, 6, 1.5], 0.9), scene3d, settle_time_s=1.0)
    assert not fast.success and {"tilt", "accel_xy"} & set(fast.limits_exceeded)
    # rotors at their limits: RotorPy's RK45 (its tolerance 1e-3) drifts 1.2 mm from the converged flight (ours
    # with 4 or 8 Runge-Kutta steps a control step agree within 12 micrometres); the figures judged stay within 1 mm
    assert_agree(fast, ref, positions_m=3e-3)


def test_a_2d_scene_another_vehicle_and_base_model():
    scene = load_scene(SCENES / "paper-2d.yaml")
    z = scene.altitude
    assert_agree(*both(rest_to_rest([1, 5, z], [2.5, 8, z], 3.0), scene, "intel-aero"))
    assert_agree(*both(curve(2.5), load_scene(SCENES / "paper-3d.yaml"), "px4-default", base_model="crazyflie"))


@pytest.mark.parametrize("seed", [3, 17])
def test_random_flights_among_random_boxes(seed):
    """Scenes and flights neither simulator was built on: boxes, a start and goal, a duration, all seeded."""
    rng = np.random.default_rng(seed)
    boxes = [{"type": "box", "min": [float(x), float(y), 0.0], "max": [float(x) + 1.0, float(y) + 1.0, 3.0]}
             for x, y in rng.uniform(1, 8, size=(4, 2))]
    scene = scene_from_dict({"name": f"random-{seed}", "dimension": 3, "clearance": 0.3,
                             "bounds": {"min": [-2, -2, 0], "max": [12, 12, 5]},
                             "start": [0, 0, 1], "goal": [10, 10, 2], "obstacles": boxes})
    a, b = rng.uniform([0, 0, 0.5], [10, 10, 4], size=(2, 3))
    duration = float(rng.uniform(1.2, 4.0))                      # from easily followed to beyond the vehicle
    traj = rest_to_rest(a, b, duration)
    fast, ref = both(traj, scene, rng.choice(["px4-default", "intel-aero"]), aero=bool(seed % 2))
    assert_agree(fast, ref)


def test_the_simulator_is_named_and_checked():
    assert REGISTRY.names == ("casadi", "rotorpy") and FlightSettings().simulator == "casadi"
    assert FlightSettings(simulator="RotorPy").simulator == "rotorpy"
    with pytest.raises(InputError, match="simulator.*choose one of casadi, rotorpy"):
        FlightSettings(simulator="gazebo")
    assert replace(FlightSettings(), simulator="rotorpy").simulator == "rotorpy"
