"""``optplan survey`` as a user runs it (README): the sea cliff and the box wall of ``scenes/``, every acceptance
point checked again from the output folder with the judge and the camera model, every refusal through the command
line."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import yaml

import apf
from optplan import InputError, survey, write_survey
from optplan.cli import main
from optplan.photogrammetry import CAMERAS, SurveyStatus, compute_coverage, survey_spec
from optplan.photogrammetry.target import build_target
from optplan.px4 import commands as cmd
from optplan.px4 import load_plan, read_params_file, replay_mission
from optplan.px4.replay import ReplaySettings
from optplan.setpoints.limits import check_setpoints
from optplan.setpoints.mission import Home
from optplan.setpoints.writers import read_setpoints_csv
from optplan.vehicle import load_vehicle
from tests.common import SCENES

CLIFF = SCENES / "sea-cliff-survey.yaml"
WALL = SCENES / "wall-survey.yaml"


def _photos(folder):
    with open(folder / "photos.csv") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def cliff_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cliff") / "out"
    code = main(["survey", str(CLIFF), "--out", str(out)])
    return code, out


def check_folder(out, scene_path, vehicle="px4-default"):
    """Every acceptance point, from the folder's own files."""
    scene = apf.load_scene(scene_path)
    summary = json.loads((out / "summary.json").read_text())
    s = summary["survey"]
    assert summary["success"] and summary["status"] == "ok" and s["status"] == "ok"
    sp = read_setpoints_csv(out / "setpoints.csv")
    ph = _photos(out)
    cam = CAMERAS[scene.survey.get("camera", "sony-a6000-16mm")]
    # every photo on the trajectory: within 0.3 m of the setpoints at its time, the camera's heading the setpoints'
    # less the gimbal's yaw (convergent views: +-convergence_deg, alternating between lanes)
    at = np.column_stack([np.interp(ph["t"], sp.t, sp.position[:, i]) for i in range(3)])
    P = np.column_stack([ph["x"], ph["y"], ph["z"]])
    assert np.linalg.norm(at - P, axis=1).max() <= 0.3
    np.testing.assert_allclose(ph["yaw"], np.interp(ph["t"], sp.t, sp.yaw) - np.radians(ph["gimbal_yaw_deg"]),
                               atol=1e-6)
    lanes = s["lanes"]
    assert set(np.abs(ph["gimbal_yaw_deg"])) == {lanes["convergence_deg"]}
    # intervals, coverage and blur recomputed from the photos
    assert np.diff(ph["t"]).min() >= cam.min_trigger_interval_s
    target = build_target(survey_spec(scene.survey, str(scene_path)).target, scene)
    cov = compute_coverage(target, (P, ph["yaw"], ph["pitch"]), cam, scene.survey["gsd_cm"] / 100, scene)
    assert cov.fraction >= 0.95 and cov.fraction == pytest.approx(s["coverage"])
    assert cov.worst_gsd_m <= scene.survey["gsd_cm"] / 100
    speed = np.linalg.norm(np.column_stack([np.interp(ph["t"], sp.t, sp.velocity[:, i]) for i in range(3)]), axis=1)
    blur = speed * cam.shutter_s / cov.photo_gsd_m
    assert np.nanmax(blur) <= 0.5
    # the whole flight keeps the clearance (exact, to the terrain or box) and every vehicle limit
    judged = apf.judge_path(scene, sp.position)
    assert judged.ok, judged
    check_setpoints(sp, load_vehicle(vehicle))
    # mission.plan, read back as QGroundControl reads it: take-off first, gimbal control before the first pitch, a
    # photo per station, the lane speed on the lanes, a landing last
    plan = load_plan(out / "mission.plan")
    commands = [it.command for it in plan.items]
    assert commands[0] == cmd.NAV_TAKEOFF and commands[-1] == cmd.NAV_LAND
    assert commands.index(cmd.DO_GIMBAL_MANAGER_CONFIGURE) < commands.index(cmd.DO_GIMBAL_MANAGER_PITCHYAW)
    assert commands.count(cmd.DO_GIMBAL_MANAGER_PITCHYAW) == s["lanes"]["count"]
    assert [it.params[1] for it in plan.items if it.command == cmd.DO_GIMBAL_MANAGER_PITCHYAW] == lanes[
        "gimbal_yaw_deg"]
    assert commands.count(cmd.DO_DIGICAM_CONTROL) == len(P) == s["photos"]
    speeds = [it.params[1] for it in plan.items if it.command == cmd.DO_CHANGE_SPEED]
    assert speeds.count(pytest.approx(s["lanes"]["speed_mps"], abs=1e-3)) == s["lanes"]["count"]
    assert min(speeds) == pytest.approx(s["lanes"]["speed_mps"], abs=1e-3) and max(speeds) > 2 * min(speeds)
    # ... and flown as PX4's mission logic flies it, with vehicle.params set: every photo where photos.csv says
    params = read_params_file(out / "vehicle.params")
    assert params["TRIG_MODE"] > 0 and params["MNT_MODE_IN"] >= 0
    flown = replay_mission(plan, Home.of_scene(scene), ReplaySettings(
        {k: params[k] for k in ("TRIG_MODE", "TRIG_INTERFACE", "MNT_MODE_IN")}, camera_trigger=cam.trigger,
        min_trigger_interval_s=cam.min_trigger_interval_s))
    assert flown.refused is None and not flown.events
    assert len(flown.shots) == len(P) and np.linalg.norm(flown.shots - P, axis=1).max() <= 1.0
    np.testing.assert_array_equal(flown.shot_pitch_deg, ph["pitch"])
    np.testing.assert_allclose(flown.shot_yaw, ph["yaw"], atol=1e-6)        # the camera's heading, gimbal yaw in
    replayed = compute_coverage(target, (flown.shots, flown.shot_yaw, flown.shot_pitch_deg), cam,
                                scene.survey["gsd_cm"] / 100, scene)
    assert replayed.fraction >= cov.fraction - 0.01
    assert s["mission"]["replay"]["coverage"] == pytest.approx(replayed.fraction)
    # photos.csv's latitude and longitude are its ENU positions through the origin, to 1 cm
    back = Home.of_scene(scene).enu(ph["lat"], ph["lon"], ph["alt_ellipsoid_m"])
    assert np.linalg.norm(back - P, axis=1).max() < 0.01
    assert {p.name for p in out.iterdir()} >= {"photos.csv", "mission.plan", "vehicle.params", "survey.png",
                                               "setpoints.csv", "trajectory.json", "summary.json", "plot.png",
                                               "geo.txt", "reference.csv", "gcp.csv", "mission.kmz"}
    return summary


