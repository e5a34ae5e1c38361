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
    assert main(["fly", str(tmp_path)]) == 2                              # a folder without summary.json
    assert "is not an `optplan plan` output folder" in capsys.readouterr().err
    rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.5).save(tmp_path / "t.json")
    assert main(["fly", str(tmp_path / "t.json")]) == 2                   # a bare trajectory carries no scene
    assert "give --scene FILE" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{}")
    assert main(["fly", str(tmp_path / "bad.json"), "--scene", SCENE]) == 2


def test_fly_file(tmp_path, capsys):
    pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra) is not installed")
    rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.5).save(tmp_path / "trajectory.json")
    png = tmp_path / "flight.png"
    assert main(["fly", str(tmp_path / "trajectory.json"), "--scene", SCENE, "--json", "--plot", str(png)]) == 0
    out = capsys.readouterr()
    summary = json.loads(out.out)
    assert summary["status"] == "ok" and summary["collision"] is False
    assert summary["tracking_error_mean_m"] < 0.1 and png.is_file()
    assert "clearance as flown" in out.err

    rest_to_rest([1.5, 3.5, 1], [5.0, 3.5, 1], 3.0).save(tmp_path / "wall.json")
    assert main(["fly", str(tmp_path / "wall.json"), "--scene", SCENE]) == 1
    assert "collision" in capsys.readouterr().err


def test_the_simulator_is_chosen_with_sim(tmp_path, capsys):
    pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra) is not installed")
    rest_to_rest([1, 2, 1], [2, 6, 1.5], 3.5).save(tmp_path / "trajectory.json")
    summaries = {}
    for name in ("casadi", "rotorpy"):
        assert main(["fly", str(tmp_path / "trajectory.json"), "--scene", SCENE, "--json", "--sim", name]) == 0
        summaries[name] = json.loads(capsys.readouterr().out)
    assert summaries["casadi"]["simulator"] == "casadi" and summaries["rotorpy"]["simulator"] == "rotorpy"
    assert summaries["casadi"]["tracking_error_max_m"] == pytest.approx(summaries["rotorpy"]["tracking_error_max_m"],
                                                                        abs=1e-3)
    assert main(["fly", str(tmp_path / "trajectory.json"), "--scene", SCENE, "--sim", "gazebo"]) == 2
    assert "simulator" in capsys.readouterr().err
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(tmp_path / "p"), "--sim", "rotorpy"]) == 2
    assert "only used with --fly" in capsys.readouterr().err and not (tmp_path / "p").exists()


def test_fly_of_an_output_folder_flies_its_setpoints_in_its_scene(tmp_path, monkeypatch):
    """`optplan fly OUTDIR` takes the scene from summary.json and flies OUTDIR/setpoints.csv (here look-at), the
    heading PX4 is sent."""
    import numpy as np

    import optplan.fly
    from optplan.setpoints import read_setpoints_csv

    pytest.importorskip("rotorpy", reason="RotorPy (the `sim` extra) is not installed")
    out = tmp_path / "plan"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), "--no-plot", "--yaw", "look-at",
                 "--look-at", "5,9,1"]) == 0
    seen = {}
    real = optplan.fly.fly

    def spy(trajectory, scene, vehicle, settings, *, setpoints):
        seen.update(scene=scene, setpoints=setpoints)
        return real(trajectory, scene, vehicle, settings, setpoints=setpoints)

    monkeypatch.setattr(optplan.fly, "fly", spy)
    assert main(["fly", str(out)]) == 0
    sp = read_setpoints_csv(out / "setpoints.csv")
    assert seen["scene"].name == "paper-2d"
    np.testing.assert_array_equal(seen["setpoints"].yaw, sp.yaw)
    np.testing.assert_array_equal(seen["setpoints"].yaw_rate, sp.yaw_rate)
    assert main(["fly", str(out), "--clearance", "0.1"]) == 2           # the folder's scene is flown as planned
