"""Adding a planner, an output format and an obstacle type is one module and one registry line each: the toy ones of
``tests/optplan/toy_plugins.py`` are registered and run end to end through the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from apf.obstacles import TYPES
from apf.plugins import Registry, UnknownPlugin
from optplan.cli import main
from optplan.planners import METHODS
from optplan.setpoints import FORMATS, read_setpoints_csv

TOY = "tests.optplan.toy_plugins"


@pytest.fixture
def toys():
    lines = ((METHODS, "line", f"{TOY}:PLANNER"), (FORMATS, "track", f"{TOY}:FORMAT"), (TYPES, "cube", f"{TOY}:Cube"))
    for registry, name, line in lines:
        registry.register(name, line)           # the one line each
    yield
    for registry, name, _ in lines:
        registry.unregister(name)


def _scene(tmp_path, cube_y: float):
    scene = {"name": "toy", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [20, 10, 8]},
             "start": [1, 5, 3], "goal": [19, 5, 3], "clearance": 0.5,
             "obstacles": [{"type": "cube", "center": [10, cube_y, 3], "edge": 1.0}]}
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(scene))
    return path


def test_a_toy_planner_format_and_obstacle_type_run_through_the_cli(toys, tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["plan", str(_scene(tmp_path, cube_y=8.0)), "--planner", "LINE", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is True and summary["planner"] == "line"
    track = tmp_path / "flight.track"
    assert main(["export", str(out), "--out", str(track)]) == 0           # the format told by its suffix
    coords = np.array(json.loads(track.read_text())["coordinates"])
    np.testing.assert_allclose(coords, read_setpoints_csv(out / "setpoints.csv").position)
    assert "wrote" in capsys.readouterr().out


def test_the_judge_holds_for_a_plug_in_planner(toys, tmp_path, capsys):
    """The straight line through the cube is refused by exact geometry, whatever the planner claims."""
    out = tmp_path / "plan"
    assert main(["plan", str(_scene(tmp_path, cube_y=5.0)), "--planner", "line", "--out", str(out)]) != 0
    assert "clearance" in capsys.readouterr().err
    assert not (out / "setpoints.csv").exists()


def test_unregistered_names_are_refused_with_the_choices(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan", "scenes/paper-3d.yaml", "--planner", "line"])
    assert e.value.code == 2 and "auto" in capsys.readouterr().err
    assert main(["check", str(_scene(tmp_path, cube_y=8.0))]) == 2
    assert "unknown obstacle type" in capsys.readouterr().err


def test_a_registry_reads_names_in_any_case_and_refuses_a_second_line():
    reg = Registry("thing", {"alpha": 1, "Beta": f"{TOY}:FORMAT"})
    assert reg["ALPHA"] == 1 and reg["beta"] is reg["Beta"] and reg["beta"].suffixes == (".track",)
    assert reg.names == ("alpha", "Beta") and "BETA" in reg
    with pytest.raises(ValueError, match="registered already"):
        reg.register("ALPHA", 2)
    with pytest.raises(UnknownPlugin, match="choose one of alpha, Beta"):
        reg["gamma"]


def test_a_line_says_what_it_needs_without_importing_it():
    from apf.plugins import Line

    reg = Registry("thing", {"here": Line(f"{TOY}:FORMAT", requires="numpy"),
                             "missing": Line("no_such_module_xyz:THING", requires="no_such_module_xyz")})
    assert reg.installed("HERE") and not reg.installed("missing") and not reg.installed("other")
    with pytest.raises(ValueError, match="module:attribute"):
        Line("no-colon")
