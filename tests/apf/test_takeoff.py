"""A start or goal on the ground is a take-off or landing (apf/takeoff.py): on seeded rough terrain, on a box top, on
the floor; refused inside rock, beside a wall, under an overhang; the judge's allowance only in the leg's column."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import apf
from apf.errors import SceneError
from apf.judge import CLIMB_RADIUS_M, Problem, judge_path
from optplan import plan
from tests.apf.test_terrain import ORIGIN, utm_dem

SEEDS = (1, 2, 3, 4, 5, 6)


def rough(seed: int):
    """Rough ground of a few metres: seeded bumps on a gentle slope (metres from the DEM's centre)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(0.2, 0.9, size=(4, 2))
    amp, phase = rng.uniform(0.3, 1.5, size=4), rng.uniform(0, 2 * np.pi, size=4)

    def fn(X, Y):
        return 2.0 + 0.04 * X + sum(a * np.sin(kx * X + ky * Y + p) for a, (kx, ky), p in zip(amp, k, phase,
                                                                                                 strict=True))
    return fn


def terrain_scene(tmp_path, seed: int, *, start_xy=(-8.0, -8.0), goal=(8.0, 9.0, 9.0), dz=0.0, gc=None):
    dem = utm_dem(tmp_path / f"rough-{seed}.tif", rough(seed), rows=44, cols=44)
    terrain = apf.scene_from_dict({"name": "t", "dimension": 3, "bounds": {"min": [-20, -20, -5], "max": [20, 20, 25]},
                                   "start": [0, 0, 20], "goal": [1, 1, 20], "clearance": 1.0,
                                   "origin": {"lat": ORIGIN.lat, "lon": ORIGIN.lon, "alt": 0.0},
                                   "obstacles": [{"type": "terrain", "file": dem.name}]},
                                  source=str(tmp_path / "scene.yaml")).obstacles[0]
    z = float(terrain.height(np.array([start_xy], float))[0]) + dz
    data = {"name": f"rough-{seed}", "dimension": 3, "bounds": {"min": [-20, -20, -5], "max": [20, 20, 25]},
            "start": [*start_xy, round(z, 3)], "goal": list(goal), "clearance": 1.0,
            "origin": {"lat": ORIGIN.lat, "lon": ORIGIN.lon, "alt": 0.0},
            "obstacles": [{"type": "terrain", "file": dem.name}]}
    if gc is not None:
        data["ground_clearance"] = gc
    path = tmp_path / f"rough-{seed}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def box_scene(start, **extra):
    data = {"name": "boxes", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [20, 10, 10]}, "start": start,
            "goal": [18, 5, 3], "clearance": 1.0,
            "obstacles": [{"type": "box", "min": [2, 3, 0], "max": [6, 7, 2]}, *extra.pop("obstacles", [])]}
    return apf.scene_from_dict({**data, **extra})


@pytest.mark.parametrize("seed", SEEDS)
def test_a_start_on_rough_terrain_is_a_take_off(tmp_path, seed):
    scene = apf.load_scene(terrain_scene(tmp_path, seed))
    leg = scene.takeoff_leg
    assert scene.low_start and leg.ground == (0,) and leg.top[2] > scene.start[2]
    assert judge_path(scene, scene.takeoff_point).ok                       # the take-off point keeps every rule
    assert judge_path(scene, np.array([scene.start, scene.takeoff_point])).ok      # the climb is allowed
    just_below = scene.takeoff_point - [0, 0, 0.05]
    assert judge_path(scene, just_below).ok                                # in the column, below the band's rules
    aside = just_below + [CLIMB_RADIUS_M + 0.3, 0, 0]                       # the same height beside the column
    if scene.geometry.ground.distance(aside[None])[0] < 1.0:
        assert not judge_path(scene, aside).ok


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_a_plan_from_rough_ground_climbs_vertically_and_is_flyable(tmp_path, seed):
    result = plan(terrain_scene(tmp_path, seed))
    assert result.success, result.reason
    sp, scene = result.setpoints, result.scene
    np.testing.assert_allclose(sp.position[0], scene.start)
    climb = sp.position[sp.position[:, 2] < scene.takeoff_point[2] - 1e-3]
    first = climb[: np.argmax(np.linalg.norm(climb[:, :2] - scene.start[:2], axis=1) > 1e-6) or len(climb)]
    assert len(first) and np.all(np.linalg.norm(first[:, :2] - scene.start[:2], axis=1) <= CLIMB_RADIUS_M)
    assert judge_path(scene, sp.position).ok


def test_a_start_closer_to_the_terrain_than_the_ground_clearance_takes_off(tmp_path):
    """The issue's case: 2.5 m above the ground with ground_clearance 3 m passed the check and failed to plan with a
    bounds message; it is now a take-off to 3 m above the ground."""
    scene = apf.load_scene(terrain_scene(tmp_path, 7, dz=2.5, gc=3.0))
    assert scene.low_start and scene.geometry.ground.distance(scene.takeoff_point[None])[0] >= 3.0 - 1e-4
    result = plan(scene, smoother=None)
    assert result.success, result.reason


def test_a_start_on_a_box_top_and_on_the_floor():
    top = box_scene([4, 5, 2])                      # on the box
    assert top.low_start and top.takeoff_leg.ground == (0,)
    np.testing.assert_allclose(top.takeoff_point, [4, 5, 3.1], atol=2e-4)   # the clearance (and a tenth) above
    floor = box_scene([10, 5, 0])                   # on the floor: up to the band (floor + ground clearance)
    assert floor.low_start and floor.takeoff_leg.ground == ()
    np.testing.assert_array_equal(floor.takeoff_point, [10, 5, 1])
    assert plan(top, smoother=None).success


@pytest.mark.parametrize("start, words", [
    ([4, 5, 1.5], r"inside obstacles\[0\]"),                         # inside the box
    ([6.5, 5, 0], "beside it"),                                      # on the floor, 0.5 m from the box's side
    ([10, 5, 0], r"climb out of it comes 0.500 m from obstacles\[1\]"),  # under an overhang
])
def test_a_start_that_cannot_take_off_is_refused_saying_what_is_in_the_way(start, words):
    roof = [{"type": "box", "min": [9, 4, 1.5], "max": [11, 6, 3]}] if "climb" in words else []
    with pytest.raises(SceneError, match=words):
        box_scene(start, obstacles=roof)


def test_a_start_deep_in_the_ground_is_refused(tmp_path):
    with pytest.raises(SceneError, match=r"inside obstacles\[0\] \(terrain\)"):
        apf.load_scene(terrain_scene(tmp_path, 1, dz=-0.5))


def test_the_allowance_is_the_column_only():
    scene = box_scene([4, 5, 2])
    assert judge_path(scene, np.array([[4, 5, 2], [4, 5, 3], [8, 5, 3]])).ok
    broken = judge_path(scene, np.array([[4, 5, 2], [4.9, 5, 2.5], [8, 5, 3]]))     # leaves the column low
    assert not broken.ok and broken.problem is Problem.CLEARANCE
    entered = judge_path(scene, np.array([[4, 5, 2], [4, 5, 1.9], [4, 5, 3], [8, 5, 3]]))  # into the box
    assert not entered.ok
