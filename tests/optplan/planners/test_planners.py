"""Contract tests of the planners: every planner on the shipped scenes, traps, enclosed goals, random scenes."""

from __future__ import annotations

import numpy as np
import pytest

import apf
from optplan.errors import InputError
from optplan.planners import (
    AutoSettings,
    MIPSettings,
    PlannerResult,
    PlannerStatus,
    SearchSettings,
    SZSettings,
    plan_path,
    planner_names,
)
from optplan.planners.api import CONTENDERS
from tests.common import ROTORPY_WORLDS, SCENES, SHIPPED_SCENES, rotorpy_scene

PAPER = ["paper-2d", "paper-3d", "paper-3d-blocked"]
BUDGET_S = 10.0  # generous wall-time bound per run (no pytest-timeout here)


def check_contract(scene: apf.Scene, r: PlannerResult) -> None:
    """What every result must satisfy, success or not."""
    assert isinstance(r.status, PlannerStatus)
    assert r.path.ndim == 2 and r.path.shape[1] == scene.dimension and len(r.path) >= 1
    assert np.array_equal(r.path[0], scene.start)
    assert r.solve_time_s < BUDGET_S and r.build_time_s >= 0
    exact = scene.geometry.path_clearance(r.path) if scene.obstacles else np.inf
    assert r.min_clearance_m == pytest.approx(exact)
    if r.success:
        assert np.array_equal(r.path[-1], scene.goal)
        assert exact >= scene.clearance                       # no tolerance
        assert apf.inside_bounds(r.path, scene.bounds_min, scene.bounds_max)
    assert r.success == (r.status == "ok")


@pytest.mark.parametrize("name", PAPER)
@pytest.mark.parametrize("planner", ["sz", "mip"])
def test_paper_scenes_both_planners_converge(name, planner):
    scene = apf.load_scene(SCENES / f"{name}.yaml")
    r = plan_path(scene, planner)
    check_contract(scene, r)
    assert r.success, (r.status.value, r.extras)
    assert r.method == planner and r.planner == planner
    assert r.iterations > 0 and r.field_evaluations > 0


def test_auto_on_every_shipped_scene(shipped_scene_path):
    scene = apf.load_scene(shipped_scene_path)
    r = plan_path(scene)
    check_contract(scene, r)
    assert r.success, (r.status.value, r.extras)
    assert r.planner == "auto" and r.method in ("sz", "mip", "search")
    wins = [a for a in r.extras["attempts"] if a["length_m"] is not None]
    # attempts are measured after the shortening's greedy part; those within CONTENDERS of the shortest are
    # shortened in full and the shortest of them kept, never longer than the shortest attempt
    least = min(a["length_m"] for a in wins)
    assert r.method in {a["method"] for a in wins if a["length_m"] <= CONTENDERS * least + 1e-9}
    assert apf.path_length(r.path) <= least + 1e-4


@pytest.mark.parametrize("world", ROTORPY_WORLDS, ids=lambda p: p.stem)
def test_auto_on_rotorpy_worlds(world):
    scene = rotorpy_scene(world)
    r = plan_path(scene, "auto")
    check_contract(scene, r)
    assert r.success, (r.status.value, r.extras)


@pytest.mark.parametrize("name", ["trap-2d", "trap-3d"])
def test_traps_defeat_gradient_planners_but_not_auto(name):
    scene = apf.load_scene(SCENES / f"{name}.yaml")
    sz = apf.SafeZone.from_scene(scene)
    for planner in ("sz", "mip"):
        r = plan_path(scene, planner, safe_zone=sz)
        check_contract(scene, r)
        assert not r.success and r.status.value != "ok"
        assert r.extras["detail"]
    r = plan_path(scene, "auto", safe_zone=sz)
    check_contract(scene, r)
    assert r.success and r.method == "search"
    assert [a["status"] for a in r.extras["attempts"]][:2] != ["ok", "ok"]


def _enclosed_goal_scene() -> apf.Scene:
    walls = [([5.0, 3.0], [5.3, 7.0]), ([8.7, 3.0], [9.0, 7.0]), ([5.0, 3.0], [9.0, 3.3]), ([5.0, 6.7], [9.0, 7.0])]
    return apf.scene_from_dict({"dimension": 2, "bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 5],
                                "goal": [7, 5], "clearance": 0.3,
                                "obstacles": [{"type": "box", "min": lo, "max": hi} for lo, hi in walls]})


@pytest.mark.parametrize("planner", planner_names())
def test_enclosed_goal_ends_with_a_status(planner):
    scene = _enclosed_goal_scene()
    r = plan_path(scene, planner)
    check_contract(scene, r)
    assert not r.success
    if planner in ("search", "auto"):
        assert r.status is PlannerStatus.UNREACHABLE
        assert r.status.value.startswith("goal unreachable")


def test_errors():
    scene = apf.load_scene(SCENES / "paper-2d.yaml")
    with pytest.raises(InputError, match="unknown planner"):
        plan_path(scene, "rrt")
    with pytest.raises(InputError, match="SZSettings"):
        plan_path(scene, "sz", MIPSettings())
    with pytest.raises(InputError, match="clearance"):
        plan_path(scene, "sz", safe_zone=apf.SafeZone.from_scene(scene, clearance=0.1))
    with pytest.raises(InputError, match="order"):
        plan_path(scene, "auto", AutoSettings(order=("sz", "rrt")))


