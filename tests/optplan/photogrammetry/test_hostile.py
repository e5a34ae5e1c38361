"""Hostile survey input (issue 28, items 8, 9, 11 and 13), through ``optplan survey SCENE --out DIR`` and
``optplan.survey``: every bad section exits 2 naming its key before any folder is written; targets no camera can
see (inside a box, behind one, under the terrain) and degenerate ones are refused as input; pitches and overlaps
inside the documented ranges plan or are refused with the real reason; a refusal is printed once and its advice
names only what the user can set, with numbers that hold.

The scenes are small (a 6 m x 3 m box face, a survey of about half a second) so that every case stays fast.
"""

from __future__ import annotations

import copy
import json
import math
import random
import re

import numpy as np
import pytest
import yaml

import apf
from optplan import OptplanError, survey
from optplan.cli import main
from optplan.photogrammetry import CAMERAS, SurveyStatus, survey_spec
from optplan.pipeline import PlanSettings
from tests.common import SCENES

NAN, INF = float("nan"), float("inf")
P4P = {**CAMERAS["dji-p4p"].summary(), "shutter_s": 0.0005, "trigger": "cable"}   # its optics, fired by cable
P4P.pop("name")
FACE = [[-3, 10, 1], [3, 10, 1], [3, 10, 4], [-3, 10, 4]]
SMALL_WALL = {
    "name": "small-wall", "dimension": 3, "bounds": {"min": [-20, -20, 0], "max": [20, 20, 15]},
    "start": [0, 0, 2.5], "clearance": 1.5, "obstacles": [{"type": "box", "min": [-3, 10, 0], "max": [3, 11, 4]}],
    "survey": {"target": {"polygon": FACE}, "gsd_cm": 0.3, "pitches_deg": [0], "camera": P4P},
}
"""A 6 m x 3 m box face, one pass, a 1/2000 s shutter: planned in about half a second."""
FLYABLE = {"setpoints.csv", "trajectory.json", "photos.csv", "mission.plan"}


class _Dumper(yaml.SafeDumper):
    """Writes repeated values out (the scene loader refuses YAML aliases)."""

    def ignore_aliases(self, data):
        return True


def _scene(tmp_path, data, name="scene.yaml"):
    path = tmp_path / name
    path.write_text(yaml.dump(data, Dumper=_Dumper))
    return path


def _with(survey_change=None, **top):
    data = copy.deepcopy(SMALL_WALL)
    data.update(copy.deepcopy(top))
    for k, v in (survey_change or {}).items():
        data["survey"][k] = copy.deepcopy(v)
    return data


