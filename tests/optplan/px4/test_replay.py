"""The survey's mission flown as PX4's mission logic flies it (``optplan replay``, ``optplan/px4/replay.py``): on the
shipped sea cliff and on faces written here (rough toes that make the lanes climb, a bay that bends them), armed at
the take-off point and 50 m higher; what a vehicle at PX4's defaults, a mission without gimbal control, a command PX4
refuses and altitudes relative to home do."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from comparisons.survey_faces import SHAPES, rough_toe, survey_scene
from optplan.cli import main
from optplan.photogrammetry.mission import replay_folder
from optplan.px4 import commands as cmd
from optplan.px4 import load_plan, replay_mission
from optplan.px4.replay import ReplaySettings
from optplan.setpoints.mission import Home
from tests.common import SCENES


def _survey(path, out):
    assert main(["survey", str(path), "--out", str(out), "--no-plot"]) == 0
    return out


@pytest.fixture(scope="module")
def cliff(tmp_path_factory):
    return _survey(SCENES / "sea-cliff-survey.yaml", tmp_path_factory.mktemp("cliff") / "out")


@pytest.fixture(scope="module")
def faces(tmp_path_factory):
    """A rough toe (the lanes climb over its bumps) and a bay (the lanes bend with the face), each surveyed."""
    folder = tmp_path_factory.mktemp("faces")
    scenes = [survey_scene(folder, "rough-toe-3", rough_toe(3), z=(3.0, 14.0)),
              survey_scene(folder, "bay", SHAPES["bay"])]
    return [_survey(p, folder / p.stem) for p in scenes]


def _replay(folder, *args):
    code = main(["replay", str(folder), "--json", *args])
    return code


def _check_as_planned(folder, arm=None):
    r = replay_folder(folder, None, None if arm is None else np.array(arm, dtype=float))
    summary = json.loads((folder / "summary.json").read_text())["survey"]
    assert r.replay.refused is None and not r.replay.events, r.replay.events[:3]
    assert len(r.replay.shots) == summary["photos"]
    assert r.offsets_m.max() <= 1.0                                # every photo within 1 m of photos.csv
    assert np.abs(r.pitch_errors_deg).max() == 0.0                 # at its pass's pitch
    assert abs(r.coverage.fraction - summary["coverage"]) <= 0.01 and r.ok
    return r


@pytest.mark.parametrize("arm", [None, (0.0, 0.0, 50.0)], ids=["at the take-off point", "50 m higher"])
def test_the_shipped_cliff_flies_as_planned(cliff, arm):
    r = _check_as_planned(cliff, arm)
    assert set(np.unique(r.replay.shot_pitch_deg)) == {0.0, -30.0}


def _lane_shape(scene_file):
    """The most a lane's photo stations climb (m) and turn in plan view between two of them (degrees)."""
    from optplan import survey

    climb = bend = 0.0
    for lane in survey(scene_file).lanes.lanes:
        st = lane.stations
        climb = max(climb, float(np.ptp(st[:, 2])))
        if len(st) >= 3:
            d = np.diff(st[:, :2], axis=0)
            bend = max(bend, float(np.degrees(np.ptp(np.unwrap(np.arctan2(d[:, 1], d[:, 0]))))))
    return climb, bend


def test_faces_with_climbing_and_bending_lanes_fly_as_planned(faces):
    toe, bay = faces
    climb, _ = _lane_shape(toe.parent / "rough-toe-3.yaml")
    _, bend = _lane_shape(bay.parent / "bay.yaml")
    assert climb > 0.3 and bend > 5.0, (climb, bend)       # a lane climbs over the toe; the bay's lanes bend
    for folder in faces:
        for arm in (None, (0.0, 0.0, 50.0)):
            _check_as_planned(folder, arm)


def test_a_vehicle_at_px4_defaults_takes_no_photo_and_says_why(cliff, capsys):
    assert main(["replay", str(cliff), "--px4-defaults"]) == 1
    out = capsys.readouterr().out
    assert "0 of" in out and "TRIG_MODE is 0" in out and "MNT_MODE_IN is -1" in out and "NOT as planned" in out


