"""Convergent views (``survey.convergence_deg``, ``optplan/photogrammetry/lanes.py``): on by default, the gimbal yawed
plus and minus the convergence on alternate lanes, so that the face is seen from two headings; the coverage, the
clearance and the photo limits kept; the mission's gimbal items carry the yaw and PX4's replay photographs with the
planned headings; ``convergence_deg: 0`` gives one heading; bad values refused naming the key; a face that does not
allow it gets less, and is told why."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import apf
from comparisons.survey_faces import SHAPES, long_wall, rough_toe, survey_scene
from optplan import InputError, SurveyStatus, survey
from optplan.cli import main
from optplan.photogrammetry.coverage import _candidates
from optplan.photogrammetry.lanes import COVERAGE_SLACK
from optplan.photogrammetry.spec import CONVERGENCE_DEG
from optplan.px4 import commands as cmd

WALL = Path(__file__).resolve().parents[3] / "scenes" / "wall-survey.yaml"
FACES = {
    "wall": lambda folder: apf.load_scene(WALL),
    "long-wall": lambda folder: apf.scene_from_dict(_two_lanes(long_wall()), source=str(folder / "long-wall.yaml")),
    "bay": lambda folder: survey_scene(folder, "bay", SHAPES["bay"]),
    "rough-toe": lambda folder: survey_scene(folder, "rough-3", rough_toe(3), z=(3.0, 14.0)),
}


def _two_lanes(raw: dict) -> dict:
    """The long wall with the overlaps that give it two lanes (at the defaults, one)."""
    raw["survey"]["overlap"] = {"front": 0.9, "side": 0.8}
    return raw


def _both_headings(result) -> float:
    """The fraction of the target's area that photos whose gimbal is yawed to the right and photos whose gimbal is
    yawed to the left both see (in frame, at the GSD, within the incidence limit), from the photos themselves."""
    ph, tg, spec = result.photos, result.target, result.spec
    pi, ki, _ = _candidates(tg, ph.position, ph.yaw, ph.pitch_deg, spec.camera, spec.gsd_m)
    n = len(tg.points)
    right, left = (np.bincount(pi[np.sign(ph.gimbal_yaw_deg[ki]) == s], minlength=n) > 0 for s in (1, -1))
    return float(tg.areas[right & left].sum() / tg.areas.sum())


def _check_safe(result) -> None:
    """The survey's coverage, the exact clearance of what is flown and of every lane, the photo limits."""
    assert result.status is SurveyStatus.OK, result.reason
    assert result.coverage.fraction >= result.spec.coverage
    scene = result.scene
    assert apf.judge_path(scene, result.plan.setpoints.position).ok
    for lane in result.lanes.lanes:
        assert scene.geometry.segments_keep(lane.path[:-1], lane.path[1:], scene.clearance).all()
    assert result.extras["max_blur_px"] <= 0.5
    assert result.extras["min_photo_interval_s"] >= result.spec.camera.min_trigger_interval_s


@pytest.fixture(scope="module", params=sorted(FACES))
def pair(request, tmp_path_factory):
    """A face surveyed at the default convergence and facing it (``convergence_deg=0``)."""
    scene = FACES[request.param](tmp_path_factory.mktemp(request.param))
    return survey(scene), survey(scene, convergence_deg=0)


def test_convergent_views_by_default_see_the_face_from_two_headings(pair):
    conv, facing = pair
    _check_safe(conv)
    lanes, ph = conv.lanes, conv.photos
    c = lanes.convergence_deg
    assert c == CONVERGENCE_DEG and not lanes.convergence_note
    # every lane's gimbal yawed +-c, the lanes of a pass alternating, the camera's heading the vehicle's less it
    for pitch in conv.spec.pitches_deg:
        yaws = [ln.gimbal_yaw_deg for ln in lanes.lanes if ln.pitch_deg == pitch]
        assert set(np.abs(yaws)) == {c}
    assert {round(float(g), 9) for g in ph.gimbal_yaw_deg} == {c, -c}
    np.testing.assert_allclose(ph.yaw, lanes.yaw_rad - np.radians(ph.gimbal_yaw_deg), atol=1e-3)
    heading = np.degrees(ph.yaw - lanes.yaw_rad)
    assert np.ptp(heading) == pytest.approx(2 * c, abs=0.1)
    # the face seen from both headings, 2c apart, nearly everywhere
    both = _both_headings(conv)
    assert both >= 0.9 and lanes.two_headings == pytest.approx(both, abs=0.1)
    # the coverage kept against the photos that all face the face
    assert conv.coverage.fraction >= facing.coverage.fraction - COVERAGE_SLACK - 0.01
    # the mission's gimbal item of each lane carries its yaw, and PX4's replay photographs at the planned headings
    items = conv.mission.document["mission"]["items"]
    pitchyaw = [it["params"] for it in items if it["command"] == cmd.DO_GIMBAL_MANAGER_PITCHYAW]
    assert [p[1] for p in pitchyaw] == [ln.gimbal_yaw_deg for ln in lanes.lanes]
    assert all(int(p[4]) & cmd.GIMBAL_YAW_LOCK == 0 for p in pitchyaw)       # the yaw from the vehicle's heading
    replay = conv.mission.replay
    assert len(replay.shots) == len(ph)
    off = (np.degrees(replay.shot_yaw - ph.yaw) + 180) % 360 - 180
    assert np.abs(off).max() <= 0.5
    assert conv.extras["replayed_coverage"] >= conv.spec.coverage