def test_the_sea_cliff_survey_meets_every_acceptance_point(cliff_run):
    code, out = cliff_run
    assert code == 0
    summary = check_folder(out, CLIFF)
    s = summary["survey"]
    assert s["pitches_deg"] == [0, -30] and s["target"]["area_m2"] > 1800      # 60 m x 30 m of face and more
    assert s["max_blur_px"] <= 0.5 and s["flight_time_s"] > s["duration_s"]
    assert summary["setpoints"]["yaw"]["mode"] == "fixed"
    # the transits fly at the vehicle's speed, the lanes at the lane speed
    sp = read_setpoints_csv(out / "setpoints.csv")
    speed = np.linalg.norm(sp.velocity, axis=1)
    ph = _photos(out)
    lane_speed = s["lanes"]["speed_mps"]
    assert speed[sp.t < ph["t"][0] - 10].max() > 3 * lane_speed
    lanes = (sp.t > ph["t"][0]) & (sp.t < ph["t"][-1])
    assert np.linalg.norm(sp.velocity[lanes, :2], axis=1).max() <= lane_speed * 1.001
    assert np.abs(sp.velocity[lanes, 2]).max() <= lane_speed * 1.001


def test_the_lanes_follow_the_face(cliff_run):
    # the face is wavy with a gully: the horizontal lanes are not straight lines in plan view
    _, out = cliff_run
    ph = _photos(out)
    lanes = np.round(ph["z"])
    ys = [np.ptp(ph["y"][lanes == z]) for z in np.unique(lanes) if (lanes == z).sum() >= 5]
    assert max(ys) > 2.0