def _plan_doc(folder):
    return json.loads((folder / "mission.plan").read_text())


def _fly(doc, folder, scene_home, **kw):
    settings = ReplaySettings({"TRIG_MODE": 4, "TRIG_INTERFACE": 1, "MNT_MODE_IN": 4}, **kw)
    return replay_mission(load_plan(doc), scene_home, settings)


def test_without_gimbal_control_every_pitch_is_denied(cliff):
    doc = _plan_doc(cliff)
    doc["mission"]["items"] = [it for it in doc["mission"]["items"] if it["command"] != cmd.DO_GIMBAL_MANAGER_CONFIGURE]
    flown = _fly(doc, cliff, Home(78.199995, 15.600155, 32.19, 32.19))
    assert set(flown.shot_pitch_deg) == {0.0} and any("denied" in e for e in flown.events)


def test_a_command_px4_refuses_fails_the_whole_upload(cliff):
    doc = _plan_doc(cliff)
    yaw = {"type": "SimpleItem", "command": cmd.CONDITION_YAW, "frame": 2, "autoContinue": True, "doJumpId": 9999,
           "params": [90, 0, 0, 0, 0, 0, 0]}
    doc["mission"]["items"].insert(3, yaw)
    flown = _fly(doc, cliff, Home(78.199995, 15.600155, 32.19, 32.19))
    assert flown.refused and "CONDITION_YAW" in flown.refused and len(flown.shots) == 0


def test_a_distance_trigger_fires_early_on_a_bending_lane(cliff):
    # the mission of before: distance triggering at each lane's first station, off at its end; PX4 measures the
    # straight horizontal distance from the last photo, so on the cliff's lanes, which bend round its gully and
    # ledges, photos drift from photos.csv
    doc = _plan_doc(cliff)
    spacing = json.loads((cliff / "summary.json").read_text())["survey"]["lanes"]["photo_spacing_m"]
    items, out, first = doc["mission"]["items"], [], True
    for it in items:
        if it["command"] == cmd.DO_DIGICAM_CONTROL:
            if first:
                out.append({**it, "command": cmd.DO_SET_CAM_TRIGG_DIST, "params": [spacing, 0, 1, 0, 0, 0, 0]})
            first = False
            continue
        if it["command"] == cmd.DO_CHANGE_SPEED and not first:     # a lane's end: triggering off
            out.append({**it, "command": cmd.DO_SET_CAM_TRIGG_DIST, "params": [0, 0, 0, 0, 0, 0, 0]})
            first = True
        out.append(it)
    doc["mission"]["items"] = out
    flown = _fly(doc, cliff, Home(78.199995, 15.600155, 32.19, 32.19))
    ph = np.loadtxt(cliff / "photos.csv", delimiter=",", skiprows=1, ndmin=2)[:, 1:4]
    nearest = np.linalg.norm(flown.shots[:, None] - ph[None], axis=2).min(axis=1)
    assert len(flown.shots) != len(ph) or nearest.max() > 1.0


def test_altitudes_relative_to_home_move_with_the_arming_point(tmp_path):
    # without the geoid's height the mission is relative to home: armed 50 m higher it flies 50 m higher
    folder = _survey(survey_scene(tmp_path, "plain", rough_toe(5), z=(3.0, 14.0), geoid=False), tmp_path / "out")
    doc = _plan_doc(folder)
    assert doc["optplan"]["frame"] == cmd.FRAME_GLOBAL_RELATIVE_ALT and "arm it there" in doc["optplan"]["datum"]
    _check_as_planned(folder)
    r = replay_folder(folder, None, np.array([0.0, 0.0, 50.0]))
    assert not r.ok and np.median(r.offsets_m) == pytest.approx(50.0, abs=0.6)


