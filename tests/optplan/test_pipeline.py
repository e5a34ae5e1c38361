"""The whole pipeline on every shipped scene: contract files, exact clearance, limits, failure paths."""

import csv
import dataclasses
import json

import numpy as np
import pytest

from apf import load_scene, scene_from_dict
from optplan import plan
from optplan.cli import main
from optplan.errors import InputError
from optplan.minsnap import check_feasibility
from optplan.outputs import write_outputs
from optplan.pipeline import PlanStatus
from optplan.trajectory import Trajectory
from optplan.vehicle import load_vehicle
from tests.common import SCENES

SETPOINT_COLUMNS = ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "yaw", "yaw_rate"]


def read_csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_plan_writes_the_contract(shipped_scene_path, tmp_path):
    out = tmp_path / "out"
    assert main(["plan", str(shipped_scene_path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    scene = load_scene(shipped_scene_path)
    assert summary["success"] is True and summary["status"] == "ok" and summary["scene"] == scene.name
    for key in ("planner", "smoother", "minsnap", "total"):
        assert summary["timings_s"][key] >= 0
    assert summary["path"]["min_clearance_m"] >= scene.clearance - 1e-6
    assert summary["trajectory"]["feasible"] is True
    assert summary["trajectory"]["min_clearance_m"] >= scene.clearance - 1e-6
    for name in ("path.csv", "smoothed.csv", "trajectory.json", "setpoints.csv", "plot.png", "preview.html"):
        assert (out / name).exists(), name
    from tests.optplan.preview.test_preview import assert_same_stops, assert_self_contained, page_parts

    html = (out / "preview.html").read_text()
    assert_self_contained(html)
    assert page_parts(html)[2]["t"][-1] == pytest.approx(summary["setpoints"]["duration_s"], abs=0.01)
    assert main(["view", str(out)]) == 0               # the same page, read back from the folder
    assert_same_stops(page_parts((out / "preview.html").read_text())[2], page_parts(html)[2])
    header, sp = read_csv(out / "setpoints.csv")
    assert header == SETPOINT_COLUMNS
    traj = Trajectory.load(out / "trajectory.json")
    # at the rate, the last sample exactly at the end of the trajectory
    assert np.isclose(sp[-1, 0], traj.duration) and np.allclose(np.diff(sp[:-1, 0]), 1 / 50, atol=1e-6)
    assert 0 < sp[-1, 0] - sp[-2, 0] < 2 / 50
    np.testing.assert_allclose(sp[:, 1:4], traj.evaluate(sp[:, 0]), atol=1e-6)
    # exact geometry on what will be flown, independent of what the summary says
    flown = sp[:, 1:1 + scene.dimension]
    assert scene.geometry.path_clearance(flown) >= scene.clearance - 1e-6
    if scene.dimension == 2:
        assert np.allclose(sp[:, 3], scene.altitude)
    header, path = read_csv(out / "path.csv")
    assert header == ["x", "y", "z"] and np.allclose(path[0, :scene.dimension], scene.start)


def test_library_result_is_judged_by_geometry_and_limits():
    scene = load_scene(SCENES / "paper-3d-blocked.yaml")
    result = plan(scene)
    assert result.success and result.status is PlanStatus.OK
    report = check_feasibility(result.minsnap.trajectory, scene, result.vehicle)
    assert report.feasible and report.min_clearance_m >= scene.clearance - 1e-6
    assert result.summary()["timings_s"]["total"] >= result.summary()["timings_s"]["planner"]


def test_enclosed_goal_fails_cleanly_and_writes_no_setpoints(tmp_path, caplog):
    scene = scene_from_dict({
        "name": "enclosed", "dimension": 2, "bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 1],
        "goal": [5, 5], "clearance": 0.2,
        "obstacles": [{"min": [3, 3], "max": [7, 3.5]}, {"min": [3, 6.5], "max": [7, 7]},
                      {"min": [3, 3], "max": [3.5, 7]}, {"min": [6.5, 3], "max": [7, 7]}]})
    result = plan(scene)
    assert not result.success and result.status is PlanStatus.NO_PATH and result.setpoints is None
    out = tmp_path / "enclosed"
    # a stale plan in the same folder must not survive a failed one
    out.mkdir()
    (out / "setpoints.csv").write_text("stale\n")
    (out / "summary.json").write_text(json.dumps({"success": True, "outputs": ["setpoints.csv", "summary.json"]}))
    write_outputs(result, out, plot=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is False and summary["status"] == PlanStatus.NO_PATH.value
    assert not (out / "setpoints.csv").exists() and not (out / "trajectory.json").exists()
    assert "holds an earlier plan: replacing it" in caplog.text and "removing" in caplog.text


def test_cli_failed_plan_exits_1(tmp_path):
    bad = tmp_path / "enclosed.yaml"
    bad.write_text("dimension: 2\nbounds: {min: [0, 0], max: [10, 10]}\nstart: [1, 1]\ngoal: [5, 5]\n"
                   "clearance: 0.2\nobstacles:\n  - {min: [3, 3], max: [7, 3.5]}\n  - {min: [3, 6.5], max: [7, 7]}\n"
                   "  - {min: [3, 3], max: [3.5, 7]}\n  - {min: [6.5, 3], max: [7, 7]}\n")
    assert main(["plan", str(bad), "--out", str(tmp_path / "o"), "--no-plot"]) == 1
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["success"] is False
    assert not (tmp_path / "o" / "setpoints.csv").exists()


def test_no_minsnap_and_no_smooth(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), "--no-minsnap", "--no-smooth",
                 "--json", "--no-plot"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["success"] and "trajectory" not in summary and "smoothed" not in summary
    assert (out / "path.csv").exists() and not (out / "setpoints.csv").exists()


def test_bad_options_exit_2(tmp_path):
    scene = str(SCENES / "paper-2d.yaml")
    assert main(["plan", scene, "--out", str(tmp_path), "--rate", "0"]) == 2
    assert main(["plan", scene, "--out", str(tmp_path), "--vehicle", "no-such-drone"]) == 2
    with pytest.raises(InputError):
        plan(load_scene(scene), colour="red")


def test_plan_with_flight(tmp_path):
    pytest.importorskip("rotorpy", reason="the sim extra (RotorPy) is not installed")
    out = tmp_path / "o"
    assert main(["plan", str(SCENES / "rotorpy-double-pillar.yaml"), "--out", str(out), "--fly"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    flight = summary["flight"]
    for key in ("exit", "collision", "tracking_error_mean_m", "tracking_error_max_m", "min_clearance_m"):
        assert key in flight
    assert flight["collision"] is False and flight["tracking_error_mean_m"] < 0.10
    assert (out / "flight.png").exists() and summary["timings_s"]["flight"] > 0


def test_a_failing_plot_does_not_lose_the_plan(tmp_path, monkeypatch):
    import optplan.plots

    def broken(*args, **kwargs):
        raise RuntimeError("no fonts")

    monkeypatch.setattr(optplan.plots, "plot_plan", broken)
    result = plan(load_scene(SCENES / "paper-2d.yaml"))
    write_outputs(result, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] and "no fonts" in summary["plot_error"]
    assert (tmp_path / "setpoints.csv").exists() and not (tmp_path / "plot.png").exists()


def test_summary_names_the_planner_that_made_the_path():
    summary = plan(load_scene(SCENES / "paper-3d-blocked.yaml"), minsnap=None).summary()
    assert summary["planner_requested"] == "auto" and summary["planner"] in ("sz", "mip", "search")
    assert summary["scene_file"].endswith("paper-3d-blocked.yaml")


def test_scene_vehicle_file_is_found_beside_the_scene(tmp_path):
    import yaml

    (tmp_path / "drone.yaml").write_text(yaml.safe_dump({
        "name": "my-drone", "mass": 1.2, "hover_thrust": 0.45, "max_speed_xy": 2.0, "max_speed_up": 1.0,
        "max_speed_down": 0.8, "max_accel_xy": 2.0, "max_accel_up": 1.5, "max_accel_down": 1.0, "max_jerk": 4.0,
        "max_tilt_deg": 20.0, "max_yaw_rate_deg": 60.0, "max_body_rate_deg": 90.0}))
    data = yaml.safe_load((SCENES / "paper-2d.yaml").read_text())
    data["vehicle"] = "drone.yaml"
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(data))
    result = plan(load_scene(tmp_path / "scene.yaml"))
    assert result.success and result.vehicle.name == "my-drone"
    assert result.summary()["trajectory"]["max_speed_mps"] <= 2.0 + 1e-6    # its limit, not px4-default's 12


@pytest.mark.parametrize("extra, words", [
    (["--rate", "nan"], "--rate"), (["--rate", "inf"], "--rate"), (["--points", "2"], "--points"),
    (["--qp-solver", "FOO"], "--qp-solver"), (["--smoother-solver", "magic"], "--smoother-solver"),
    (["--look-at", "1,2,3"], "--look-at"), (["--yaw", "look-at"], "--look-at"),
])
def test_bad_plan_options_are_refused_before_planning(tmp_path, capsys, extra, words):
    out = tmp_path / "o"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), *extra]) == 2
    assert words in capsys.readouterr().err and not out.exists()


def test_solvers_command(capsys):
    assert main(["solvers", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert "ipopt" in found["smoother"]["available"] and found["minsnap"]["default"] in found["minsnap"]["available"]


def test_plan_without_obstacles(tmp_path, capsys):
    scene = tmp_path / "open.yaml"
    scene.write_text("dimension: 3\nbounds: {min: [0, 0, 0], max: [10, 10, 5]}\nstart: [1, 1, 1]\n"
                     "goal: [9, 8, 2]\nclearance: 0.3\nobstacles: []\n")
    assert main(["plan", str(scene), "--out", str(tmp_path / "o"), "--no-plot"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["success"] and summary["smoothed"]["status"] == "ok"
    assert "no obstacles" in capsys.readouterr().err


def test_a_failed_minimum_snap_tries_the_other_ways_and_says_so(tmp_path, capsys, monkeypatch):
    """trap-3d's unsmoothed path (an earlier grid search's, handed over by every planner here) with one feasibility
    iteration and the trapezoid allocation: minimum snap leaves the bounds, so plan() tries again with more
    waypoints; every attempt goes into the reason, summary.json and the console, and nothing that could be flown
    is written."""
    import dataclasses

    import optplan.pipeline
    from optplan.minsnap import MinsnapSettings
    from tests.optplan.minsnap.test_solve import TRAP_3D_PATH

    real = optplan.pipeline.plan_path
    monkeypatch.setattr(optplan.pipeline, "plan_path",
                        lambda *args, **kwargs: dataclasses.replace(real(*args, **kwargs), path=TRAP_3D_PATH))
    r = plan(load_scene("scenes/trap-3d.yaml"), smoother=None,
             minsnap=MinsnapSettings(allocation="trapezoid", max_iterations=1))
    assert r.status is PlanStatus.NO_TRAJECTORY and r.setpoints is None
    whats = [a.what for a in r.minsnap_attempts]
    assert whats[:2] == ["planner's path", "planner's path, more waypoints"]
    assert all(a.status != "ok" for a in r.minsnap_attempts)
    assert all(w in r.reason for w in whats) and "leaves the workspace bounds" in r.reason
    summary = r.summary()
    assert [a["what"] for a in summary["trajectory"]["attempts"]] == whats
    files = write_outputs(r, tmp_path / "out", plot=False)
    assert {f.name for f in files} == {"summary.json", "path.csv", "preview.html"}      # nothing flyable
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["trajectory"]["attempts"][0]["reasons"]


def test_rotorpy_grid_forest_low_start_gives_a_feasible_trajectory_above_the_ground():
    """Issue 12's case: on RotorPy's grid_forest.json from 0.6 m up, minimum snap once put waypoints on the floor
    and every QP solver failed. Now: one feasible trajectory, every waypoint at least the ground clearance up."""
    scene = load_scene(SCENES / "rotorpy" / "grid_forest.json", start=[1.11, 0.30, 0.60], goal=[3.39, 6.20, 0.60],
                       clearance=0.3)
    for vehicle in ("px4-default", "intel-aero"):
        r = plan(scene, vehicle=vehicle)
        assert r.status is PlanStatus.OK, (vehicle, r.reason)
        assert r.minsnap.feasibility.feasible and r.minsnap_attempts[0].status == "ok"
        assert r.minsnap.waypoints[:, 2].min() >= scene.flight_bounds_min[2] - 1e-9
        assert r.minsnap.feasibility.min_clearance_m >= scene.clearance


def test_cli_limit_usage_trades_time_for_margin(tmp_path, capsys):
    """`optplan plan --limit-usage F`: a smaller fraction flies longer and keeps every peak under F of its limit;
    a value outside (0, 1] exits 2 naming the option."""
    durations = {}
    for f in ("0.6", "1"):
        out = tmp_path / f
        assert main(["plan", "scenes/paper-3d.yaml", "--out", str(out), "--limit-usage", f, "--no-plot"]) == 0
        durations[f] = json.loads((out / "summary.json").read_text())["trajectory"]["duration_s"]
    assert durations["0.6"] > 1.1 * durations["1"]
    traj = Trajectory.load(tmp_path / "0.6" / "trajectory.json")
    rep = check_feasibility(traj, load_scene("scenes/paper-3d.yaml"), load_vehicle("px4-default"))
    assert rep.feasible and max(rep.ratios[k] for k in ("speed_xy", "accel_xy", "jerk")) <= 0.6 * 1.02
    capsys.readouterr()
    assert main(["plan", "scenes/paper-3d.yaml", "--out", str(tmp_path / "bad"), "--limit-usage", "1.5"]) == 2
    assert "--limit-usage" in capsys.readouterr().err


def test_cli_free_knots_fly_faster_through_the_same_waypoints(tmp_path, capsys):
    """`optplan plan --free-knots N`: the written trajectory is faster, feasible and passes the same waypoints;
    a value outside 1..8 exits 2 naming the option."""
    runs = {}
    for n in ("1", "2"):
        out = tmp_path / n
        assert main(["plan", "scenes/paper-2d.yaml", "--out", str(out), "--free-knots", n, "--no-plot",
                     "--no-preview"]) == 0
        runs[n] = Trajectory.load(out / "trajectory.json")
    assert runs["2"].duration < 0.99 * runs["1"].duration and runs["2"].n_segments == 2 * runs["1"].n_segments
    np.testing.assert_allclose(runs["2"].evaluate(runs["2"].times[::2]), runs["1"].evaluate(runs["1"].times),
                               atol=1e-6)
    rep = check_feasibility(runs["2"], load_scene("scenes/paper-2d.yaml"), load_vehicle("px4-default"))
    assert rep.feasible
    capsys.readouterr()
    assert main(["plan", "scenes/paper-2d.yaml", "--out", str(tmp_path / "bad"), "--free-knots", "9"]) == 2
    assert "--free-knots" in capsys.readouterr().err


def test_plan_carries_the_planner_settings():
    """``PlanSettings.planner`` carries the planner's settings to the planner (issue 17), a name stands for its
    defaults, and what is neither is refused at construction."""
    from optplan.pipeline import PlanSettings
    from optplan.planners import AutoSettings, SearchSettings
    from optplan.smoother import SmootherSettings

    scene = load_scene(SCENES / "paper-3d-blocked.yaml")
    fine = plan(scene, PlanSettings(planner=SearchSettings(first_nodes=1024, refine_rounds=0), smoother=None,
                                    minsnap=None))
    assert fine.planner.method == "search" and fine.planner.extras["nodes"] == 1024
    assert fine.settings.planner_name == "search"
    coarse = plan(scene, planner="search", smoother=None, minsnap=None)
    assert coarse.planner.extras["nodes"] < 1024 and coarse.settings.planner == SearchSettings()
    assert PlanSettings().planner == AutoSettings() and PlanSettings().planner_name == "auto"
    with pytest.raises(InputError, match="planner.*expected a planner name or settings"):
        PlanSettings(planner=SmootherSettings())


def test_plan_shortens_the_planners_path_unless_told_not_to():
    """``PlanSettings.shorten``: the planner's path shortened by default, its own path with ``None`` (the paper's
    methods as published, issue 35); a value of another type refused at construction."""
    from optplan.pipeline import PlanSettings
    from optplan.planners import ShortenSettings, SZSettings, plan_path

    scene = load_scene(SCENES / "paper-2d.yaml")
    walk = SZSettings(follow_boundary=False)
    raw = plan(scene, PlanSettings(planner=walk, shorten=None, minsnap=None))
    short = plan(scene, PlanSettings(planner=walk, minsnap=None))
    assert raw.success and short.success
    np.testing.assert_array_equal(raw.planner.path, plan_path(scene, "sz", walk, shorten=None).path)
    assert short.planner.length_m < raw.planner.length_m - 0.5 and PlanSettings().shorten == ShortenSettings()
    with pytest.raises(InputError, match="shorten.*expected ShortenSettings or None"):
        PlanSettings(shorten=0.5)


# -- issue 28, item 11: write_outputs judges what it would let be flown, again -----------------------------------

@pytest.fixture(scope="module")
def paper_3d_result():
    result = plan(load_scene(SCENES / "paper-3d.yaml"))
    assert result.success
    return result


def _moved(result, offset):
    sp = result.setpoints
    return dataclasses.replace(result, setpoints=dataclasses.replace(sp, position=sp.position + offset))


def _retimed(result, k):
    return dataclasses.replace(result, minsnap=dataclasses.replace(
        result.minsnap, trajectory=result.minsnap.trajectory.time_scaled(k)))


def _other_trajectory(result, shift):
    tr = result.minsnap.trajectory
    coeffs = np.array(tr.coeffs, dtype=float)
    coeffs[..., 0] += shift          # the constant term of every piece, on every axis: the path moved
    return dataclasses.replace(result, minsnap=dataclasses.replace(result.minsnap, trajectory=Trajectory(
        tr.durations, coeffs)))


def _mutations(result):
    rng = np.random.default_rng(28)
    cases = {"setpoints 10 m up (out of the bounds)": _moved(result, [0.0, 0.0, 10.0]),
             "setpoints into the first box": _moved(result, np.array([3.5, 3.5, 1.5]) - result.setpoints.position),
             "no trajectory": dataclasses.replace(result, minsnap=dataclasses.replace(result.minsnap,
                                                                                      trajectory=None))}
    for k in rng.uniform(0.3, 3.0, 6):
        cases[f"trajectory retimed x{k:.2f}"] = _retimed(result, float(k))
    for _ in range(6):
        offset = rng.normal(size=3) * rng.choice([0.01, 0.1, 1.0])
        cases[f"setpoints moved by {np.round(offset, 3).tolist()}"] = _moved(result, offset)
        cases[f"trajectory moved by {np.round(offset, 3).tolist()}"] = _other_trajectory(result, 0.02 + abs(
            float(offset[0])))
    return cases


def test_write_outputs_refuses_a_result_changed_after_plan(paper_3d_result, tmp_path):
    from optplan.errors import OptplanError

    folder = tmp_path / "out"
    write_outputs(paper_3d_result, folder, plot=False)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    for what, mutated in _mutations(paper_3d_result).items():
        with pytest.raises(OptplanError):
            write_outputs(mutated, folder, plot=False)
            pytest.fail(f"wrote a success folder from a result with its {what}")
        assert {p.name: p.read_bytes() for p in folder.iterdir()} == before, what     # the earlier plan, whole
        fresh = tmp_path / "fresh"
        with pytest.raises(OptplanError):
            write_outputs(mutated, fresh, plot=False)
        assert not list(fresh.iterdir()), what                                        # nothing at all


def test_a_result_whose_vehicle_was_changed_is_written_but_not_sent(paper_3d_result, tmp_path, capsys):
    looser = dataclasses.replace(paper_3d_result.vehicle, max_speed_xy=30.0)
    write_outputs(dataclasses.replace(paper_3d_result, vehicle=looser), tmp_path / "v", plot=False)
    assert main(["export", str(tmp_path / "v"), "--out", str(tmp_path / "x.csv")]) == 2
    assert "vehicle = 'px4-default': is not the vehicle profile the plan was made for" in capsys.readouterr().err
