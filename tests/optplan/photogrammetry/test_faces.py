"""Surveys on ground that is not the shipped cliff's (comparisons/survey_faces.py): over seeded rough toes the
survey never refuses for the ground alone, and a benched quarry face, a bay and a face with a buttress in front
survey too; every lane keeps the ground clearance over the ground beneath it (the judge on what is flown)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import apf
from comparisons.survey_faces import SHAPES, rough_toe, survey_scene
from optplan import SurveyStatus, survey
from optplan.cli import main
from optplan.setpoints import read_setpoints_csv

SEEDS = (1, 2, 3, 4, 5)


def _check(result) -> None:
    assert result.status is SurveyStatus.OK, result.reason
    assert result.coverage.fraction >= result.spec.coverage
    scene, sp = result.scene, result.plan.setpoints
    assert apf.judge_path(scene, sp.position).ok                 # clearance and the ground rule, but the take-off
    ground = scene.obstacles[0]
    need = max(scene.clearance, scene.ground_clearance)
    for lane in result.lanes.lanes:                              # every lane point, run-in and run-out included
        assert np.all(lane.path[:, 2] - ground.height(lane.path[:, :2]) >= need)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_rough_toe_never_refuses_the_survey(tmp_path, seed):
    """The target's lowest band 3 m up, over bumps of up to 2 m: the lowest lane rises over the ground under it."""
    _check(survey(survey_scene(tmp_path, f"rough-{seed}", rough_toe(seed), z=(3.0, 14.0))))


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_faces_of_other_shapes_survey(tmp_path, shape):
    _check(survey(survey_scene(tmp_path, shape, SHAPES[shape])))


def test_a_rough_toe_through_the_command_line(tmp_path, capsys):
    scene = survey_scene(tmp_path, "rough-cli", rough_toe(11), z=(3.0, 14.0))
    out = tmp_path / "out"
    assert main(["survey", str(scene), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is True and summary["survey"]["coverage"] >= 0.95
    sp = read_setpoints_csv(out / "setpoints.csv")
    assert apf.judge_path(apf.load_scene(scene), sp.position).ok


def test_a_refusal_says_where_and_its_picture_marks_it(tmp_path, capsys, saved_figures):
    """A fence in front of the box wall blocks the lowest lane: the reason gives the place in ENU and latitude and
    longitude, summary.json records it, and survey.png has every panel drawn, the place starred in each, and the
    whole reason in its heading."""
    import yaml

    from tests.common import SCENES
    from tests.figures import assert_nothing_cut

    data = yaml.safe_load((SCENES / "wall-survey.yaml").read_text())
    data["obstacles"].append({"type": "box", "min": [3.0, -38, 0], "max": [3.2, 9, 25]})
    scene = tmp_path / "fence.yaml"
    scene.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(["survey", str(scene), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "m ENU (lat 46.5" in err and "obstacles[1] (box)" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    at = summary["survey"]["refused_at"]
    assert len(at["enu_m"]) == 3 and 46 < at["lat"] < 47
    fig = next(f for f in saved_figures if len(f.axes) >= 3)
    panels = [a for a in fig.axes if a.get_xlabel().startswith("s along the face")]
    assert len(panels) == 3
    for ax in panels:
        assert "refused here" in ax.get_legend_handles_labels()[1]
        x0, x1 = ax.get_xlim()
        assert x1 - x0 > 1.0                      # data drawn (the empty panel's axes were -0.04 .. 0.04)
    assert summary["reason"] in fig._suptitle.get_text().replace("\n", " ")
    assert_nothing_cut(fig)


@pytest.mark.parametrize("camera", ["sony-a6000-16mm", "zenmuse-p1-35mm"])
def test_a_rough_toe_with_the_other_shipped_cameras(tmp_path, camera):
    _check(survey(survey_scene(tmp_path, f"rough-{camera}", rough_toe(3), z=(3.0, 14.0), camera=camera)))


def test_a_run_in_shortens_where_rock_stands_beyond_the_target(tmp_path):
    """A pillar beyond the box wall's end, where the lanes run out past their last station: the run-outs are
    shortened to their clear part and the survey flies (it was refused, LANE_BLOCKED); the stations are all kept."""
    import yaml

    from tests.common import SCENES

    data = yaml.safe_load((SCENES / "wall-survey.yaml").read_text())
    plain = survey(apf.scene_from_dict(data, source="wall"))
    data["obstacles"].append({"type": "box", "min": [13.0, -11.0, 0], "max": [14.0, -6.5, 25]})
    result = survey(apf.scene_from_dict(data, source="wall + pillar"))
    assert result.status is SurveyStatus.OK, result.reason
    assert len(result.photos) == len(plain.photos)
    assert any(ln.path[:, 0].max() < 12.0 for ln in result.lanes.lanes)       # some run-out cut before the pillar
    assert apf.judge_path(result.scene, result.plan.setpoints.position).ok