def test_an_arming_point_off_the_dem_is_bad_input(cliff, capsys):
    assert main(["replay", str(cliff), "--arm", "500,0,0"]) == 2
    err = capsys.readouterr().err
    assert "--arm" in err and "outside the scene" in err and "Traceback" not in err


def test_the_mission_is_not_mutated_by_reading_it(cliff):
    doc = _plan_doc(cliff)
    before = copy.deepcopy(doc)
    load_plan(doc)
    assert doc == before


def test_a_mission_whose_replay_falls_short_fails_the_survey(tmp_path, monkeypatch, capsys):
    # were the mission written for a vehicle left at PX4's defaults (no parameters), its replay takes no photo: the
    # survey is not ok, and nothing that could be flown is written
    import optplan.photogrammetry.mission as mission

    monkeypatch.setattr(mission, "mission_parameters", lambda trigger, gimbal, rtl_alt_m=None: [])
    out = tmp_path / "out"
    assert main(["survey", str(SCENES / "wall-survey.yaml"), "--out", str(out), "--no-plot"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "rejected: the mission, replayed as PX4 flies it, does not take the photos " \
        "planned or cannot be flown safely"
    photos = summary["survey"]["photos"]
    assert photos > 20 and f"takes 0 of {photos} photos" in summary["reason"] and "TRIG_MODE is 0" in summary["reason"]
    assert not {"mission.plan", "setpoints.csv", "photos.csv", "vehicle.params"} & {p.name for p in out.iterdir()}


def _hand_plan(items, home=(47.0, 8.0, 400.0)):
    """A plan of ``(command, frame, params)`` items about ``home``."""
    return load_plan({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                      "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 5,
                                  "hoverSpeed": 5, "plannedHomePosition": list(home),
                                  "items": [{"type": "SimpleItem", "command": c, "frame": f, "params": p,
                                             "autoContinue": True, "doJumpId": i + 1}
                                            for i, (c, f, p) in enumerate(items)]},
                      "geoFence": {"version": 2, "polygons": [], "circles": []},
                      "rallyPoints": {"version": 2, "points": []}})


def test_a_waypoint_is_reached_within_its_acceptance_radius_and_the_photo_taken_there():
    origin = Home(47.0, 8.0, 400.0)
    lat, lon, _ = origin.geodetic(np.array([[20.0, 0.0, 0.0]]))
    items = [(cmd.NAV_TAKEOFF, 3, [0, 0, 0, None, 47.0, 8.0, 10.0]),
             (cmd.NAV_WAYPOINT, 3, [0, 0.5, 0, 90.0, float(lat[0]), float(lon[0]), 10.0]),
             (cmd.DO_DIGICAM_CONTROL, 2, [0, 0, 0, 0, 1, 0, 0]),
             (cmd.DO_CHANGE_SPEED, 2, [1, 2.0, -1, 0, 0, 0, 0])]
    flown = replay_mission(_hand_plan(items), origin, ReplaySettings({"TRIG_MODE": 4}))
    assert len(flown.shots) == 1 and flown.shots[0] == pytest.approx([19.5, 0.0, 10.0], abs=1e-3)   # the earth curves
    assert flown.shot_yaw[0] == pytest.approx(0.0, abs=1e-9)          # 90 degrees from north: east, ENU yaw 0
    assert flown.shot_t[0] == pytest.approx(10.0 / 1.5 + 19.5 / 5.0, abs=1e-3)   # climb at 1.5 m/s, then MPC_XY_CRUISE
    # the trigger driver off (PX4's default TRIG_MODE 0), or a MAVLink camera on a GPIO interface: no photo
    assert len(replay_mission(_hand_plan(items), origin).shots) == 0
    wrong = ReplaySettings({"TRIG_MODE": 4, "TRIG_INTERFACE": 1}, camera_trigger="mavlink")
    assert len(replay_mission(_hand_plan(items), origin, wrong).shots) == 0
    # a DO item in a position frame, or a position item in frame 2: PX4 refuses the upload
    assert "frame 2 only" in replay_mission(_hand_plan(items[:2] + [(cmd.DO_DIGICAM_CONTROL, 3, items[2][2])]),
                                            origin).refused


def test_the_distance_trigger_fires_every_distance_as_px4_measures_it():
    origin = Home(47.0, 8.0, 400.0)
    lat, lon, _ = origin.geodetic(np.array([[20.0, 0.0, 0.0]]))
    items = [(cmd.NAV_TAKEOFF, 3, [0, 0, 0, None, 47.0, 8.0, 10.0]),
             (cmd.DO_CHANGE_SPEED, 2, [1, 2.0, -1, 0, 0, 0, 0]),
             (cmd.DO_SET_CAM_TRIGG_DIST, 2, [5.0, 0, 1, 0, 0, 0, 0]),
             (cmd.NAV_WAYPOINT, 3, [0, 0.01, 0, None, float(lat[0]), float(lon[0]), 10.0])]
    flown = replay_mission(_hand_plan(items), origin, ReplaySettings({"TRIG_MODE": 4}))
    # once at once, then each time 5 m from the last photo (tested every 5 cm, as PX4 tests each position update)
    np.testing.assert_allclose(flown.shots[:, 0], [0.0, 5.0, 10.0, 15.0], atol=0.2)
    np.testing.assert_allclose(np.diff(flown.shot_t), 2.5, atol=0.05)                  # 5 m at 2 m/s
    late = ReplaySettings({"TRIG_MODE": 4}, min_trigger_interval_s=3.0)                # a camera that needs 3 s
    slow = replay_mission(_hand_plan(items), origin, late)
    assert len(slow.shots) < len(flown.shots) and any("photo lost" in e for e in slow.events)


def test_the_gimbal_yaw_turns_the_camera_from_the_vehicle_heading_or_from_north_when_locked():
    """``DO_GIMBAL_MANAGER_PITCHYAW``'s yaw (param 2, positive to the right) is from the vehicle's heading without
    ``YAW_LOCK`` (PX4's body frame), from north with it; the photo's heading is the camera's."""
    origin = Home(47.0, 8.0, 400.0)
    lat, lon, _ = origin.geodetic(np.array([[20.0, 0.0, 0.0]]))
    wp = (cmd.NAV_WAYPOINT, 3, [0, 0.5, 0, 90.0, float(lat[0]), float(lon[0]), 10.0])      # heading east
    shot = (cmd.DO_DIGICAM_CONTROL, 2, [0, 0, 0, 0, 1, 0, 0])
    control = (cmd.DO_GIMBAL_MANAGER_CONFIGURE, 2, [-2, -2, -1, -1, 0, 0, 0])

    def heading(flags, yaw_deg):
        items = [(cmd.NAV_TAKEOFF, 3, [0, 0, 0, None, 47.0, 8.0, 10.0]), wp, control,
                 (cmd.DO_GIMBAL_MANAGER_PITCHYAW, 2, [-10.0, yaw_deg, None, None, flags, 0, 0]), shot]
        flown = replay_mission(_hand_plan(items), origin, ReplaySettings({"TRIG_MODE": 4, "MNT_MODE_IN": 4}))
        assert len(flown.shots) == 1 and not flown.events and flown.shot_pitch_deg[0] == -10.0
        return float(np.degrees(flown.shot_yaw[0]))

    assert heading(cmd.GIMBAL_PITCH_LOCK, 10.0) == pytest.approx(-10.0)      # east turned 10 degrees right: ESE
    assert heading(cmd.GIMBAL_PITCH_LOCK, -10.0) == pytest.approx(10.0)
    assert heading(cmd.GIMBAL_PITCH_LOCK, 0.0) == pytest.approx(0.0)
    assert heading(cmd.GIMBAL_PITCH_LOCK | cmd.GIMBAL_YAW_LOCK, 10.0) == pytest.approx(80.0)   # from north: NNE
