"""``optplan fly``: exit codes 0 (flown), 1 (failed flight), 2 (bad input); trajectory file or plan folder."""

from __future__ import annotations

import json

import pytest

from optplan.cli import main
from tests.common import SCENES
from tests.optplan.fly.trajectories import rest_to_rest

SCENE = str(SCENES / "paper-3d.yaml")


def test_bad_input_exits_2(tmp_path, capsys):
    assert main(["fly", str(tmp_path / "missing.json"), "--scene", SCENE]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["fly", str(tmp_path), "--scene", SCENE]) == 2          # a folder without trajectory.json
    assert "trajectory.json" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{}")
    assert main(["fly", str(tmp_path / "bad.json"), "--scene", SCENE]) == 2


def test_fly_folder_and_file(tmp_path, capsys):
    pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra) is not installed")
    rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.5).save(tmp_path / "trajectory.json")
    png = tmp_path / "flight.png"
    assert main(["fly", str(tmp_path), "--scene", SCENE, "--json", "--plot", str(png)]) == 0
    out = capsys.readouterr()
    summary = json.loads(out.out)
    assert summary["status"] == "ok" and summary["collision"] is False
    assert summary["tracking_error_mean_m"] < 0.1 and png.is_file()
    assert "clearance as flown" in out.err

    rest_to_rest([1.5, 3.5, 1], [5.0, 3.5, 1], 3.0).save(tmp_path / "wall.json")
    assert main(["fly", str(tmp_path / "wall.json"), "--scene", SCENE]) == 1
    assert "collision" in capsys.readouterr().err
