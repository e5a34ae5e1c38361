"""Issue 13, acceptance: no path, smoothed path, trajectory or setpoint below ``ground_clearance`` above the floor,
except in the climb column of a low start and the descent column of a low goal, on random box scenes planned with
:func:`optplan.plan` as a user does."""

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import apf
from apf.judge import CLIMB_RADIUS_M, TOLERANCE_M
from optplan import plan
from optplan.pipeline import PlanStatus

CLEARANCE = 0.3


@st.composite
def low_scenes(draw):
    """A 10 x 8 x 4 m box scene: 1-3 boxes standing on the floor in the middle, the start on the left and the goal
    on the right, each on the ground (z = 0.05 m) or in the air, ``ground_clearance`` in [clearance, 2 m]."""
    gc = draw(st.floats(CLEARANCE, 2.0))
    boxes = []
    for _ in range(draw(st.integers(1, 3))):
        cx, cy = draw(st.floats(3.0, 7.0)), draw(st.floats(1.0, 7.0))
        sx, sy, h = draw(st.floats(0.5, 2.0)), draw(st.floats(0.5, 2.0)), draw(st.floats(0.5, 3.5))
        boxes.append({"type": "box", "min": [cx - sx / 2, cy - sy / 2, 0.0], "max": [cx + sx / 2, cy + sy / 2, h]})

    def endpoint(x_lo, x_hi):
        z = 0.05 if draw(st.booleans()) else draw(st.floats(gc + 0.05, 3.5))
        return [draw(st.floats(x_lo, x_hi)), draw(st.floats(0.5, 7.5)), z]

    data = {"bounds": {"min": [0, 0, 0], "max": [10, 8, 4]}, "start": endpoint(0.5, 1.5),
            "goal": endpoint(8.5, 9.5), "clearance": CLEARANCE, "ground_clearance": gc, "obstacles": boxes}
    try:
        return apf.scene_from_dict(data)
    except apf.SceneError:
        assume(False)


def _in_columns(scene, p):
    """Points ``p`` (n, 3) in the climb column of a low start or the descent column of a low goal."""
    inside = np.zeros(len(p), dtype=bool)
    for c, low in ((scene.start, scene.low_start), (scene.goal, scene.low_goal)):
        if low:
            inside |= (np.linalg.norm(p[:, :2] - c[:2], axis=1) <= CLIMB_RADIUS_M + TOLERANCE_M) \
                & (p[:, 2] >= c[2] - TOLERANCE_M)
    return inside


def _floor_hugging(start, goal, gc, boxes):
    return apf.scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [10, 8, 4]}, "start": start, "goal": goal,
                                "clearance": CLEARANCE, "ground_clearance": gc,
                                "obstacles": [{"type": "box", "min": lo, "max": hi} for lo, hi in boxes]})


FLOOR_HUGGING = [    # hypothesis found these: a low start and a low goal, the path on the band's floor between them
    _floor_hugging([0.765625, 4.28125, 0.05], [8.6875, 1.546875, 0.05], 0.3,
                   [([3.0, 2.5, 0.0], [3.5, 3.25, 1.0]), ([2.203125, 1.453125, 0.0], [3.796875, 3.421875, 2.0])]),
    _floor_hugging([0.75379138, 4.27943216, 0.05], [8.66103157, 1.54651934, 0.05], 0.3017,
                   [([2.75, 2.5387728, 0.0], [3.25, 3.27929721, 3.41731332]),
                    ([2.20321411, 2.93278385, 0.0], [3.79678589, 3.90184279, 1.92816757])])]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(low_scenes())
def test_every_stage_keeps_the_ground_clearance_but_for_the_take_off_and_landing(scene):
    _every_stage_keeps_the_ground_clearance(scene)


def test_a_path_on_the_band_floor_gives_a_trajectory_above_it():
    """minimum snap raises the path off the band's floor by its bounds margin: the trajectory no longer dips
    micrometres below the floor between the QP's samples (the plan was refused as unsafe, nothing written)."""
    for scene in FLOOR_HUGGING:
        r = _every_stage_keeps_the_ground_clearance(scene)
        assert r.success and "raised to 0.05 m above the flight band's floor" in r.minsnap.extras["reasons"][0]


def _every_stage_keeps_the_ground_clearance(scene):
    r = plan(scene)
    assert r.status is not PlanStatus.UNSAFE, r.reason         # no stage hands on what the judge refuses
    if not r.success:
        return r
    tr = r.minsnap.trajectory
    stages = {"path": r.planner.path, "smoothed": r.smoother.path, "final": r.final_path,
              "trajectory": tr.evaluate(np.linspace(0.0, tr.duration, max(int(tr.duration / 0.005), 2))),
              "setpoints": r.setpoints.position}
    band = scene.flight_bounds_min[2]
    assert band == scene.bounds_min[2] + scene.ground_clearance
    for name, p in stages.items():
        verdict = apf.judge_path(scene, p)
        assert verdict.ok, (name, verdict.detail)
        low = p[:, 2] < band - TOLERANCE_M                          # the direct test, point by point
        assert np.all(_in_columns(scene, p)[low]), (name, p[low & ~_in_columns(scene, p)][:3])
        assert p[:, 2].min() >= min(scene.start[2], scene.goal[2], band) - TOLERANCE_M, name
    for name in ("path", "smoothed"):                               # the legs are vertical, the rest in the band
        p = stages[name]
        up, down = scene.leg_indices(p)
        assert p[up:down + 1, 2].min() >= band - TOLERANCE_M, name
        assert up == int(scene.low_start) and down == len(p) - 1 - int(scene.low_goal), name
    return r