def _bad_input(tmp_path, capsys, data, key, *words, args=()):
    """``optplan survey`` exits 2 naming ``key``, with no traceback and no folder."""
    out = tmp_path / "out"
    code = main(["survey", str(_scene(tmp_path, data)), "--out", str(out), "--no-plot", *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert key in err, err
    for w in words:
        assert w in err, err
    assert "Traceback" not in err and "internal error" not in err
    assert not out.exists(), sorted(p.name for p in out.iterdir())
    return err


# -- item 8: a target no camera can see -----------------------------------------------------------------------------

@pytest.mark.parametrize("polygon, obstacles, where", [
    # the box's mid-plane: inside the box
    ([[-3, 10.5, 1], [3, 10.5, 1], [3, 10.5, 4], [-3, 10.5, 4]], [], "obstacles[0]"),
    # the wall's face, with a second box standing flush against it: behind that box
    (FACE, [{"type": "box", "min": [-4, 9, 0], "max": [4, 10, 5]}], "obstacles[1]"),
    # a face inside the second of three boxes
    ([[-3, -5, 1], [3, -5, 1], [3, -5, 4], [-3, -5, 4]],
     [{"type": "box", "min": [10, -10, 0], "max": [12, -8, 3]}, {"type": "box", "min": [-5, -6, 0], "max": [5, -4, 6]}],
     "obstacles[2]"),
    # inside a cylinder
    ([[-1, 5, 1], [1, 5, 1], [1, 5, 3], [-1, 5, 3]], [{"type": "cylinder", "center": [0, 5], "radius": 2,
                                                        "z": [0, 6]}], "obstacles[1]"),
])
def test_a_target_inside_or_behind_an_obstacle_is_bad_input(tmp_path, capsys, polygon, obstacles, where):
    data = _with({"target": {"polygon": polygon}}, obstacles=SMALL_WALL["obstacles"] + obstacles)
    err = _bad_input(tmp_path, capsys, data, "survey.target", where, "no photo can see")
    assert "nan" not in err.lower()


def _cliff():
    """The sea-cliff survey scene in smaller bounds (a DEM window of 80 m x 100 m: loaded in a fraction of a
    second)."""
    data = yaml.safe_load((SCENES / "sea-cliff-survey.yaml").read_text())
    data["obstacles"][0]["file"] = str(SCENES / "sea-cliff.tif")
    data.update(bounds={"min": [-70, -60, 0], "max": [10, 40, 60]}, start=[-30, -55, 7.9])
    return data


def test_a_target_under_the_terrain_is_bad_input(tmp_path, capsys):
    data = _cliff()
    data["survey"]["target"] = {"polygon": [[-20, -50, 0.2], [0, -50, 0.2], [0, -50, 1.2], [-20, -50, 1.2]]}
    _bad_input(tmp_path, capsys, data, "survey.target", "obstacles[0]", "no photo can see")


def test_a_target_partly_hidden_within_what_coverage_allows_still_plans(tmp_path):
    # 2 % of the face lies behind a thin box flush against it: the 95 % asked for can still be covered
    flush = {"type": "box", "min": [2.88, 9.5, 0], "max": [3.5, 10, 5]}
    scene = apf.scene_from_dict(_with(obstacles=SMALL_WALL["obstacles"] + [flush]), source=str(tmp_path / "s.yaml"))
    result = survey(scene)
    assert result.status in (SurveyStatus.OK, SurveyStatus.COVERAGE_SHORT), result.reason


def test_a_failed_survey_with_nothing_covered_prints_its_summary(tmp_path, capsys):
    # every view hidden by a screen between the lanes and the face: coverage 0, worst GSD undefined, no crash
    screen = {"type": "box", "min": [-8, 7.5, 0], "max": [8, 7.8, 14]}
    data = _with(obstacles=SMALL_WALL["obstacles"] + [screen])
    out = tmp_path / "out"
    code = main(["survey", str(_scene(tmp_path, data)), "--out", str(out), "--no-plot"])
    err = capsys.readouterr().err
    assert code == 1 and "FAILED" in err and "internal error" not in err, err
    assert not FLYABLE & {p.name for p in out.iterdir()}


# -- item 9: documented pitches and overlaps plan, or are refused for the real reason ----------------------------------

@pytest.mark.parametrize("args", [
    ["--overlap", "0.95,0.95"], ["--overlap", "0.95,0"], ["--overlap", "0,0.95"], ["--overlap", "0,0"],
    ["--pitches", "30"], ["--pitches", "-90"], ["--pitches", "0,-90"], ["--pitches", "30,-90"],
    ["--pitches", "-60"], ["--pitches", "30,0,-30,-90"],
])
def test_documented_pitches_and_overlaps_plan_or_say_why(tmp_path, capsys, args):
    out = tmp_path / "out"
    code = main(["survey", str(_scene(tmp_path, SMALL_WALL)), "--out", str(out), "--no-plot", *args])
    err = capsys.readouterr().err
    assert "max_speed" not in err and "vehicle" not in err and "internal error" not in err, err
    assert "nan" not in err.lower() and "Traceback" not in err, err
    if code == 0:
        summary = json.loads((out / "summary.json").read_text())
        assert summary["success"] and summary["survey"]["coverage"] >= 0.95
        ph = np.loadtxt(out / "photos.csv", delimiter=",", skiprows=1, ndmin=2)
        assert np.diff(ph[:, 0]).min() >= P4P["min_trigger_interval_s"]
    elif code == 1:
        summary = json.loads((out / "summary.json").read_text())
        assert not summary["success"] and not FLYABLE & {p.name for p in out.iterdir()}
    else:
        assert code == 2 and "survey.pitches_deg" in err and "sees no point of the target" in err, err
        assert not out.exists()


def test_a_pitch_that_sees_nothing_is_named_with_what_would_see():
    scene = apf.scene_from_dict(SMALL_WALL, source="wall.yaml")
    with pytest.raises(OptplanError, match=r"survey.pitches_deg\[1\] = -90.*sees no point of the target") as e:
        survey(scene, pitches_deg=(0, -90))
    assert "within 60 degrees" in str(e.value)


@pytest.mark.parametrize("side", [0.9, 0.95])
def test_a_high_overlap_plans_or_says_the_trajectory_strays(side):
    # 0.95 front on the 3 m face: lanes 0.74 m (0.9) or 0.42 m (0.95) apart, the lowest ones raised to the flight
    # band's floor would coincide: each distinct lane is flown once, every photo keeps the trigger interval; where
    # minimum snap cannot hold lanes that close, that is the reason given (never a vehicle with no speed)
    scene = apf.scene_from_dict(SMALL_WALL, source="wall.yaml")
    result = survey(scene, front=0.95, side=side)
    if side == 0.95 and result.status is SurveyStatus.NO_TRAJECTORY:
        assert "minimum snap's trajectory passes" in result.reason and "lower the overlap" in result.reason
        return
    assert result.status is SurveyStatus.OK, result.reason
    paths = [ln.path for ln in result.lanes.lanes]
    assert all(np.abs(a - b).max() > 0.01 for i, a in enumerate(paths) for b in paths[:i])
    assert np.diff(result.photos.t).min() >= P4P["min_trigger_interval_s"]
    assert result.summary()["survey"]["lanes"]["speed_mps"] >= 0.2
    stations = np.concatenate([ln.stations for ln in result.lanes.lanes])
    assert np.linalg.norm(result.photos.position - stations, axis=1).max() < 0.5 * min(result.lanes.lane_spacing_m)


# -- degenerate targets ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("target, key", [
    ({"polygon": [[0, 10, 2], [0.001, 10, 2], [0.001, 10, 2.001], [0, 10, 2.001]]}, "survey.target"),   # 1 mm
    ({"polygon": [[0, 10, 2], [1, 10, 2], [1, 10, 2.004], [0, 10, 2.004]]}, "survey.target"),         # a sliver
    ({"polygon": [[0, 10, 2], [1, 10, 2], [2, 10, 2]]}, "survey.target.polygon"),                    # collinear
    ({"polygon": [[0, 10, 2], [0, 10, 2], [0, 10, 2]]}, "survey.target.polygon"),                    # one point
    ({"polygon": [[-3, 0, 5], [3, 0, 5], [3, 6, 5], [-3, 6, 5]]}, "survey.target"),                  # flat: a roof
    ({"polygon": [[-3, 10, 1], [3, 10, 4], [3, 10, 1], [-3, 10, 4]]}, "survey.target.polygon"),      # a bow tie
    ({"polygon": [[-3, 10, 1], [3, 10, 1], [3, 10.4, 4], [-3, 10, 4]]}, "survey.target.polygon"),    # not planar
    ({"polygon": [[30, 10, 1], [36, 10, 1], [36, 10, 4], [30, 10, 4]]}, "survey.target"),            # outside bounds
    ({"polygon": [[15, 10, 1], [25, 10, 1], [25, 10, 4], [15, 10, 4]]}, "survey.target"),            # partly outside
    ({"polygon": [[-3, 10, 14], [3, 10, 14], [3, 10, 18], [-3, 10, 18]]}, "survey.target"),          # above the top
    ({"region": [[-3, 9], [3, 9], [3, 12]], "z": [0, 5]}, "survey.target"),                          # no terrain
])
def test_degenerate_targets_are_bad_input(tmp_path, capsys, target, key):
    err = _bad_input(tmp_path, capsys, _with({"target": target}), key)
    assert "nan" not in err.lower(), err