def test_no_success_for_a_colliding_path():
    # a huge step and no repair: the safe-zone walk cuts corners; whatever it returns must be judged exactly
    scene = apf.load_scene(SCENES / "paper-3d-blocked.yaml")
    r = plan_path(scene, "sz", SZSettings(step_m=1.5, max_repair_rounds=0, connect_radius_m=20.0))
    check_contract(scene, r)
    if r.success:
        assert r.min_clearance_m >= scene.clearance
    else:
        assert r.status is not PlannerStatus.OK


def test_sz_walks_a_long_hop_over_terrain():
    """The 1.8 km hop of hills-3arcsec: the walk's lengths grow with the hop (1,000 steps instead of 9,000 of
    0.2 m) and it slides over the ridge instead of following it sideways; the exact judge passes the path."""
    scene = apf.load_scene(SCENES / "hills-3arcsec.yaml")
    sz = apf.SafeZone.from_scene(scene)
    r = plan_path(scene, "sz", safe_zone=sz)
    check_contract(scene, r)
    assert r.success and r.iterations < SZSettings().max_iterations / 2


def test_sz_stops_at_once_when_its_budget_cannot_cover_the_distance_left():
    """A 500 m hop of 2,500 steps on a 30 ms budget: after 10 steps the walk knows it cannot reach the goal in time
    (at least the steps left, at its pace so far) and stops then, saying so, instead of walking out the budget."""
    scene = apf.scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [510, 20, 10]}, "start": [5, 10, 5],
                                 "goal": [505, 10, 5], "clearance": 0.3,
                                 "obstacles": [{"type": "box", "min": [100, 0, 0], "max": [101, 2, 10]}]})
    r = plan_path(scene, "sz", SZSettings(time_limit_s=0.03, steps_per_hop=None), shorten=None)
    assert r.status is PlannerStatus.TIME_LIMIT and r.iterations == 10, (r.status, r.extras)
    assert "would take at least" in r.extras["detail"]
    assert plan_path(scene, "sz", SZSettings(time_limit_s=10.0, steps_per_hop=None), shorten=None).success


def test_sz_short_hops_are_walked_as_set():
    """Hops up to steps_per_hop * step_m (200 m) are not scaled, and box walls keep the leave rule: the same walk
    as without either change."""
    for name in ("paper-3d", "pylons"):
        scene = apf.load_scene(SCENES / f"{name}.yaml")
        sz = apf.SafeZone.from_scene(scene)
        a = plan_path(scene, "sz", safe_zone=sz)
        b = plan_path(scene, "sz", SZSettings(steps_per_hop=None, wall_tilt_deg=90.0), safe_zone=sz)
        assert a.status is b.status and np.array_equal(a.path, b.path)


def test_settings_are_frozen():
    s = SearchSettings()
    with pytest.raises(AttributeError):
        s.resolution_m = 1.0  # type: ignore[misc]
    assert AutoSettings().sz is not None and SHIPPED_SCENES


def test_obstacle_free_scene():
    scene = apf.scene_from_dict({"dimension": 3, "bounds": {"min": [0, 0, 0], "max": [4, 4, 4]},
                                 "start": [1, 1, 1], "goal": [3, 3, 3], "clearance": 0.2, "obstacles": []})
    for planner in planner_names():
        r = plan_path(scene, planner)
        check_contract(scene, r)
        assert r.success and r.length_m == pytest.approx(np.sqrt(12))


@pytest.mark.parametrize("cls, key, value", [
    (SZSettings, "step_m", 0.0), (SZSettings, "wall_tilt_deg", 120.0), (SZSettings, "max_iterations", 0),
    (SZSettings, "follow_boundary", "yes"), (SZSettings, "steps_per_hop", 0), (SZSettings, "time_limit_s", -1.0),
    (SZSettings, "no_progress_m", float("nan")), (MIPSettings, "n_points", 2), (MIPSettings, "max_points", 10),
    (MIPSettings, "ring_radius_m", -0.5), (MIPSettings, "bounds_margin_m", -0.1), (MIPSettings, "shortcut", 1),
    (MIPSettings, "line_search_steps", 1.5)])
def test_sz_and_mip_settings_are_checked_at_construction(cls, key, value):
    with pytest.raises(InputError, match=f"{cls.__name__}: {key}"):
        cls(**{key: value})


def test_a_path_too_close_to_the_ground_is_called_so_not_out_of_bounds():
    """A path inside the bounds that dips below the flight band is a ground failure (it was reported as leaving the
    workspace bounds); one that leaves the bounds is still that."""
    from optplan.planners import Effort, finish

    scene = apf.scene_from_dict({"name": "g", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 10]},
                                 "start": [1, 1, 3], "goal": [9, 9, 3], "clearance": 1.0})
    effort = Effort(0, 0, 0.0, 0.0)
    low = finish(scene, np.array([[1, 1, 3], [5, 5, 0.5], [9, 9, 3]]), PlannerStatus.OK, planner="x", method="x",
                 effort=effort)
    assert low.status is PlannerStatus.GROUND and "ground" in low.status.value
    out = finish(scene, np.array([[1, 1, 3], [5, 12, 3], [9, 9, 3]]), PlannerStatus.OK, planner="x", method="x",
                 effort=effort)
    assert out.status is PlannerStatus.OUT_OF_BOUNDS
