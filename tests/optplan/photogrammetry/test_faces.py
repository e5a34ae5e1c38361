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
