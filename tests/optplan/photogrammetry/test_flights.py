"""Surveys longer than a battery (``optplan survey`` with ``max_flight_min``): split into flights that each fit, each
a plan folder of its own; their photos together the one flight's; a survey resumed from a photo keeps the photos
taken. Checked on walls and faces of our own with 1 to 5 flights, on the shipped sea cliff at 0.5 cm/px, and
through the command line as a user runs it."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import apf
from comparisons.survey_faces import long_wall
from optplan import InputError, survey
from optplan.cli import main
from optplan.folder import open_plan_folder
from optplan.photogrammetry import SurveyStatus, compute_coverage, read_resume, replay_folder
from optplan.photogrammetry.flights import UnitTimes, cut_lane, lane_piece, partition, untaken
from optplan.photogrammetry.lanes import RUN_M, Lane
from optplan.setpoints.limits import check_setpoints
from tests.common import SCENES
from tests.optplan.photogrammetry.test_hostile import SMALL_WALL

CLIFF = SCENES / "sea-cliff-survey.yaml"
SLOW = {"front": 0.9, "side": 0.8, "shutter_s": 0.004, "convergence_deg": 0}
"""Slow lanes (0.3 m/s, held by the blur): the lanes, not the transits, take a battery's time (facing the wall: the
batteries below were chosen for those lanes; convergent lanes fly slower, ``test_convergence.py``)."""


def _photos_csv(path):
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


# -- the split --------------------------------------------------------------------------------------------------

def _times(n, lane=10.0, transit=5.0):
    return UnitTimes(np.full(n, lane), np.ones(n - 1), np.full(n, transit), np.full(n, transit))


def test_the_partition_is_the_fewest_flights_the_longest_shortest():
    t = _times(5)                       # a flight of k units: 10 + 10 k + (k - 1)
    assert partition(t, 35) == [(0, 0), (1, 2), (3, 4)]
    assert partition(t, 100) == [(0, 4)]
    assert partition(t, 19) is None                 # one unit alone does not fit
    for budget in (21, 25, 31, 42, 53, 64):
        split = partition(t, budget)
        assert all(t.flight_s(i, j) <= budget for i, j in split)
        assert [i for i, _ in split][1:] == [j + 1 for _, j in split][:-1] and split[-1][1] == 4    # contiguous, all
        fewer = partition(t, 1e9, flights=len(split) - 1) if len(split) > 1 else None
        assert fewer is None or max(t.flight_s(i, j) for i, j in fewer) > budget     # no fewer flights fit


def test_the_partition_cuts_between_lanes_where_it_can():
    t = _times(5)
    inside = np.array([True, False, True, True])    # units 0-1 one lane, 2-4 another
    split = partition(t, 35, inside)
    assert split == [(0, 1), (2, 2), (3, 4)]         # one cut inside a lane: as few as three flights can have


def _lane(n_stations=7, step=3.0):
    s = np.arange(-RUN_M, step * (n_stations - 1) + RUN_M + 1e-9, 1.0)
    path = np.column_stack([s, np.zeros_like(s), np.full_like(s, 5.0)])
    return Lane(0.0, path, path[np.isin(s, step * np.arange(n_stations))])


def test_a_lane_is_cut_into_pieces_with_their_own_run_in_and_run_out():
    lane = _lane()
    parts = cut_lane(lane, 3)
    assert [len(p) for p in parts] == [3, 2, 2]
    np.testing.assert_array_equal(np.concatenate(parts), np.arange(7))
    for p in parts:
        piece = lane_piece(lane, p)
        np.testing.assert_array_equal(piece.stations, lane.stations[p])
        assert all(np.any(np.all(piece.path == q, axis=1)) for q in piece.stations)      # points of the lane
        assert np.linalg.norm(piece.stations[0] - piece.path[0]) >= RUN_M - 1e-9
        assert np.linalg.norm(piece.path[-1] - piece.stations[-1]) >= RUN_M - 1e-9
    assert len(cut_lane(lane, 50)) == 7             # never more pieces than stations


def test_what_is_left_of_a_lane_after_photos_were_taken():
    lane = _lane()
    assert untaken(lane, lane.stations, 0.5) == []
    assert untaken(lane, np.zeros((0, 3)), 0.5) == [lane]
    (rest,) = untaken(lane, lane.stations[:4] + 0.1, 0.5)
    np.testing.assert_array_equal(rest.stations, lane.stations[4:])
    assert len(untaken(lane, lane.stations[[2, 3]], 0.5)) == 2          # a gap in the middle: two pieces


# -- surveys of our own, 1 to 5 flights -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def wall_in_one():
    scene = apf.scene_from_dict(long_wall(), source="long-wall.yaml")
    return scene, survey(scene, **SLOW)


def _check_split(result, one, flights):
    """Every flight fits the battery, keeps the clearance and the limits, and its mission takes its photos; their
    photos together are the one flight's stations, once each, and cover as the rule asks."""
    assert result.status is SurveyStatus.OK, result.reason
    assert len(result.flights or [result]) == flights
    budget = result.spec.budget_s
    for f in result.flights or [result]:
        assert f.extras["flight_time_s"] <= budget
        sp = f.plan.setpoints
        assert apf.judge_path(result.scene, sp.position).ok
        check_setpoints(sp, sp.vehicle)
        replay = f.mission.replay
        assert replay.refused is None and len(replay.shots) == len(f.photos)
        assert np.linalg.norm(replay.shots - f.photos.position, axis=1).max() <= 1.0
    P = result.photos.position
    assert len(P) == len(one.photos)
    near = np.linalg.norm(P[:, None] - one.photos.position[None], axis=2)
    assert near.min(axis=1).max() <= 0.5 and len(set(near.argmin(axis=1))) == len(P)   # each station once
    cov = compute_coverage(result.target, (P, result.photos.yaw, result.photos.pitch_deg), result.spec.camera,
                           result.spec.gsd_m, result.scene)
    assert cov.fraction >= result.spec.coverage and cov.fraction == pytest.approx(result.coverage.fraction)
    names = [f.first_photo for f in result.flights]
    assert names == list(np.cumsum([1] + [len(f.photos) for f in result.flights])[:-1])