def test_convergence_0_gives_one_heading(pair):
    _, facing = pair
    _check_safe(facing)
    assert facing.lanes.convergence_deg == 0 and not facing.lanes.convergence_note
    assert np.all(facing.photos.gimbal_yaw_deg == 0) and _both_headings(facing) == 0.0
    np.testing.assert_allclose(facing.photos.yaw, facing.lanes.yaw_rad, atol=1e-6)
    assert np.ptp(facing.mission.replay.shot_yaw) < 1e-9


def test_the_command_line_turns_it_off_and_writes_the_headings(tmp_path, capsys):
    out_on, out_off = tmp_path / "on", tmp_path / "off"
    assert main(["survey", str(WALL), "--out", str(out_on), "--no-plot"]) == 0
    assert main(["survey", str(WALL), "--out", str(out_off), "--no-plot", "--convergence", "0"]) == 0
    for out, c in ((out_on, CONVERGENCE_DEG), (out_off, 0.0)):
        s = json.loads((out / "summary.json").read_text())["survey"]
        assert s["convergence_deg_requested"] == c and s["lanes"]["convergence_deg"] == c
        assert set(np.abs(s["lanes"]["gimbal_yaw_deg"])) == {c}
        with open(out / "photos.csv") as fh:
            rows = list(csv.DictReader(fh))
        gimbal = np.array([float(r["gimbal_yaw_deg"]) for r in rows])
        compass = np.array([float(r["yaw_deg"]) for r in rows])
        # geo.txt's and photos.csv's compass heading is the camera's: clockwise from north, the gimbal's yaw added
        vehicle = (90.0 - s["lanes"]["yaw_deg"]) % 360
        assert np.abs((compass - vehicle - gimbal + 180) % 360 - 180).max() < 1e-6
        assert len(set(np.round(compass, 6))) == (2 if c else 1)


@pytest.mark.parametrize("value", [-1, 30.5, "ten", True, math.nan, math.inf])
def test_bad_convergence_is_refused_naming_the_key(value):
    scene = apf.load_scene(WALL)
    with pytest.raises(InputError, match="survey.convergence_deg"):
        survey(scene, convergence_deg=value)
    raw = {**scene.survey, "convergence_deg": value}
    with pytest.raises(InputError, match="survey.convergence_deg"):
        survey(apf.scene_from_dict({**_scene_dict(), "survey": raw}, source=str(WALL)))


def _scene_dict() -> dict:
    import yaml

    return yaml.safe_load(WALL.read_text())


def test_bad_convergence_on_the_command_line_exits_2(tmp_path, capsys):
    assert main(["survey", str(WALL), "--out", str(tmp_path / "o"), "--convergence", "45"]) == 2
    assert "survey.convergence_deg" in capsys.readouterr().err


def test_a_face_with_a_single_lane_flies_it_facing_and_says_why(tmp_path):
    """A band 3 m high, one pass, the default side overlap: one lane, no neighbour to converge with."""
    result = survey(apf.scene_from_dict(long_wall(), source=str(tmp_path / "band.yaml")))
    _check_safe(result)
    assert len(result.lanes.lanes) == 1 and result.lanes.convergence_deg == 0
    assert "single lane" in result.lanes.convergence_note
    assert "single lane" in result.summary()["survey"]["lanes"]["convergence_note"]


def test_a_face_hemmed_in_by_the_bounds_gets_less(tmp_path):
    """Bounds just wider than the facing lanes: the yawed lanes, moved along the face, would leave them."""
    raw = _two_lanes(long_wall())
    facing = survey(apf.scene_from_dict(raw, source=str(tmp_path / "a.yaml")), convergence_deg=0)
    reach = max(float(np.abs(ln.path[:, 0]).max()) for ln in facing.lanes.lanes)
    raw["bounds"]["min"][0], raw["bounds"]["max"][0] = -reach - 0.05, reach + 0.05
    result = survey(apf.scene_from_dict(raw, source=str(tmp_path / "b.yaml")))
    _check_safe(result)
    assert result.lanes.convergence_deg < CONVERGENCE_DEG
    assert "reduced from 10 degrees" in result.lanes.convergence_note and "bounds" in result.lanes.convergence_note
