"""The scene file's survey section: read, validated, refused with the file, the key and the value."""

from __future__ import annotations

import pytest
import yaml

import apf
from optplan import InputError, plan, survey
from optplan.photogrammetry import survey_spec
from optplan.photogrammetry.spec import PolygonTarget, RegionTarget
from tests.common import SCENES, SHIPPED_SCENES, SURVEY_SCENES

WALL = yaml.safe_load((SCENES / "wall-survey.yaml").read_text())


def test_a_survey_scene_needs_no_goal_and_plan_sends_it_to_survey():
    scene = apf.scene_from_dict(WALL, source="wall.yaml")
    assert scene.survey is not None and (scene.goal == scene.start).all()
    assert apf.scene_from_dict(scene.to_dict()).survey == scene.survey
    with pytest.raises(InputError, match="optplan survey"):
        plan(scene)
    no_goal = {k: v for k, v in WALL.items() if k not in ("goal", "survey")}
    with pytest.raises(apf.SceneError, match="goal.*required"):
        apf.scene_from_dict(no_goal)


def test_shipped_survey_scenes_are_the_ones_with_a_survey_section():
    assert [p.stem for p in SURVEY_SCENES] == ["sea-cliff-survey", "wall-survey"]
    assert all(apf.load_scene(p).survey is None for p in SHIPPED_SCENES if "terrain" not in p.read_text())


def test_the_section_is_read_with_its_defaults():
    spec = survey_spec(WALL["survey"], "wall.yaml")
    assert isinstance(spec.target, PolygonTarget) and spec.gsd_m == 0.005 and spec.pitches_deg == (0, -20)
    spec = survey_spec({"target": {"region": [[0, 0], [1, 0], [1, 1]], "z": [0, 5]}, "gsd_cm": 2}, "s.yaml",
                       front=0.8, camera="sony-a6000-16mm")
    assert isinstance(spec.target, RegionTarget) and spec.target.min_slope_deg == 40
    assert (spec.front, spec.side, spec.coverage, spec.camera.name) == (0.8, 0.65, 0.95, "sony-a6000-16mm")


@pytest.mark.parametrize("change, key", [
    ({"gsd_cm": 0}, "survey.gsd_cm"),
    ({"gsd_cm": "fine"}, "survey.gsd_cm"),
    ({"overlap": {"front": 1.2}}, "survey.overlap.front"),
    ({"overlap": {"forward": 0.7}}, "survey.overlap"),
    ({"pitches_deg": [0, -100]}, "survey.pitches_deg"),
    ({"pitches_deg": []}, "survey.pitches_deg"),
    ({"coverage": 0}, "survey.coverage"),
    ({"max_flight_min": -5}, "survey.max_flight_min"),
    ({"reserve": -0.1}, "survey.reserve"),
    ({"reserve": 1.0}, "survey.reserve"),
    ({"reserve": "some"}, "survey.reserve"),
    ({"camera": "hasselblad"}, "survey.camera"),
    ({"lens": 24}, "survey.lens"),
    ({"target": {"polygon": [[0, 0, 0], [1, 0, 0]]}}, "survey.target.polygon"),
    ({"target": {"polygon": [[0, 0, 0], [1, 0, 0], [1, 0, "x"]]}}, "survey.target.polygon[2]"),
    ({"target": {"region": [[0, 0], [1, 0], [1, 1]], "z": [5, 1]}}, "survey.target.z"),
    ({"target": {"region": [[0, 0], [1, 0], [1, 1]], "z": [0, 5], "min_slope_deg": 95}},
     "survey.target.min_slope_deg"),
    ({"target": {"box": 3}}, "survey.target"),
])
def test_bad_values_are_refused_with_their_key(change, key):
    with pytest.raises(InputError) as e:
        survey_spec({**WALL["survey"], **change}, "wall.yaml")
    assert e.value.source == "wall.yaml" and e.value.key == key


def test_targets_that_are_no_face_are_refused(tmp_path):
    def refused(target, words):
        scene = apf.scene_from_dict({**WALL, "survey": {**WALL["survey"], "target": target}}, source="wall.yaml")
        with pytest.raises(InputError, match=words):
            survey(scene)

    refused({"polygon": [[-10, 10, 1], [10, 10, 1], [10, 10, 10], [-10, 10.5, 10]]}, "planar")
    refused({"polygon": [[-10, 10, 1], [10, 10, 10], [10, 10, 1], [-10, 10, 10]]}, "simple polygon")
    refused({"polygon": [[-10, -10, 12], [10, -10, 12], [10, 10, 12], [-10, 10, 12]]}, "mean slope")
    refused({"region": [[-10, -10], [10, -10], [10, 10]], "z": [0, 10]}, "neither")


def test_optplan_check_checks_the_survey_section(tmp_path, capsys):
    from optplan.cli import main

    assert main(["check", str(SCENES / "wall-survey.yaml")]) == 0
    out = capsys.readouterr().out
    assert "survey: 190 m^2 of face at 90 degrees, 0.5 cm/px with sony-a6000-16mm from 17.4 m" in out
    bad = tmp_path / "wall.yaml"
    bad.write_text(yaml.safe_dump({**WALL, "survey": {**WALL["survey"], "gsd_cm": -1}}))
    assert main(["check", str(bad)]) == 2
    assert "survey.gsd_cm" in capsys.readouterr().err