@pytest.mark.parametrize(("battery_min", "flights"), [(8.0, 1), (5.0, 2), (3.0, 3), (2.5, 4), (2.1, 5)])
def test_a_long_wall_in_one_to_five_flights(wall_in_one, battery_min, flights):
    scene, one = wall_in_one
    result = survey(scene, max_flight_min=battery_min, **SLOW)
    _check_split(result, one, flights)
    if flights == 1:                # it fits: the one flight, as planned without a battery
        assert not result.flights and len(result.photos) == len(one.photos)


@pytest.mark.parametrize("seed", [2, 4])
def test_rough_toes_in_several_flights(tmp_path, seed):
    from comparisons.survey_faces import rough_toe, survey_scene

    scene = apf.load_scene(survey_scene(tmp_path, f"rough-{seed}", rough_toe(seed), z=(3.0, 14.0)))
    one = survey(scene, shutter_s=0.004, max_flight_min=1000)
    battery = one.extras["flight_time_s"] / 60 / 0.8 * 0.6         # about two thirds of what one flight takes
    result = survey(scene, shutter_s=0.004, max_flight_min=battery)
    assert len(result.flights) >= 2
    _check_split(result, one, len(result.flights))


def test_a_lane_longer_than_a_battery_is_flown_in_pieces():
    # one lane 60 m long at 0.3 m/s (200 s) and a battery of 2.5 minutes: the lane is cut between flights
    data = long_wall(60.0)
    data["survey"]["target"]["polygon"] = [[-30, 10, 2], [30, 10, 2], [30, 10, 3], [-30, 10, 3]]
    scene = apf.scene_from_dict(data, source="long-wall.yaml")
    one = survey(scene, front=0.9, side=0.5, shutter_s=0.004)
    assert len(one.lanes.lanes) == 1
    result = survey(scene, front=0.9, side=0.5, shutter_s=0.004, max_flight_min=2.5)
    _check_split(result, one, len(result.flights))
    assert len(result.flights) >= 2


def test_a_battery_too_short_for_one_station_is_refused_with_what_would_work():
    scene = apf.scene_from_dict(SMALL_WALL, source="wall.yaml")
    result = survey(scene, max_flight_min=1.0, **SLOW)
    assert result.status is SurveyStatus.TOO_LONG and result.plan is None
    assert "cannot fly one photo station" in result.reason and "--max-flight-min" in result.reason
    need = float(result.reason.split("at least --max-flight-min ")[1].split()[0])
    assert need > 1.0
    assert survey(scene, max_flight_min=need + 0.4, **SLOW).success       # the advice, with a margin, works


# -- the shipped sea cliff at 0.5 cm/px, as a user runs it -------------------------------------------------------