@pytest.mark.parametrize("target", [
    {"region": [[-60, -40], [-59.999, -40], [-59.999, -39.999], [-60, -39.999]], "z": [8, 38]},      # 1 mm region
    {"region": [[-60, -40], [0, -40], [0, 30], [-60, 30]], "z": [20, 20.0001]},                      # a 0.1 mm band
    {"region": [[-60, -40], [0, -40], [-30, -40]], "z": [8, 38]},                                    # collinear
    {"region": [[-60, -40], [0, 30], [0, -40], [-60, 30]], "z": [8, 38]},                            # a bow tie
    {"region": [[500, 500], [600, 500], [600, 600]], "z": [8, 38]},                                  # outside bounds
    {"region": [[-60, -40], [0, -40], [0, 30], [-60, 30]], "z": [38, 8]},                            # inverted band
    {"region": [[-60, -40], [0, -40], [0, 30], [-60, 30]], "z": [70, 200]},                          # above it all
    {"region": [[-60, -40], [0, -40], [0, 30], [-60, 30]], "z": [8, 38], "min_slope_deg": 89},        # none so steep
])
def test_degenerate_terrain_regions_are_bad_input(tmp_path, capsys, target):
    data = _cliff()
    data["survey"]["target"] = target
    err = _bad_input(tmp_path, capsys, data, "survey.target")
    assert "nan" not in err.lower(), err


