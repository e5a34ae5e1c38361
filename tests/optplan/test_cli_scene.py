"""``optplan check`` and ``optplan field`` on every shipped scene and RotorPy world; bad input exits non-zero."""

import json

import pytest

from optplan.cli import main
from tests.common import ROTORPY_ENDPOINTS, ROTORPY_WORLDS


def endpoint_args(path):
    start, goal = ROTORPY_ENDPOINTS[path.stem]
    # the "--start=..." form (optplan also accepts "--start -1,2,1", tests/optplan/test_cli_usability.py)
    return ["--start=" + ",".join(map(str, start)), "--goal=" + ",".join(map(str, goal))]


def test_check_shipped(shipped_scene_path, capsys):
    assert main(["check", str(shipped_scene_path)]) == 0
    assert "ok" in capsys.readouterr().out


@pytest.mark.parametrize("path", ROTORPY_WORLDS, ids=lambda p: p.stem)
def test_check_and_field_rotorpy(path, tmp_path, capsys):
    assert main(["check", str(path), *endpoint_args(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["dimension"] == 3 and summary["start_clearance_m"] >= 0.3
    assert main(["field", str(path), *endpoint_args(path), "--plot", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").exists()


def test_field_shipped(shipped_scene_path, tmp_path):
    out = tmp_path / "field.png"
    assert main(["field", str(shipped_scene_path), "--plot", str(out)]) == 0
    assert out.stat().st_size > 10_000


def test_bad_scene_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("dimension: 2\nbounds: {min: [0, 0], max: [5, 5]}\nstart: [1, 1]\ngoal: [4, 4]\n"
                   "clearance: -1\n")
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "clearance" in err and "-1" in err


def test_bad_vector_option_exits_2(capsys):
    assert main(["check", str(ROTORPY_WORLDS[0]), "--start", "a,b,c", "--goal", "1,2,3"]) == 2
    assert "--start" in capsys.readouterr().err


def test_rotorpy_world_without_endpoints_exits_2(capsys):
    assert main(["check", str(ROTORPY_WORLDS[0])]) == 2
    assert "--start" in capsys.readouterr().err
