"""Issue 28, item 5: the mission's end is checked like its legs. PX4's return to launch climbs at the last waypoint
to RTL_RETURN_ALT (60 m by default), flies home at it and descends; a landing descends at the last waypoint. A goal
under a roof with the default end is refused; a climb beyond the scene's bounds cannot be checked and is refused
with what would help; ``--rtl-alt`` says what the vehicle is set to, and the mission says it must be set."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from optplan.cli import main
from optplan.errors import InputError
from optplan.setpoints import sample_setpoints, write_qgc_plan, write_wpl
from optplan.setpoints.mission import (
    MissionEndError,
    MissionOptions,
    check_mission_end,
    rtl_return_altitude,
)
from tests.optplan.setpoints.helpers import rest_to_rest

HOME = ["--home", "47.3977,8.5456,488"]


def scene_file(tmp_path, boxes=(), top=6.0, name="room", dimension=3, extra=""):
    lines = [f"name: {name}", f"dimension: {dimension}"]
    if dimension == 3:
        lines += [f"bounds: {{min: [0, 0, 0], max: [40, 40, {top}]}}", "start: [1, 1, 1.5]", "goal: [30, 30, 1.5]"]
    else:
        lines += ["bounds: {min: [0, 0], max: [40, 40]}", "start: [1, 1]", "goal: [30, 30]", "altitude: 1.5"]
    lines += ["clearance: 0.4", extra, "obstacles:"] + [f"  - {{type: box, min: {list(map(float, lo))}, "
                                                        f"max: {list(map(float, hi))}}}" for lo, hi in boxes]
    if not boxes:
        lines[-1] = "obstacles: []"
    path = tmp_path / f"{name}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def trajectory_file(tmp_path, points, speed=1.5):
    pts = np.asarray(points, dtype=float)
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    durations = [max(3.0, 2.1875 * float(d) / speed) for d in lengths]
    path = tmp_path / "t.json"
    rest_to_rest(pts, durations).save(path)
    return str(path)


def export(tmp_path, traj, scene, *extra, fmt="plan"):
    out = tmp_path / f"m.{fmt}"
    rc = main(["export", traj, "--scene", scene, "--format", fmt, "--out", str(out), *HOME, *extra])
    return rc, out


# -- the case: a goal under a roof ----------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", ["plan", "wpl"])
def test_a_goal_under_a_roof_with_the_default_end_is_refused(tmp_path, capsys, fmt):
    scene = scene_file(tmp_path, [((27, 27, 3.0), (33, 33, 3.5))])
    traj = trajectory_file(tmp_path, [[1, 1, 1.5], [30, 30, 1.5]])
    rc, out = export(tmp_path, traj, scene, fmt=fmt)
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists(), err
    assert "the mission's end (return to launch with RTL_RETURN_ALT = 60 m) climbs at the last waypoint" in err
    assert "from z = 2.60 m up" in err and "inside an obstacle" in err and "give --end land" in err
    rc, out = export(tmp_path, traj, scene, "--end", "land", fmt=fmt)
    assert rc == 0 and out.is_file()
    assert "straight down from z = 1.50 m to the ground at z = 0.00 m" in capsys.readouterr().out


@pytest.mark.parametrize("seed", range(16))
def test_any_roof_over_the_end_is_refused_and_a_landing_below_it_is_not(tmp_path, capsys, seed):
    """Seeded roofs (thin or thick, wide or barely wider than the clearance, low or high) over seeded last
    waypoints, near home or far from it: the return to launch is always refused, the landing under them passes."""
    rng = np.random.default_rng(seed)
    goal = np.array([rng.uniform(3, 37), rng.uniform(3, 37), rng.uniform(1.0, 2.5)])
    if rng.random() < 0.3:                              # within NAV_ACC_RAD of home: PX4 climbs twice the distance
        goal[:2] = [1.0 + rng.uniform(2.5, 6.0), 1.0 + rng.uniform(2.5, 6.0)]
    half = rng.uniform(0.05, 3.0, size=2)
    bottom = goal[2] + rng.uniform(0.45, 2.5)
    low = [float(v) for v in (*(goal[:2] - half), bottom)]
    high = [float(v) for v in (*(goal[:2] + half), min(bottom + rng.uniform(0.05, 1.0), 7.9))]
    scene = scene_file(tmp_path, [(low, high)], top=8.0)
    traj = trajectory_file(tmp_path, [[1, 1, 1.5], goal])
    rc, out = export(tmp_path, traj, scene)
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists() and "the mission's end (return to launch" in err, err
    rc, out = export(tmp_path, traj, scene, "--end", "land")
    assert rc == 0 and out.is_file(), capsys.readouterr().err


# -- what cannot be checked -------------------------------------------------------------------------------------------

def test_a_climb_beyond_the_bounds_is_refused_and_says_what_would_help(tmp_path, capsys):
    scene = scene_file(tmp_path, top=30.0)
    far = trajectory_file(tmp_path, [[1, 1, 1.5], [30, 30, 1.5]])                  # 41 m from home
    rc, out = export(tmp_path, far, scene)
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert "climbs at the last waypoint to 60.0 m above home, above the scene 'room''s bounds (z up to 30 m)" in err
    assert "cannot be checked against the scene" in err and "--rtl-alt M with M at most 30.0 m" in err
    rc, out = export(tmp_path, far, scene, "--rtl-alt", "25")
    printed = capsys.readouterr().out
    assert rc == 0 and "climbs at the last waypoint to 25.00 m above home, flies 41.0 m straight home" in printed
    assert "set RTL_RETURN_ALT = 25 on the vehicle before flying: a mission cannot set it" in printed
    assert json.loads(out.read_text())["optplan"]["vehicle_parameters"] == {"RTL_RETURN_ALT": 25.0}
    rc, _ = export(tmp_path, far, scene, "--rtl-alt", "10")     # PX4 returns at 2 NAV_ACC_RAD = 20 m at least
    assert rc == 0 and "to 20.00 m above home" in capsys.readouterr().out


def test_in_a_low_room_only_a_landing_helps(tmp_path, capsys):
    scene = scene_file(tmp_path, top=6.0)
    near = trajectory_file(tmp_path, [[1, 1, 1.5], [6, 5, 1.5]])                   # 6.4 m from home: 12.8 m
    for extra in ([], ["--rtl-alt", "5"]):
        rc, _ = export(tmp_path, near, scene, *extra)
        err = capsys.readouterr().err
        assert rc == 2 and "climbs at the last waypoint to 12.8 m above home" in err
        assert "PX4 returns at least 12.8 m above it whatever RTL_RETURN_ALT" in err and "--rtl-alt M" not in err


def test_the_way_home_at_the_return_altitude_is_checked(tmp_path, capsys):
    """A tower between the last waypoint and home, taller than the return altitude: refused on the way home."""
    scene = scene_file(tmp_path, [((14, 14, 0), (17, 17, 26))], top=30.0)
    traj = trajectory_file(tmp_path, [[1, 1, 1.5], [1, 30, 1.5], [30, 30, 1.5]])
    rc, out = export(tmp_path, traj, scene, "--rtl-alt", "25")
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists() and "flies straight home and descends, and on the way" in err, err
    assert export(tmp_path, traj, scene, "--rtl-alt", "27")[0] == 0        # over the tower with the clearance


def test_a_landing_onto_a_box_is_refused(tmp_path, capsys):
    scene = scene_file(tmp_path, [((20, 20, 0), (24, 24, 2))], top=8.0)
    traj = trajectory_file(tmp_path, [[1, 1, 3.0], [22, 22, 3.0]])
    rc, out = export(tmp_path, traj, scene, "--end", "land")
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert "the mission's end (land at the last waypoint) descends from [22.0, 22.0, 3.0] m" in err
    assert "goes into an obstacle" in err


def test_a_2d_scene_describes_only_its_altitude(tmp_path, capsys):
    scene = scene_file(tmp_path, [((20, 5), (23, 8))], dimension=2)
    far = trajectory_file(tmp_path, [[1, 1, 1.5], [30, 30, 1.5]])
    rc, _ = export(tmp_path, far, scene)
    err = capsys.readouterr().err
    assert rc == 2 and "above the 2-D scene 'room''s altitude 1.5 m, the only height it describes" in err
    assert export(tmp_path, far, scene, "--end", "land")[0] == 0
    near = trajectory_file(tmp_path, [[1, 1, 1.5], [1.6, 1.0, 1.5]])               # 0.6 m: PX4 returns at 1.5 m
    rc, _ = export(tmp_path, near, scene)
    assert rc == 0 and "flies 0.6 m straight home" in capsys.readouterr().out


# -- the model and the options ---------------------------------------------------------------------------------------

@pytest.mark.parametrize(("distance", "altitude", "return_alt", "expected"), [
    (0.0, 1.5, 60.0, 1.5), (3.0, 1.5, 60.0, 6.0), (10.0, 1.5, 60.0, 20.0), (10.5, 1.5, 60.0, 60.0),
    (40.0, 80.0, 60.0, 80.0), (40.0, 1.5, 5.0, 20.0), (40.0, 1.5, 35.0, 35.0), (2.0, 30.0, 60.0, 30.0),
])
def test_the_return_altitude_is_pxs(distance, altitude, return_alt, expected):
    assert rtl_return_altitude(distance, altitude, return_alt) == pytest.approx(expected)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -1.0, 150.5, True, "60"])
def test_a_bad_rtl_alt_is_refused(value):
    with pytest.raises(InputError, match="rtl_alt_m"):
        MissionOptions(rtl_alt_m=value)


def test_rtl_alt_needs_a_return_to_launch(tmp_path, capsys):
    with pytest.raises(InputError, match="only used with end rtl"):
        MissionOptions(end="land", rtl_alt_m=30.0)
    scene = scene_file(tmp_path, top=30.0)
    traj = trajectory_file(tmp_path, [[1, 1, 1.5], [30, 30, 1.5]])
    for extra, fmt in ((["--rtl-alt", "20"], "csv"), (["--rtl-alt", "20", "--end", "land"], "plan"),
                       (["--rtl-alt", "nan"], "plan")):
        assert export(tmp_path, traj, scene, *extra, fmt=fmt)[0] == 2
        assert "--rtl-alt" in capsys.readouterr().err


@pytest.mark.parametrize("writer", [write_qgc_plan, write_wpl])
def test_every_writer_checks_the_end(tmp_path, writer):
    """The writers themselves check the end when given the scene (the survey's mission.plan included)."""
    from apf import load_scene

    scene = load_scene(scene_file(tmp_path, [((27, 27, 3.0), (33, 33, 3.5))]))
    sp = sample_setpoints(rest_to_rest([[1, 1, 1.5], [30, 30, 1.5]], [30.0]), 10.0)
    with pytest.raises(MissionEndError, match="return to launch"):
        writer(sp, tmp_path / "m", (47.0, 8.0, 400.0), scene=scene)
    assert not (tmp_path / "m").exists()
    writer(sp, tmp_path / "m", (47.0, 8.0, 400.0), scene=scene, options=MissionOptions(end="land"))
    home_again = sample_setpoints(rest_to_rest([[1, 1, 1.5], [5, 1, 1.5], [1, 1, 1.5]], [6.0, 6.0]), 10.0)
    check = check_mission_end(home_again.position, scene)         # a survey's end: back where it took off
    assert "the last waypoint is home" in check.summary and math.isclose(check.path[-1][2], 1.5)
