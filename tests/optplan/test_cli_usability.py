"""The command line as people type it: negative vector values, names in any case, ``-v`` after the command,
suggestions for typos, ``--version``, the default folder of ``compare`` and the words of ``plan``'s summary."""

from __future__ import annotations

import json
import subprocess
import sys
from importlib.metadata import version

import pytest
import yaml

from optplan.cli import _join_negative_values, build_parser, main
from tests.common import ROTORPY_WORLDS, SCENES

PILLAR = next(p for p in ROTORPY_WORLDS if p.stem == "pillar")


# ---------------------------------------------------------------------------------------------------- 1. negatives
def test_vector_values_may_begin_with_a_minus_sign(capsys):
    assert main(["check", str(PILLAR), "--start", "-3,0,1", "--goal", "2,0,1.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["start"] == [-3.0, 0.0, 1.0]
    assert main(["check", str(PILLAR), "--start", "-3,0,1", "--goal", "-.5,-4,1.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["goal"] == [-0.5, -4.0, 1.5]


def test_every_option_with_a_value_takes_a_negative_one():
    parser = build_parser()
    argv = _join_negative_values(parser, ["export", "t.json", "--look-at", "-1,2,3", "--home", "-33.9,151.2,10",
                                          "--fixed-yaw", "-90", "--out", "x.csv"])
    args = parser.parse_args(argv)
    assert (args.look_at, args.home, args.fixed_yaw) == ("-1,2,3", "-33.9,151.2,10", -90.0)
    args = parser.parse_args(_join_negative_values(parser, ["plan", "s.yaml", "--look-at", "-1,-2,1"]))
    assert args.look_at == "-1,-2,1"
    assert _join_negative_values(parser, ["plan", "-v", "s.yaml"]) == ["plan", "-v", "s.yaml"]   # a flag stays


# ---------------------------------------------------------------------------------------------------- 2. any case
def test_names_are_read_in_any_case(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), "--planner", "SZ", "--qp-solver", "osqp",
                 "--smoother-solver", "IPOPT", "--points", "30", "--no-plot"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["planner_requested"] == "sz" and summary["smoothed"]["solver"] == "ipopt"
    assert "ACTIVE-SET" not in capsys.readouterr().err


def test_an_unknown_name_still_lists_the_choices(tmp_path, capsys):
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(tmp_path / "o"), "--qp-solver", "gurobi-x"]) == 2
    err = capsys.readouterr().err
    assert "--qp-solver = 'gurobi-x': not available here: choose one of" in err
    assert "ACTIVE-SET" in err and "OSQP" in err
    with pytest.raises(SystemExit) as refused:
        main(["plan", str(SCENES / "paper-2d.yaml"), "--planner", "astar"])
    assert refused.value.code == 2
    assert "invalid choice" in (err := capsys.readouterr().err) and "'sz'" in err and "'search'" in err


# ---------------------------------------------------------------------------------------------------- 3. -v, typos
def test_verbose_before_and_after_the_command_add_up():
    parser = build_parser()
    args = parser.parse_args(["plan", "s.yaml", "-v"])
    assert args.verbose + args.verbose_after == 1
    args = parser.parse_args(["-v", "check", "s.yaml", "-v"])
    assert args.verbose + args.verbose_after == 2
    assert parser.parse_args(["solvers", "-vv"]).verbose_after == 2


def test_check_accepts_v_after_the_command(capsys):
    assert main(["check", str(SCENES / "paper-2d.yaml"), "-v"]) == 0
    assert "ok: scene 'paper-2d'" in capsys.readouterr().out


def test_a_mistyped_option_gets_a_suggestion(capsys):
    with pytest.raises(SystemExit) as refused:
        main(["plan", str(SCENES / "paper-2d.yaml"), "--planer", "sz"])
    assert refused.value.code == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments: --planer sz" in err and "did you mean --planner?" in err
    assert err.splitlines()[-1].startswith("optplan plan: error:")
    with pytest.raises(SystemExit):
        main(["stream", "t.json", "--dryrun"])
    assert "did you mean --dry-run?" in capsys.readouterr().err


def test_version():
    done = subprocess.run([sys.executable, "-m", "optplan.cli", "--version"], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0 and done.stdout.strip() == f"optplan {version('optplan')}"


# ---------------------------------------------------------------------------------------------------- 4. compare
def test_compare_without_out_writes_under_out_not_the_tracked_results(tmp_path, monkeypatch, capsys):
    suite = tmp_path / "suite.yaml"
    suite.write_text(yaml.safe_dump({"name": "my suite", "scenes": [{"file": str(SCENES / "paper-2d.yaml")}],
                                     "methods": [{"label": "straight",
                                                  "callable": "tests.comparisons.methods:straight"}]}))
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    code = main(["compare", str(suite), "--jobs", "1", "--no-progress"])
    assert code == 0, capsys.readouterr().err
    assert (work / "out" / "compare-my-suite" / "results.csv").exists()
    assert not (work / "comparisons").exists()
    with pytest.raises(SystemExit):
        main(["compare", "--help"])
    assert "out/compare-<suite name>/" in " ".join(capsys.readouterr().out.split())


# ---------------------------------------------------------------------------------------------------- 5. plan words
def test_plan_summary_says_ok_the_planner_auto_chose_and_counts_obstacles(tmp_path, capsys):
    assert main(["plan", str(SCENES / "trap-2d.yaml"), "--out", str(tmp_path / "t"), "--no-plot"]) == 0
    err = capsys.readouterr().err
    assert "optplan plan: ok; planner auto -> search (sz: stuck in a local minimum" in err
    assert "3 obstacles" in err and "ok: ok" not in err
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(tmp_path / "p"), "--no-plot", "--no-minsnap",
                 "--planner", "sz"]) == 0
    err = capsys.readouterr().err
    assert "optplan plan: ok: path only (minimum snap skipped, so no setpoints); planner sz;" in err
    assert "ok: ok" not in err


def test_one_obstacle_is_singular(tmp_path, capsys):
    scene = tmp_path / "one.yaml"
    scene.write_text("name: one\ndimension: 2\nbounds: {min: [0, 0], max: [10, 10]}\nstart: [1, 5]\n"
                     "goal: [9, 5]\nclearance: 0.3\nobstacles:\n  - {type: box, min: [4, 3], max: [6, 4]}\n")
    assert main(["check", str(scene)]) == 0
    assert "2-D, 1 obstacle," in capsys.readouterr().out
    assert main(["plan", str(scene), "--out", str(tmp_path / "o"), "--no-plot", "--no-smooth", "--no-minsnap"]) == 0
    assert "(2-D, 1 obstacle)" in capsys.readouterr().err


def test_a_start_inside_a_box_is_said_to_be_inside(capsys):
    assert main(["check", str(SCENES / "paper-2d.yaml"), "--start", "3.75,5"]) == 2
    err = capsys.readouterr().err
    assert "start = [3.75, 5.0]: is inside obstacles[0] (box), 0.75 m from its surface" in err
    assert "-0.750" not in err