def test_a_box_wall_survey_from_python(tmp_path):
    result = survey(WALL)
    assert result.success, result.reason
    assert result.photos is not None and len(result.photos) >= 6
    assert result.coverage.fraction >= 0.95
    write_survey(result, tmp_path / "out")
    check_folder(tmp_path / "out", WALL)


def _refused(tmp_path, capsys, change=None, args=(), status=None):
    data = yaml.safe_load(WALL.read_text())
    for k, v in (change or {}).items():
        data[k] = v
    path = tmp_path / "wall.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(["survey", str(path), "--out", str(out), *args]) == 1
    err = capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["success"] and summary["status"] == status.value and "Traceback" not in err
    assert not {"setpoints.csv", "photos.csv", "mission.plan", "trajectory.json", "mission.kmz"} & {
        p.name for p in out.iterdir()}
    return summary["reason"]


def test_refused_when_the_gsd_needs_the_camera_inside_the_clearance(tmp_path, capsys):
    reason = _refused(tmp_path, capsys, args=["--gsd", "0.05"], status=SurveyStatus.GSD_UNREACHABLE)
    assert "best GSD reachable is 0.06 cm/px" in reason


def test_refused_when_the_face_is_too_big_for_the_bounds(tmp_path, capsys):
    assert "outside the bounds" in _refused(tmp_path, capsys, args=["--gsd", "2"], status=SurveyStatus.OUT_OF_BOUNDS)


def test_refused_when_an_obstacle_blocks_a_lane(tmp_path, capsys):
    fence = {"type": "box", "min": [3.0, -38, 0], "max": [3.2, 9, 25]}   # along the camera's axis, through a lane
    wall = yaml.safe_load(WALL.read_text())["obstacles"]
    assert "closer than the clearance" in _refused(tmp_path, capsys, {"obstacles": wall + [fence]},
                                                   status=SurveyStatus.LANE_BLOCKED)


def test_refused_when_an_obstacle_hides_part_of_the_face(tmp_path, capsys):
    pillar = {"type": "box", "min": [-3, 5, 0], "max": [3, 7, 12]}           # 3 m in front of the wall
    wall = yaml.safe_load(WALL.read_text())["obstacles"]
    reason = _refused(tmp_path, capsys, {"obstacles": wall + [pillar]}, status=SurveyStatus.COVERAGE_SHORT)
    assert "occlusion" in reason and "< 0.95" in reason


def test_refused_when_the_shutter_is_too_slow(tmp_path, capsys):
    cam = {**CAMERAS["sony-a6000-16mm"].summary(), "shutter_s": 0.5}
    data = yaml.safe_load(WALL.read_text())
    reason = _refused(tmp_path, capsys, {"survey": {**data["survey"], "camera": cam}}, status=SurveyStatus.PHOTO_LIMITS)
    assert "use a shutter of at most" in reason


def test_refused_when_no_transit_reaches_the_lanes(tmp_path, capsys):
    data = yaml.safe_load(WALL.read_text())
    room = [{"type": "box", "min": lo, "max": hi} for lo, hi in (
        ([-3, -38, 0], [3, -37, 12]), ([-3, -33, 0], [3, -32, 12]), ([-4, -38, 0], [-3, -32, 12]),
        ([3, -38, 0], [4, -32, 12]), ([-4, -38, 12], [4, -32, 13]))]
    reason = _refused(tmp_path, capsys, {"start": [0, -35, 5], "obstacles": data["obstacles"] + room},
                      status=SurveyStatus.NO_TRANSIT)
    assert "transit to lane 0" in reason


def test_a_region_without_a_face_is_bad_input(tmp_path, capsys):
    data = yaml.safe_load(CLIFF.read_text())
    data["obstacles"][0]["file"] = str(SCENES / "sea-cliff.tif")
    data["survey"]["target"] = {"region": [[-60, -100], [0, -100], [0, -60]], "z": [0, 10]}   # the beach
    path = tmp_path / "beach.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["survey", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "no surface steeper than 40" in capsys.readouterr().err


