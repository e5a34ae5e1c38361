"""Issue 28 on the command line: bounded options refused with exit 2 naming the option, the bound and a sensible
value; suggestions for a mistyped command or a missing scene; an empty scene file said to be empty; help texts that
match the README and the code; a figure that cannot be written is an error, never "wrote"; the smoother's
experimental solvers listed apart, and a failed smoothing's reason printed."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import optplan.smoother.smoother as smoother_module
from optplan.cli import build_parser, main
from optplan.minsnap.settings import MIN_LIMIT_USAGE
from optplan.planners.settings import AutoSettings
from optplan.smoother import available_solvers
from optplan.smoother.settings import MAX_POINTS
from optplan.smoother.solvers import EXPERIMENTAL
from tests.common import REPO, SCENES

PAPER_2D = str(SCENES / "paper-2d.yaml")
README = (REPO / "README.md").read_text()


def _sub(name: str):
    return build_parser()._subparsers._group_actions[0].choices[name]


# --------------------------------------------------------------------------------------------- bounded options
@pytest.mark.parametrize("value", ["1e-9", "0", "-1", "0.05", "1.0001", "nan", "inf", "-inf", "1e-300", "1e300"])
def test_limit_usage_out_of_its_bounds_exits_2_naming_the_option(tmp_path, capsys, value):
    out = tmp_path / "o"
    assert main(["plan", PAPER_2D, "--out", str(out), "--limit-usage", value]) == 2
    err = capsys.readouterr().err
    assert "--limit-usage" in err and f"from {MIN_LIMIT_USAGE:g} to 1" in err and "e.g. 0.95" in err
    assert not out.exists()


@pytest.mark.parametrize("value", ["1000000", "0", "2", "-3", str(MAX_POINTS + 1), "99999999999999999999"])
def test_points_out_of_its_bounds_exits_2_naming_the_option(tmp_path, capsys, value):
    out = tmp_path / "o"
    assert main(["plan", PAPER_2D, "--out", str(out), "--points", value]) == 2
    err = capsys.readouterr().err
    assert f"--points = {int(value)}" in err and f"in 3..{MAX_POINTS}" in err and "e.g. 100" in err
    assert not out.exists()


def test_the_help_states_the_bounds():
    text = " ".join(_sub("plan").format_help().split())
    assert f"3..{MAX_POINTS}" in text and f"{MIN_LIMIT_USAGE:g} <= F <= 1" in text


# ------------------------------------------------------------------------------------------------ suggestions
def _typos(word: str) -> list[str]:
    """A letter dropped, doubled, or two swapped."""
    out = {word[:i] + word[i + 1:] for i in range(len(word))} | {word[:i] + word[i] + word[i:] for i in
                                                                  range(len(word))}
    out |= {word[:i] + word[i + 1] + word[i] + word[i + 2:] for i in range(len(word) - 1)}
    return sorted(t for t in out if t != word)


COMMANDS = sorted(_sub.__globals__["build_parser"]()._subparsers._group_actions[0].choices)


@pytest.mark.parametrize("command", COMMANDS)
def test_a_mistyped_command_gets_did_you_mean(capsys, command):
    for typo in _typos(command):
        if typo in COMMANDS:
            continue
        with pytest.raises(SystemExit) as refused:
            main([typo])
        err = capsys.readouterr().err
        assert refused.value.code == 2 and "invalid choice" in err, typo
        if len(command) >= 5:      # a short word's typo may be as close to another command (solvers / survey)
            assert "did you mean '" in err, typo


def test_plann_gets_plan_and_a_choice_gets_its_closest(capsys):
    for argv, hint in ((["plann"], "did you mean 'plan'?"), (["chek"], "did you mean 'check'?"),
                       (["plan", PAPER_2D, "--planner", "serch"], "did you mean 'search'?"),
                       (["plan", PAPER_2D, "--yaw", "velocty"], "did you mean 'velocity'?")):
        with pytest.raises(SystemExit) as refused:
            main(argv)
        assert refused.value.code == 2 and hint in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["qqqqqq"])
    assert "did you mean" not in capsys.readouterr().err


def test_a_missing_scene_gets_did_you_mean(capsys):
    assert main(["plan", str(SCENES / "paper3d.yaml")]) == 2
    err = capsys.readouterr().err
    assert f"no such file; did you mean {SCENES / 'paper-3d.yaml'}?" in err
    assert main(["check", str(SCENES / "rotorpy-grid-forrest.yaml")]) == 2
    assert "did you mean" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["", "# nothing here\n", "\n   \n", "---\n"])
def test_an_empty_scene_file_says_it_is_empty(tmp_path, capsys, text):
    f = tmp_path / "empty.yaml"
    f.write_text(text)
    assert main(["check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "the file is empty" in err and "expected a mapping with bounds, start, goal and clearance" in err
    assert "NoneType" not in err


# ------------------------------------------------------------------------------------------------- help texts
def test_the_planner_help_describes_auto_as_the_code_runs_it_and_the_readme_says():
    help_text = " ".join(next(a.help for a in _sub("plan")._actions if "--planner" in a.option_strings).split())
    assert "grid" not in help_text
    assert AutoSettings().order == ("sz", "search", "mip")
    assert "auto (the default: the paper's safe zone first, then a lazy roadmap search, then moving independent " \
           "points only where both fail)" in help_text
    assert "walks the paper's safe zone first" in README and "then searches a lazy roadmap, and runs moving" in \
        " ".join(README.split()) and "independent points only where both fail" in " ".join(README.split())
    for choice, words in (("sz", "the paper's safe zone"), ("mip", "moving independent points"),
                          ("search", "the lazy roadmap search")):
        assert f"{choice} ({words})" in help_text
    assert "`--planner auto|sz|mip|search`" in README


def test_the_yaw_help_matches_the_readme():
    help_text = " ".join(next(a.help for a in _sub("plan")._actions if "--yaw" in a.option_strings).split())
    readme = " ".join(README.split())
    assert "velocity (the default: along the path 1 m ahead of the vehicle)" in help_text
    assert "`velocity` points along the path 1 m ahead of the vehicle" in readme
    assert "fixed (one heading" in help_text and "`fixed` holds one heading" in readme
    assert "look-at (towards a target" in help_text and "`look-at` points at a target" in readme


def test_the_smoother_help_offers_what_works_and_names_the_experimental_ones():
    help_text = " ".join(next(a.help for a in _sub("plan")._actions
                              if "--smoother-solver" in a.option_strings).split()).replace("- ", "-")
    offered, experimental = help_text.split("experimental", 1)
    assert all(name in offered for name in available_solvers())
    assert all(name in experimental and name not in offered for name in EXPERIMENTAL)


def test_solvers_lists_the_experimental_ones_apart(capsys):
    assert main(["solvers", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)["smoother"]
    assert found["available"] == list(available_solvers())
    assert set(found["experimental"]) == set(available_solvers(experimental=True)) - set(available_solvers())
    assert found["max_time_s"] > 0
    assert main(["solvers"]) == 0
    text = capsys.readouterr().out
    first = text.splitlines()[0]
    assert first.startswith("smoother (--smoother-solver): ipopt (default)")
    assert not any(name in first for name in EXPERIMENTAL) and "experimental smoother solvers" in text


# ------------------------------------------------------------------------------------------ the smoother's reason
def test_an_experimental_solver_at_its_time_cap_says_why(tmp_path, capsys, monkeypatch, caplog):
    """``--smoother-solver sqpmethod-qrqp`` ran for minutes and said only "solver failed"; now every smoothing stops at
    its time cap and the plan prints the solver's own status (a fake clock: 100 s a reading, so the cap is over at
    the first iteration)."""
    solver = next((n for n in ("sqpmethod-qrqp", "sqpmethod-osqp") if n in available_solvers(experimental=True)),
                  None)
    if solver is None:
        pytest.skip("no sqpmethod plugin loads here")
    now = iter(range(0, 10**9, 100))
    monkeypatch.setattr(smoother_module, "_clock", lambda: float(next(now)))
    code = main(["plan", PAPER_2D, "--out", str(tmp_path / "o"), "--smoother-solver", solver.upper(), "--points",
                 "20", "--no-plot"])
    err = capsys.readouterr().err
    assert code in (0, 1)
    assert f"smoother {solver}: the smoother reached its time cap: kept the planner's path ({solver} stopped at " \
           "the time cap of 30 s" in err and "User_Requested_Stop" in err
    assert f"{solver} is experimental" in caplog.text


# ------------------------------------------------------------------------------------------- field --plot
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
def test_field_plot_to_a_full_device_is_an_error_not_wrote(capsys):
    created = Path("/dev/full.png")
    existed = created.exists()
    assert main(["field", PAPER_2D, "--plot", "/dev/full"]) == 2
    captured = capsys.readouterr()
    assert "wrote" not in captured.out
    assert "--plot = '/dev/full': cannot be written (No space left on device)" in captured.err
    assert created.exists() == existed           # matplotlib once wrote /dev/full.png instead and said "wrote"


def test_field_plot_where_no_file_can_be_written(tmp_path, capsys):
    (tmp_path / "a-file").write_text("x")
    for target, reason in ((tmp_path, "Is a directory"), (tmp_path / "a-file" / "x.png", "cannot be written"),
                           (tmp_path / "field.txt", "matplotlib cannot write a .txt file")):
        assert main(["field", PAPER_2D, "--plot", str(target)]) == 2
        captured = capsys.readouterr()
        assert "wrote" not in captured.out and "--plot" in captured.err and reason in captured.err, captured.err
    assert not (tmp_path / "field.txt").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_field_plot_writes_exactly_the_file_named(tmp_path, capsys):
    target = tmp_path / "field"                  # no suffix: PNG, under that very name
    assert main(["field", PAPER_2D, "--plot", str(target)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {target}"
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not (tmp_path / "field.png").exists()


def test_random_option_values_run_or_are_refused_before_any_work(tmp_path, capsys, monkeypatch):
    """Seeded random --points and --limit-usage: out of bounds, exit 2 naming the option before planning; within,
    the plan would run (stopped here at the planner: nothing of the pipeline is exercised)."""
    import numpy as np

    import optplan.pipeline

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(optplan.pipeline, "plan", stop)
    rng = np.random.default_rng(7)
    for _ in range(25):
        points = int(rng.choice([-1, 1]) * 10 ** rng.uniform(0, 7))
        usage = float(rng.choice([-1, 1]) * 10 ** rng.uniform(-12, 1))
        code = main(["plan", PAPER_2D, "--out", str(tmp_path / "o"), "--points", str(points), "--limit-usage",
                     repr(usage), "--no-plot"])
        err = capsys.readouterr().err
        if 3 <= points <= MAX_POINTS and MIN_LIMIT_USAGE <= usage <= 1:
            assert code == 130, err                   # reached plan(), stopped there
        else:
            assert code == 2 and ("--points" in err or "--limit-usage" in err), err
    assert not (tmp_path / "o" / "summary.json").exists()


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
def test_plan_out_on_a_device_is_refused(capsys):
    for out in ("/dev/full", "/dev/full/x"):
        assert main(["plan", PAPER_2D, "--out", out, "--no-plot"]) == 2
        assert f"--out = '{out}'" in capsys.readouterr().err


def _single_value_options() -> list[tuple[str, list[str], str]]:
    """Every single-value option of every command, with the positional arguments and required options the command
    needs besides (dummies: the probe must fail at parsing, before any of them is read)."""
    subs = build_parser()._subparsers._group_actions[0].choices
    out = []
    for name, sub in sorted(subs.items()):
        needed = [x for a in sub._actions if not a.option_strings and a.nargs in (None, "+") for x in ["x"]]
        needed += [x for a in sub._actions if a.option_strings and a.required for x in [a.option_strings[-1], "x"]]
        out += [(name, needed, a.option_strings[-1]) for a in sub._actions if a.nargs is None and a.option_strings]
    return out


@pytest.mark.parametrize(("command", "needed", "option"), _single_value_options())
def test_an_option_given_double_dash_as_its_value_exits_2(command, needed, option, capsys):
    """``--rate=--``: argparse hands ``[]`` on where one value was expected (an internal error in ``export`` once);
    every single-value option of every command refuses it before any work."""
    with pytest.raises(SystemExit) as e:
        main([command, *needed, f"{option}=--"])
    assert e.value.code == 2
    assert f"{option}: expected one argument, got '--'" in capsys.readouterr().err