@pytest.fixture(scope="module")
def cliff_flights(tmp_path_factory):
    out = tmp_path_factory.mktemp("cliff05") / "out"
    code = main(["survey", str(CLIFF), "--out", str(out), "--gsd", "0.5"])
    return code, out


def test_the_sea_cliff_at_half_a_centimetre_flies_in_three_or_fewer_flights(cliff_flights, capsys):
    code, out = cliff_flights
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    s = summary["survey"]
    scene = apf.load_scene(CLIFF)
    budget = scene.survey["max_flight_min"] * (1 - s["reserve"]) * 60
    assert 2 <= len(s["flights"]) <= 3 and s["coverage"] >= scene.survey["coverage"]
    union = _photos_csv(out / "photos.csv")
    first = 1
    for k, row in enumerate(s["flights"], 1):
        folder = out / f"flight-{k}"
        assert row["folder"] == folder.name and row["flight_time_s"] <= budget and row["first_photo"] == first
        opened = open_plan_folder(folder)               # a plan folder like any other
        assert opened.summary["survey"]["flight"]["index"] == k
        ph = _photos_csv(folder / "photos.csv")
        np.testing.assert_allclose(np.column_stack([ph["x"], ph["y"], ph["z"]]), np.column_stack(
            [union[c][union["flight"] == k] for c in "xyz"]))
        geo = (folder / "geo.txt").read_text().splitlines()
        assert geo[2].startswith(f"photo_{first:04d}.jpg")         # numbered on across the flights
        first += row["photos"]
        assert replay_folder(folder).ok
        assert main(["export", str(folder), "--out", str(folder / "x.plan")]) == 0
        (folder / "x.plan").unlink()
        assert main(["stream", str(folder), "--dry-run"]) == 0
    capsys.readouterr()
    assert len(union["t"]) == first - 1 == s["photos"]
    # each flight's summary times its own stages; the survey's, every flight tried
    own = [json.loads((out / f["folder"] / "summary.json").read_text())["survey"]["timings_s"] for f in s["flights"]]
    assert all(0 < t["minsnap"] < s["timings_s"]["minsnap"] and "mission" in t for t in own)
    # (each rounded to 1e-6 s in its summary: the sum of the flights' may exceed the survey's by their count's half-us)
    assert sum(t["minsnap"] for t in own) <= s["timings_s"]["minsnap"] + 1e-6 * len(own)
    # the survey folder itself has nothing to fly: it says which folders to fly, in order
    with pytest.raises(InputError, match="flight-1.*flight-2"):
        open_plan_folder(out)
    assert main(["export", str(out), "--out", str(out / "x.plan")]) == 2
    assert "in order" in capsys.readouterr().err


def test_a_survey_resumed_halfway_through_its_first_flight(cliff_flights, tmp_path, capsys):
    _, out = cliff_flights
    s = json.loads((out / "summary.json").read_text())["survey"]
    stop = 1 + s["flights"][0]["photos"] // 2               # the vehicle came back after half its photos
    again = tmp_path / "resumed"
    assert main(["survey", str(CLIFF), "--out", str(again), "--gsd", "0.5", "--resume", str(out),
                 "--from-photo", str(stop)]) == 0
    capsys.readouterr()
    r = json.loads((again / "summary.json").read_text())["survey"]
    assert r["photos_kept"] == stop - 1 and r["first_photo"] == stop
    assert r["photos"] == s["photos"] - (stop - 1)              # what is left, no station twice
    assert r["coverage"] >= 0.95 and r["replayed_coverage"] >= 0.95
    kept = _photos_csv(again / "kept.csv")
    union = _photos_csv(out / "photos.csv")
    np.testing.assert_allclose(kept["x"], union["x"][: stop - 1])
    folders = [again / f["folder"] for f in r["flights"]] if "flights" in r else [again]
    geo = (folders[0] / "geo.txt").read_text().splitlines()
    assert geo[2].startswith(f"photo_{stop:04d}.jpg")
    for folder in folders:
        assert replay_folder(folder).ok
    # resumed again from the resumed folder: the first photos stay kept
    twice = tmp_path / "twice"
    assert main(["survey", str(CLIFF), "--out", str(twice), "--gsd", "0.5", "--resume", str(again),
                 "--from-photo", str(stop + 10)]) == 0
    assert json.loads((twice / "summary.json").read_text())["survey"]["photos_kept"] == stop + 9