# -- a generator of hostile survey sections --------------------------------------------------------------------------

_BAD_NUMBERS = [NAN, INF, -INF, -1.0, 0.0, 1e300, -1e300, "1.0", "x", True, None, [1.0], {"v": 1}]
_CAMERA_FIELDS = list(P4P)


def _each(name, values, change, key):
    """One case per value: ``(id, survey section change, key the error must name)``."""
    return [(f"{name}={v!r:.60}", change(v), key(v) if callable(key) else key) for v in values]


_REGION = [[-3, 9], [3, 9], [3, 12]]
_POLYGONS = [None, 5, "x", [[0, 10, 1]] * 2, [[0, 10, 1], [1, 10, 1], [1, 10]], [[0, 10, 1], [1, 10, 1], [1, 10, NAN]],
             [[0, 10, 1], [1, 10, INF], [1, 10, 2]], [[0, 10, 1], [1, 10, 1], [1, 10, "x"]],
             [[0, 10, 1], [1, 10, 1], [1, 10, True]], [[0, 10, 1], [1e300, 10, 1], [1, 10, 2]],
             [[0, 10, 1], [1, 10, 1], [1, 10, 2, 3]], [[0, 10, 1]] * 1001]


def _hostile_cases():
    """Every key with wrong types, NaN, inf, negative, huge and out-of-range values, bad targets, bad cameras."""
    not_zero = [v for v in _BAD_NUMBERS if not (isinstance(v, float) and v == 0.0)] + [1.5, 0.96, -0.01]
    cases = (
        _each("gsd_cm", _BAD_NUMBERS + [1e9, 101.0], lambda v: {"gsd_cm": v}, "survey.gsd_cm")
        + _each("front", not_zero, lambda v: {"overlap": {"front": v}}, "survey.overlap.front")
        + _each("side", not_zero, lambda v: {"overlap": {"side": v}}, "survey.overlap.side")
        + _each("overlap", ["x", 5, [0.7, 0.6], {"forward": 0.7}, None], lambda v: {"overlap": v}, "survey.overlap")
        + _each("pitches", [[], [NAN], [INF], [-91], [31], [0, 0], [0, "x"], "down", 5, [0, -10, -20, -30, -40],
                            [True], None, [[0]], [1e300]], lambda v: {"pitches_deg": v}, "survey.pitches_deg")
        + _each("coverage", _BAD_NUMBERS + [1.01], lambda v: {"coverage": v}, "survey.coverage")
        + _each("max_flight_min", [v for v in _BAD_NUMBERS if v is not None] + [1e9],     # None: no battery limit
                lambda v: {"max_flight_min": v}, "survey.max_flight_min")
        + _each("camera", ["gopro", 5, [], None, True], lambda v: {"camera": v}, "survey.camera")
        + _each("camera.image_width_px", [5472.5], lambda v: {"camera": {**P4P, "image_width_px": v}},
                "survey.camera.image_width_px")
        + _each("camera.iso", [100], lambda v: {"camera": {**P4P, "iso": v}}, "survey.camera.iso")
        + _each("target", [None, 5, "x", [], {}, {"box": 1}, {"polygon": FACE, "z": [0, 1]},
                           {"region": [[0, 0], [1, 0], [1, 1]]}], lambda v: {"target": v}, "survey.target")
        + _each("polygon", _POLYGONS, lambda v: {"target": {"polygon": v}}, "survey.target.polygon")
        + _each("region", [None, 5, [[0, 0], [1, 0]], [[0, 0], [1, 0], [1, NAN]], [[0, 0], [1, 0], [1, 1, 1]],
                           [[0, 0], [1e300, 0], [1, 1]]], lambda v: {"target": {"region": v, "z": [0, 5]}},
                "survey.target.region")
        + _each("z", [None, [5, 1], [1, 1], [NAN, 5], [0, INF], [0], [0, 1, 2], "x", [-1e300, 1e300]],
                lambda v: {"target": {"region": _REGION, "z": v}}, "survey.target.z")
        + _each("min_slope", [NAN, -1, 90, 95, "steep", None, INF],
                lambda v: {"target": {"region": _REGION, "z": [0, 5], "min_slope_deg": v}},
                "survey.target.min_slope_deg")
        + _each("lens", [24], lambda v: {"lens": v}, "survey.lens")
        + _each("target.x", [1], lambda v: {"target": {"polygon": FACE, "x": v}}, "survey.target.x"))
    for f in _CAMERA_FIELDS:
        cases += _each(f"camera.{f}", [NAN, INF, -1.0, 0.0, 1e300, 1e-300, "x", True, None, [1]],
                       lambda v, f=f: {"camera": {**P4P, f: v}}, f"survey.camera.{f}")
    return cases