def _small_wall(tmp_path):
    """A 6 m x 3 m box face, one pass, a 1/2000 s shutter: a survey of a minute, flown in about 20 s."""
    pytest.importorskip("rotorpy")
    data = yaml.safe_load(WALL.read_text())
    data.update(bounds={"min": [-20, -20, 0], "max": [20, 20, 15]}, start=[0, 0, 2.5],
                obstacles=[{"type": "box", "min": [-3, 10, 0], "max": [3, 11, 4]}])
    cam = {**CAMERAS["sony-a6000-16mm"].summary(), "shutter_s": 0.0005}
    data["survey"] = {"target": {"polygon": [[-3, 10, 1], [3, 10, 1], [3, 10, 4], [-3, 10, 4]]}, "gsd_cm": 0.3,
                      "pitches_deg": [0], "camera": cam}
    path = tmp_path / "small-wall.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_fly_reports_the_photos_as_flown(tmp_path):
    out = tmp_path / "out"
    assert main(["survey", str(_small_wall(tmp_path)), "--out", str(out), "--fly"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    flown = summary["survey"]["flown"]
    assert summary["flight"]["success"] and flown["coverage"] >= 0.95
    assert 0 <= flown["max_photo_offset_m"] <= summary["flight"]["tracking_bound_m"]
    assert (out / "flight.png").exists() and math.isfinite(flown["mean_photo_offset_m"])


def test_a_flight_beyond_the_tracking_bound_fails_the_survey(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["survey", str(_small_wall(tmp_path)), "--out", str(out), "--fly", "--tracking-bound", "1e-5"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["success"] and summary["status"] == SurveyStatus.FLIGHT_FAILED.value
    assert "tracking" in summary["reason"] and "FAILED" in capsys.readouterr().err
    assert not {"setpoints.csv", "photos.csv", "mission.plan", "trajectory.json", "mission.kmz"} & {
        p.name for p in out.iterdir()}


def test_the_stream_takes_each_photo_at_its_time(cliff_run, capsys):
    _, out = cliff_run
    ph = _photos(out)
    assert main(["stream", str(out), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    shots = [float(ln.split()[0]) for ln in lines if " camera " in ln and "command : 203" in ln]
    gimbal = [ln for ln in lines if " gimbal " in ln and "command : 1000" in ln]
    start = next(float(ln.split()[0]) for ln in lines if "x : " in ln and "+ waits" in ln)   # the trajectory's t = 0
    np.testing.assert_allclose(shots, start + ph["t"], atol=1e-3)
    changes = 1 + int(np.count_nonzero((np.diff(ph["pitch"]) != 0) | (np.diff(ph["gimbal_yaw_deg"]) != 0)))
    assert len(gimbal) == changes and "param1 : -30.0" in gimbal[-1]
    assert f"param2 : {ph['gimbal_yaw_deg'][-1]}" in gimbal[-1]        # the gimbal's yaw, from the vehicle


def test_capture_commands_go_to_the_camera_component(cliff_run):
    from optplan.setpoints import CameraPlan, StreamSettings, plan_stream
    from optplan.setpoints.tlog import MAV_COMP_ID_CAMERA

    sp = read_setpoints_csv(cliff_run[1] / "setpoints.csv")
    camera = CameraPlan([10.0, 20.0, 30.0], [0, 0, -30], "capture")
    assert camera.gimbal() == [(0.0, 0.0, 0.0), (25.0, -30.0, 0.0)]
    events = plan_stream(sp, StreamSettings(), camera=camera)
    t0 = next(ev.time_s for ev in events if ev.sample == 0)
    shots = [ev for ev in events if ev.kind == "camera"]
    assert [ev.time_s - t0 for ev in shots] == pytest.approx([10.0, 20.0, 30.0])
    assert {ev.message.command for ev in shots} == {2000} and {ev.message.target_component for ev in shots} == {
        MAV_COMP_ID_CAMERA}
    assert [ev.message.param4 for ev in shots] == [1, 2, 3]
    gimbal = [ev for ev in events if ev.kind == "gimbal"]
    assert gimbal[0].message.command == 1001                      # gimbal control taken first, for the stream
    assert [(ev.time_s - t0, ev.message.param1) for ev in gimbal[1:]] == [(0.0, 0.0), (pytest.approx(25.0), -30.0)]
    with pytest.raises(InputError, match="increasing"):
        CameraPlan([2.0, 1.0], [0, 0])


@pytest.mark.parametrize("args, words", [
    (["--overlap", "0.7"], "--overlap"),
    (["--pitches", "down"], "--pitches"),
    (["--camera", "gopro"], "unknown camera"),
    (["--gsd", "0"], "survey.gsd_cm"),
    (["--home", "95,6,400"], "latitude 95"),
    (["--aero"], "only used with --fly"),
    (["--min-views", "1"], "survey.min_views"),
    (["--min-views", "11"], "survey.min_views"),
])
def test_bad_options_exit_2_before_anything_is_written(tmp_path, capsys, args, words):
    out = tmp_path / "out"
    assert main(["survey", str(WALL), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (out / "summary.json").exists()


def test_a_scene_without_a_survey_section(tmp_path, capsys):
    assert main(["survey", str(SCENES / "paper-3d.yaml"), "--out", str(tmp_path / "out")]) == 2
    assert "no survey section" in capsys.readouterr().err


def test_a_mesh_outcrop_region(tmp_path, caplog):
    # a slab of rock leaning back 20 degrees, as a closed mesh with big faces; the region takes its south face
    # (outward normals from the mesh's own side test), not its top, and not its back (left out, with a warning)
    import trimesh

    slab = trimesh.creation.box(extents=[16.0, 2.0, 10.0])
    slab.apply_transform(trimesh.transformations.rotation_matrix(np.radians(-20), [1, 0, 0]))
    slab.apply_translation([0, 12, 5])
    slab.export(tmp_path / "slab.stl")

    def run(x):
        scene = apf.scene_from_dict({
            "dimension": 3, "bounds": {"min": [-40, -30, 0], "max": [40, 40, 30]}, "start": [0, -20, 3],
            "clearance": 1.0, "obstacles": [{"type": "mesh", "file": "slab.stl"}],
            "survey": {"target": {"region": [[-x, 0], [x, 0], [x, 16], [-x, 16]], "z": [1, 9], "min_slope_deg": 50},
                       "gsd_cm": 0.5, "pitches_deg": [0]}}, source=str(tmp_path / "slab.yaml"))
        return survey(scene)

    result = run(7.5)
    assert result.success, result.reason
    assert "faces away" in caplog.text
    assert result.target.n[1] < -0.9 and result.target.slope_deg == pytest.approx(70, abs=1)   # south, 70 degrees
    assert result.target.area_m2 == pytest.approx(15 * 8 / math.cos(math.radians(20)), rel=0.03)
    assert result.coverage.fraction >= 0.95 and result.lanes.yaw_rad == pytest.approx(math.pi / 2, abs=0.01)
    # with the slab's ends (facing east and west) in the region, they cannot be covered from the south: said so
    wide = run(9.0)
    assert wide.status is SurveyStatus.COVERAGE_SHORT and "60 degrees away from the camera's heading" in wide.reason


def test_a_bad_min_views_in_the_scene_exits_2_naming_the_key(tmp_path, capsys):
    data = yaml.safe_load(WALL.read_text())
    for bad in (1, 11, 2.5, "three", True):
        data["survey"]["min_views"] = bad
        scene = tmp_path / "bad.yaml"
        scene.write_text(yaml.safe_dump(data))
        assert main(["survey", str(scene), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert "survey.min_views" in err and "2..10" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "summary.json").exists()


def _wall(tmp_path, data, name):
    scene = tmp_path / f"{name}.yaml"
    scene.write_text(yaml.safe_dump(data))
    out = tmp_path / name
    assert main(["survey", str(scene), "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text())["survey"]


def test_the_summary_reports_the_coverage_rule_and_the_overlaps_achieved_on_a_flat_wall(tmp_path, capsys):
    """A 40 m box wall, one lane: summary.json's survey key gives the rule (three views by default, the GSD on the
    rock), the triangulation angles, and the forward overlap of each photo, the asked one on the flat wall; the
    worst photo with its place; --min-views 2 is the rule the summary states."""
    from comparisons.survey_faces import long_wall

    s = _wall(tmp_path, long_wall(40.0), "wall")
    assert s["min_views"] == 3 and s["coverage_rule"]["min_views"] == 3 and s["coverage"] >= 0.95
    assert s["coverage_rule"]["gsd"].startswith("on the rock")
    tri = s["triangulation_deg"]
    assert 10.0 <= tri["min"] <= tri["p05"] <= tri["median"] < 90
    front, side = s["overlap_achieved"]["front"], s["overlap_achieved"]["side"]
    assert front["asked"] == 0.75 and side["asked"] == 0.65
    (lane,) = front["per_lane"]                                     # one lane, its last photo has no next
    assert len(lane) == s["photos"] and lane[-1] is None
    assert front["min"] >= 0.75 - 0.01 and front["median"] == pytest.approx(0.75, abs=0.03)
    assert front["photos_below"] == 0 and side["per_lane"] == [None]
    worst = front["worst_photo"]
    assert 1 <= worst["photo"] <= s["photos"] and 46 < worst["camera"]["lat"] < 47
    assert len(worst["on_face"]["enu_m"]) == 3
    assert s["worst_gsd_cm"] <= s["gsd_cm"]
    out = tmp_path / "two"
    assert main(["survey", str(tmp_path / "wall.yaml"), "--out", str(out), "--min-views", "2", "--no-plot"]) == 0
    two = json.loads((out / "summary.json").read_text())["survey"]
    assert two["min_views"] == 2 and two["coverage_rule"]["min_views"] == 2


def test_the_overlap_drops_where_a_gully_is_cut_into_the_face(tmp_path, capsys, saved_figures):
    """A straight face 50 m wide with a gully 6 m deep cut into it: the worst forward overlap is at the gully, below
    what was asked (whether or not the gully's walls leave the coverage short, summary.json says so), and survey.png
    rings the photos below it; the straight face keeps more everywhere."""
    from comparisons.survey_faces import _face, survey_scene

    gully = _face(lambda x: 6.0 * np.exp(-((x / 4.0) ** 2)))
    straight = _face(lambda x: np.zeros_like(x))
    s, figures = {}, {}
    for name, fn in (("gully", gully), ("straight", straight)):
        before = len(saved_figures)
        code = main(["survey", str(survey_scene(tmp_path, name, fn, width=50.0)), "--out", str(tmp_path / name),
                     "--convergence", "0"])                           # facing frames: the overlap asked on a plane
        assert code in (0, 1)
        s[name] = json.loads((tmp_path / name / "summary.json").read_text())["survey"]["overlap_achieved"]["front"]
        figures[name] = [lb for f in saved_figures[before:] for ax in f.axes
                         for lb in ax.get_legend_handles_labels()[1]]
    assert code == 0                                                # the straight face is surveyed
    worst = s["gully"]["worst_photo"]
    assert abs(worst["on_face"]["enu_m"][0]) < 8.0 and worst["overlap"] < s["gully"]["asked"] - 0.1
    assert s["gully"]["min"] < s["straight"]["min"] - 0.1 and s["gully"]["photos_below"] > 0
    assert any(lb.startswith("forward overlap < 0.7 asked") for lb in figures["gully"])


@pytest.mark.parametrize("seed", range(5))
def test_a_photo_is_taken_where_the_trajectory_first_passes_closest(seed):
    """The pass-by sample found through the k-d tree is the definition's, measured on every sample from ``j`` on:
    the nearest of the first run of samples within 0.5 m of the least distance; on seeded wandering tracks that come
    back past the same places, from every ``j``."""
    from scipy.spatial import cKDTree

    from optplan.photogrammetry.run import _pass_by

    rng = np.random.default_rng(seed)
    X = np.cumsum(rng.normal(0, 0.05, (3000, 3)), axis=0)
    X[1500:] = X[1500:][::-1] + rng.normal(0, 0.02, (1500, 3))          # back the way it came
    tree = cKDTree(X)

    def brute(j, point):
        d = np.linalg.norm(X[j:] - point, axis=1)
        near = np.flatnonzero(d <= d.min() + 0.5)
        run = near[: int(np.argmax(np.diff(np.append(near, near[-1] + 2)) > 1)) + 1]
        return j + int(run[np.argmin(d[run])])

    for _ in range(60):
        j = int(rng.integers(0, len(X)))
        point = X[rng.integers(0, len(X))] + rng.normal(0, 1.0, 3)
        assert _pass_by(X, tree, j, point) == brute(j, point)