@pytest.mark.parametrize(("args", "key"), [
    (["--from-photo", "3"], "--resume"),
    (["--resume", "{out}"], "--from-photo"),
    (["--resume", "{out}", "--from-photo", "0"], "--from-photo"),
    (["--resume", "{out}", "--from-photo", "100000"], "--from-photo"),
    (["--resume", "{out}", "--from-photo", "3", "--gsd", "0.6"], "survey.gsd_cm"),
    (["--resume", "{out}", "--from-photo", "3", "--out", "{out}"], "--out"),
    (["--resume", "{out}/flight-2", "--from-photo", "90"], "--resume"),
    (["--reserve", "0.95"], "survey.reserve"),
])
def test_a_bad_resume_or_reserve_is_bad_input(cliff_flights, tmp_path, capsys, args, key):
    _, out = cliff_flights
    args = [a.format(out=out) for a in args]
    dest = [] if "--out" in args else ["--out", str(tmp_path / "new")]
    assert main(["survey", str(CLIFF), "--gsd", "0.5", *dest, *args]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err


def test_a_resume_from_another_scene_is_refused(cliff_flights, tmp_path):
    _, out = cliff_flights
    wall = apf.load_scene(SCENES / "wall-survey.yaml")
    from optplan.photogrammetry import survey_spec

    with pytest.raises(InputError, match="another scene"):
        read_resume(out, 3, wall, survey_spec(wall.survey, wall.source))


def test_a_one_flight_survey_replaces_the_flights_of_an_earlier_one(tmp_path, capsys):
    path = tmp_path / "long-wall.yaml"
    import yaml

    path.write_text(yaml.safe_dump(long_wall()))
    out = tmp_path / "out"
    base = ["survey", str(path), "--out", str(out), "--no-plot", "--overlap", "0.9,0.8", "--shutter", "0.004"]
    assert main([*base, "--max-flight-min", "5"]) == 0
    assert (out / "flight-2" / "setpoints.csv").is_file()
    assert main([*base, "--max-flight-min", "8"]) == 0
    assert not (out / "flight-1").exists() and (out / "setpoints.csv").is_file()
    capsys.readouterr()


def test_each_flight_flies_in_the_simulator(tmp_path):
    pytest.importorskip("rotorpy")
    import yaml

    path = tmp_path / "long-wall.yaml"
    path.write_text(yaml.safe_dump(long_wall(6.0)))
    out = tmp_path / "out"
    assert main(["survey", str(path), "--out", str(out), "--no-plot", "--overlap", "0.9,0.8", "--shutter", "0.004",
                 "--max-flight-min", "1.7", "--fly"]) == 0
    s = json.loads((out / "summary.json").read_text())["survey"]
    assert len(s["flights"]) >= 2 and s["flown"]["coverage"] >= 0.95
    assert 0 <= s["flown"]["max_photo_offset_m"] <= 0.1          # the tracking bound
    for f in s["flights"]:
        flown = json.loads((out / f["folder"] / "summary.json").read_text())
        assert flown["flight"]["success"]


def test_a_folder_of_the_users_named_like_a_flight_is_never_replaced(tmp_path, capsys):
    import yaml

    path = tmp_path / "long-wall.yaml"
    path.write_text(yaml.safe_dump(long_wall()))
    out = tmp_path / "out"
    base = ["survey", str(path), "--out", str(out), "--no-plot", "--overlap", "0.9,0.8", "--shutter", "0.004"]
    assert main([*base, "--max-flight-min", "8"]) == 0            # one flight: no flight folders
    mine = out / "flight-1"
    mine.mkdir()
    (mine / "notes.txt").write_text("field notes")
    assert main([*base, "--max-flight-min", "5"]) == 2            # two flights would replace flight-1/
    assert "flight-1" in capsys.readouterr().err
    assert (mine / "notes.txt").read_text() == "field notes" and (out / "setpoints.csv").is_file()


def test_a_tampered_photos_file_is_refused_on_resume(cliff_flights, tmp_path):
    import shutil

    from optplan.photogrammetry import survey_spec

    _, out = cliff_flights
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    rows = (copy / "photos.csv").read_text().splitlines()
    rows[3] = rows[3].replace(rows[3].split(",")[1], "nan", 1)
    (copy / "photos.csv").write_text("\n".join(rows) + "\n")
    scene = apf.load_scene(CLIFF)
    with pytest.raises(InputError, match="photos.csv"):
        read_resume(copy, 5, scene, survey_spec(scene.survey, scene.source, gsd_cm=0.5))


def _flight_log(path, photos, noise_m=0.3, capture=True):
    """A PX4 ULog of a flight that took ``photos`` (rows of photos.csv as read by :func:`_photos_csv`), each
    ``noise_m`` east of where it was planned (GNSS)."""
    from tests.ulog import write_ulog

    lat, lon, alt = photos["lat"], photos["lon"] + noise_m / (111_320 * np.cos(np.radians(photos["lat"]))), \
        photos["alt_msl_m"]
    t = (1_000_000 * (10 + photos["t"])).astype(int)
    if capture:
        rows = [{"timestamp": int(t[k]), "seq": k, "lat": lat[k], "lon": lon[k], "alt": alt[k], "result": -1,
                 "q": [1.0, 0.0, 0.0, 0.0]} for k in range(len(t))]
        return write_ulog(path, {"camera_capture": rows})
    position = [{"timestamp": int(t[k] + dt), "lat": lat[k], "lon": lon[k], "alt": alt[k]}
                for k in range(len(t)) for dt in (-20_000, 20_000)]
    triggers = [{"timestamp": int(t[k]), "seq": k} for k in range(len(t))]
    return write_ulog(path, {"camera_trigger": triggers, "vehicle_global_position": position})


def test_a_survey_resumed_from_the_flight_log(cliff_flights, tmp_path, capsys):
    _, out = cliff_flights
    flown = _photos_csv(out / "flight-1" / "photos.csv")
    stop = 30                                           # the flight came home after its 29th photo
    log = _flight_log(tmp_path / "flight.ulg", {k: v[: stop - 1] for k, v in flown.items()})
    again = tmp_path / "resumed"
    assert main(["survey", str(CLIFF), "--out", str(again), "--gsd", "0.5", "--resume", str(out),
                 "--from-log", str(log)]) == 0
    assert f"resuming from photo {stop}" in capsys.readouterr().err
    r = json.loads((again / "summary.json").read_text())["survey"]
    assert r["first_photo"] == stop and r["photos_kept"] == stop - 1 and r["coverage"] >= 0.95


def test_the_log_of_the_second_flight_keeps_the_first_and_its_triggers_read_without_feedback(cliff_flights,
                                                                                                tmp_path):
    from optplan.photogrammetry import survey_spec

    _, out = cliff_flights
    flown = _photos_csv(out / "flight-2" / "photos.csv")
    first = json.loads((out / "flight-2" / "summary.json").read_text())["survey"]["first_photo"]
    log = _flight_log(tmp_path / "flight.ulg", {k: v[:10] for k, v in flown.items()}, capture=False)
    scene = apf.load_scene(CLIFF)
    resume = read_resume(out, None, scene, survey_spec(scene.survey, scene.source, gsd_cm=0.5), log)
    assert resume.first_photo == first + 10 and len(resume.photos) == first + 9


@pytest.mark.parametrize("kind", ["empty", "garbage", "elsewhere"])
def test_a_log_without_the_surveys_photos_is_bad_input(cliff_flights, tmp_path, capsys, kind):
    from tests.ulog import write_ulog

    _, out = cliff_flights
    log = tmp_path / "flight.ulg"
    if kind == "empty":
        write_ulog(log, {"vehicle_global_position": [{"timestamp": 1, "lat": 78.2, "lon": 15.6, "alt": 5.0}]})
    elif kind == "garbage":
        log.write_bytes(b"not a log at all" * 10)
    else:
        flown = _photos_csv(out / "flight-1" / "photos.csv")
        _flight_log(log, {k: v[:5] for k, v in flown.items()}, noise_m=50.0)
    assert main(["survey", str(CLIFF), "--out", str(tmp_path / "new"), "--gsd", "0.5", "--resume", str(out),
                 "--from-log", str(log)]) == 2
    err = capsys.readouterr().err
    assert ("--from-log" in err or "camera_capture" in err) and "Traceback" not in err


def test_every_flight_lands_at_the_second_site_the_scene_names():
    data = long_wall()
    data["goal"] = [8.0, 0.0, 2.5]                      # a landing site 8 m east of the take-off
    scene = apf.scene_from_dict(data, source="long-wall.yaml")
    result = survey(scene, max_flight_min=5.0, **SLOW)
    assert result.status is SurveyStatus.OK and len(result.flights) >= 2, result.reason
    for f in result.flights:
        sp = f.plan.setpoints
        np.testing.assert_allclose(sp.position[0], scene.start, atol=1e-6)
        np.testing.assert_allclose(sp.position[-1], scene.goal, atol=1e-6)