_CASES = _hostile_cases()


@pytest.mark.parametrize("name, change, key", _CASES, ids=[c[0] for c in _CASES])
def test_hostile_survey_sections_exit_2_naming_the_key(tmp_path, capsys, name, change, key):
    _bad_input(tmp_path, capsys, _with(change), key)


def test_random_hostile_sections_exit_2(tmp_path, capsys):
    """Seeded random mixtures of good and bad values: each exits 2 or plans, never anything else."""
    rng = random.Random(28)
    for k in range(12):
        picks = rng.sample(_CASES, 2)
        data = _with()
        for _, change, _ in picks:
            data["survey"].update(copy.deepcopy(change))
        out = tmp_path / f"out{k}"
        code = main(["survey", str(_scene(tmp_path, data, f"s{k}.yaml")), "--out", str(out), "--no-plot"])
        err = capsys.readouterr().err
        assert code == 2 and "Traceback" not in err and "internal error" not in err, (picks, err)
        assert any(key in err for _, _, key in picks), (picks, err)
        assert not out.exists()


@pytest.mark.parametrize("args, key", [
    (["--gsd", "nan"], "survey.gsd_cm"), (["--gsd", "1e300"], "survey.gsd_cm"), (["--gsd", "-1"], "survey.gsd_cm"),
    (["--overlap", "0.96,0.5"], "survey.overlap.front"), (["--overlap", "nan,0.5"], "--overlap"),
    (["--pitches", "0,0"], "survey.pitches_deg"), (["--pitches", "nan"], "--pitches"),
    (["--pitches", "31"], "survey.pitches_deg"), (["--max-flight-min", "inf"], "survey.max_flight_min"),
    (["--max-flight-min", "0"], "survey.max_flight_min"), (["--camera", ""], "--camera"),
    (["--shutter", "0"], "--shutter"), (["--shutter", "nan"], "--shutter"), (["--shutter", "1e300"], "--shutter"),
])
def test_hostile_options_exit_2(tmp_path, capsys, args, key):
    _bad_input(tmp_path, capsys, SMALL_WALL, key, args=args)


# -- item 11: the Python API raises the package's own exceptions -------------------------------------------------

def _wall():
    return apf.scene_from_dict(SMALL_WALL, source="wall.yaml")


@pytest.mark.parametrize("call", [
    lambda: survey(_wall(), foo=1),
    lambda: survey(_wall(), gsd=1),
    lambda: survey(_wall(), target={"polygon": FACE}),
    lambda: survey(_wall(), source="x"),
    lambda: survey(None),
    lambda: survey(123),
    lambda: survey([1, 2, 3]),
    lambda: survey(b"scene.yaml"),
    lambda: survey(SCENES / "paper-3d.yaml"),
    lambda: survey(_wall(), spec="x"),
    lambda: survey(_wall(), spec={"gsd_cm": 1}),
    lambda: survey(_wall(), spec=survey_spec(SMALL_WALL["survey"], "wall.yaml"), gsd_cm=1.0),
    lambda: survey(_wall(), settings="fast"),
    lambda: survey(_wall(), settings=PlanSettings(minsnap=None)),
    lambda: survey(_wall(), vehicle=5),
    lambda: survey(_wall(), gsd_cm="fine"),
    lambda: survey(_wall(), gsd_cm=NAN),
    lambda: survey(_wall(), front=[0.7]),
    lambda: survey(_wall(), pitches_deg="down"),
    lambda: survey(_wall(), pitches_deg=0),
    lambda: survey(_wall(), camera=3),
    lambda: survey(_wall(), camera={"focal_mm": 8}),
    lambda: survey(_wall(), coverage=2),
    lambda: survey(_wall(), max_flight_min=-1),
    lambda: survey(_wall(), shutter_s=-1),
    lambda: survey_spec(SMALL_WALL["survey"], "wall.yaml", foo=1),
    lambda: survey_spec(SMALL_WALL["survey"], 5),
])
def test_bad_calls_raise_the_packages_own_errors(call):
    with pytest.raises((OptplanError, apf.SceneError)):
        call()


def test_overrides_take_lists_as_the_scene_file_does():
    spec = survey_spec(SMALL_WALL["survey"], "wall.yaml", pitches_deg=[0, -20], shutter_s=0.001)
    assert spec.pitches_deg == (0, -20) and spec.camera.shutter_s == 0.001
    assert spec.camera.focal_mm == P4P["focal_mm"]


# -- item 13: a refusal printed once, its advice something the user can set --------------------------------------

def test_the_too_long_refusal_is_printed_once_and_its_advice_holds(tmp_path, capsys):
    # the small wall with a slow shutter: lanes held by the blur limit; a battery of a few seconds
    data = _with({"camera": {**P4P, "shutter_s": 0.002}})
    path = _scene(tmp_path, data)
    out = tmp_path / "out"
    assert main(["survey", str(path), "--out", str(out), "--no-plot", "--max-flight-min", "0.1"]) == 1
    err = capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    reason = summary["reason"]
    assert summary["status"] == SurveyStatus.TOO_LONG.value
    assert err.count("a flight may take") == 1, err
    assert "--shutter" in reason and "survey.camera.shutter_s" in reason, reason
    speed = summary["survey"]["lanes"]["speed_mps"]
    m = re.search(r"held by the blur limit.*?--shutter ([0-9.e-]+),.*?would let them fly ([0-9.]+) m/s", reason)
    assert m, reason
    assert f"{speed:.2f} m/s" in reason
    shutter, promised = float(m.group(1)), float(m.group(2))
    assert shutter < 0.002 and promised > speed
    # the advice taken: the lanes fly at the promised speed
    again = tmp_path / "again"
    main(["survey", str(path), "--out", str(again), "--no-plot", "--shutter", str(shutter)])
    capsys.readouterr()
    faster = json.loads((again / "summary.json").read_text())["survey"]["lanes"]["speed_mps"]
    assert faster == pytest.approx(promised, abs=0.01)


def test_a_lane_speed_held_by_the_trigger_interval_advises_less_overlap(tmp_path):
    # the default 1/2000 s shutter on the small wall: the 2 s trigger interval holds the lanes, not the blur
    scene = apf.scene_from_dict(SMALL_WALL, source=str(tmp_path / "s.yaml"))
    result = survey(scene, front=0.9, max_flight_min=0.05)
    assert result.status is SurveyStatus.TOO_LONG
    assert "trigger interval" in result.reason and "overlap" in result.reason, result.reason
    assert "shutter" not in result.reason, result.reason


def test_every_refusal_is_printed_once(tmp_path, capsys):
    data = _with({"camera": {**P4P, "shutter_s": 0.5}})            # PHOTO_LIMITS: blur at any speed
    out = tmp_path / "out"
    assert main(["survey", str(_scene(tmp_path, data)), "--out", str(out), "--no-plot"]) == 1
    err = capsys.readouterr().err
    reason = json.loads((out / "summary.json").read_text())["reason"]
    assert err.count(reason) == 1, err
    assert "--shutter" in reason and math.isfinite(float(re.search(r"--shutter ([0-9.e-]+)", reason).group(1)))


def test_a_battery_too_short_for_the_transits_alone_is_refused_before_any_trajectory():
    # 0.95 both ways: 5 lanes of 14 m at 0.3 m/s; a 3-second battery cannot even reach the face and come back
    scene = apf.scene_from_dict(SMALL_WALL, source="wall.yaml")
    result = survey(scene, front=0.95, side=0.9, max_flight_min=0.05)
    assert result.status is SurveyStatus.TOO_LONG, result.reason
    assert "to reach its lane 0 and come back" in result.reason and "take off nearer the face" in result.reason
    assert result.plan is None and "minsnap" not in result.timings_s
    seconds = float(re.search(r"needs ([0-9.]+) s to reach", result.reason).group(1))
    assert seconds > 0.9 * 0.05 * 60 * 0.8


