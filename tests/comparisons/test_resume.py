"""``optplan compare SUITE --out DIR --resume`` after the suite changed: the rows of cells no longer in the suite
leave ``results.csv`` and ``report.md`` (and are kept in ``results.previous.csv``), the rows of cells still in it
stay as they were, only the missing or edited cells run, a row whose stored result is malformed runs again, and the
run says what it dropped. Fast scenes and user methods (a straight line, a failure) so that each case runs in
about a second."""

from __future__ import annotations

import csv
import random
import re
from pathlib import Path

import pytest

from comparisons.runner import COLUMNS, read_results
from optplan.cli import main

STRAIGHT = "  - {{label: {label}, callable: 'tests.comparisons.methods:straight', options: {{points: {points}}}}}\n"
CRASH = "  - {label: crash, callable: 'tests.comparisons.methods:crash'}\n"
OPEN = ("  - scene: {{name: {name}, dimension: 2, bounds: {{min: [0, 0], max: [4, 4]}}, start: [0.5, 0.5], "
        "goal: [{gx}, 3.5], clearance: 0.2}}\n")
WINDOW = "  - {{family: window, dimension: 2, seeds: [{seeds}]}}\n"


def _text(scenes: list[str], methods: list[str], name: str = "r") -> str:
    return f"name: {name}\ntime_budget_s: 20\nscenes:\n" + "".join(scenes) + "methods:\n" + "".join(methods)


BASE_SCENES = [OPEN.format(name="a", gx=3.5), OPEN.format(name="b", gx=3.0), WINDOW.format(seeds="1, 2")]
BASE_METHODS = [STRAIGHT.format(label="line", points=5), STRAIGHT.format(label="line9", points=9), CRASH]
BASE = _text(BASE_SCENES, BASE_METHODS)

CHANGES = {   # name: (the suite after the change, cells that must run again, cells dropped for good)
    "a scene removed": (_text(BASE_SCENES[1:], BASE_METHODS), set(), {"a|line", "a|line9", "a|crash"}),
    "a method removed": (_text(BASE_SCENES, BASE_METHODS[:2]), set(),
                         {"a|crash", "b|crash", "window-2d-s1|crash", "window-2d-s2|crash"}),
    "a seed changed": (_text(BASE_SCENES[:2] + [WINDOW.format(seeds="1, 3")], BASE_METHODS),
                       {"window-2d-s3|line", "window-2d-s3|line9", "window-2d-s3|crash"},
                       {"window-2d-s2|line", "window-2d-s2|line9", "window-2d-s2|crash"}),
    "a method option changed": (_text(BASE_SCENES, [STRAIGHT.format(label="line", points=7)] + BASE_METHODS[1:]),
                                {"a|line", "b|line", "window-2d-s1|line", "window-2d-s2|line"}, set()),
    "a method renamed": (_text(BASE_SCENES, [STRAIGHT.format(label="segment", points=5)] + BASE_METHODS[1:]),
                         {"a|segment", "b|segment", "window-2d-s1|segment", "window-2d-s2|segment"},
                         {"a|line", "b|line", "window-2d-s1|line", "window-2d-s2|line"}),
    "a scene edited": (_text([OPEN.format(name="a", gx=2.5)] + BASE_SCENES[1:], BASE_METHODS),
                       {"a|line", "a|line9", "a|crash"}, set()),
    "scenes and methods reordered": (_text(BASE_SCENES[::-1], BASE_METHODS[::-1]), set(), set()),
    "a scene and a method added": (_text(BASE_SCENES + [OPEN.format(name="c", gx=3.5)],
                                         BASE_METHODS + [STRAIGHT.format(label="line3", points=3)]),
                                   {"c|line", "c|line9", "c|crash", "a|line3", "b|line3", "window-2d-s1|line3",
                                    "window-2d-s2|line3", "c|line3"}, set()),
    "everything but one scene removed": (_text(BASE_SCENES[1:2], BASE_METHODS[:1]), set(),
                                         {c for c in [f"{s}|{m}" for s in ("a", "b", "window-2d-s1", "window-2d-s2")
                                                      for m in ("line", "line9", "crash")] if c != "b|line"}),
    "the suite renamed": (_text(BASE_SCENES, BASE_METHODS, name="renamed"), set(), set()),
}


def _compare(capsys, suite: Path, out: Path, *extra: str) -> tuple[int, str]:
    code = main(["compare", str(suite), "--out", str(out), "--jobs", "1", "--no-progress", *extra])
    return code, capsys.readouterr().err


def _cells(path: Path) -> set[str]:
    return {r["cell"] for r in read_results(path)}


def _kept(err: str) -> tuple[int, int, int]:
    m = re.search(r"(\d+) cells run \((\d+) kept from before, (\d+) rows? dropped", err)
    assert m, err
    return int(m[1]), int(m[2]), int(m[3])


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """The base suite run once; each test resumes a copy of its folder."""
    import contextlib
    import io

    root = tmp_path_factory.mktemp("base")
    suite = root / "suite.yaml"
    suite.write_text(BASE)
    with contextlib.redirect_stderr(io.StringIO()):
        assert main(["compare", str(suite), "--out", str(root / "out"), "--jobs", "2", "--no-progress"]) == 0
    assert len(read_results(root / "out" / "results.csv")) == 12
    return root / "out"


def _copy(first_run: Path, tmp_path: Path) -> Path:
    import shutil

    out = tmp_path / "out"
    shutil.copytree(first_run, out)
    return out


@pytest.mark.parametrize("change", list(CHANGES))
def test_resume_after_the_matrix_changed(first_run, tmp_path, capsys, change):
    text, rerun, gone = CHANGES[change]
    out = _copy(first_run, tmp_path)
    before = {r["cell"]: r for r in read_results(out / "results.csv")}
    suite = tmp_path / "suite.yaml"
    suite.write_text(text)
    code, err = _compare(capsys, suite, out, "--resume")
    assert code == 0, err
    rows = read_results(out / "results.csv")
    cells = [r["cell"] for r in rows]
    assert len(cells) == len(set(cells))
    from comparisons.runner import cells_of
    from comparisons.suite import load_suite

    wanted = {c.cell_id for c in cells_of(load_suite(suite))}
    assert set(cells) == wanted                                   # no stale row, no missing cell
    assert not gone & set(cells)
    unchanged = wanted - rerun - (wanted - set(before))
    for cell in unchanged:                                        # kept as they were (results and all)
        row = next(r for r in rows if r["cell"] == cell)
        for key in ("status", "success", "error", "path", "path_length_m", "wall_time_s", "machine", "cell_hash"):
            assert row[key] == before[cell][key], (cell, key)
    ran, kept, dropped = _kept(err)
    assert ran == len(wanted) - len(unchanged) and kept == len(unchanged)
    assert dropped == len(set(before) - unchanged), err
    if dropped:
        assert (out / "results.previous.csv").read_text() == (first_run / "results.csv").read_text()
    report = (out / "report.md").read_text()
    for cell in gone:
        scene, method = cell.split("|")
        if not any(c.startswith(f"{scene}|") for c in cells):
            assert f"### {scene}" not in report, cell
        if not any(c.endswith(f"|{method}") for c in cells):
            assert f"| {method} |" not in report, cell
    assert f"{len(wanted)} cells:" in report


def test_resume_with_nothing_to_run_still_drops_the_stale_rows(first_run, tmp_path, capsys, caplog):
    """Only removals: no cell runs, and results.csv and report.md are still rewritten without the stale rows."""
    out = _copy(first_run, tmp_path)
    suite = tmp_path / "suite.yaml"
    suite.write_text(_text(BASE_SCENES[:1], BASE_METHODS[:2]))
    code, err = _compare(capsys, suite, out, "--resume")
    assert code == 0, err
    assert _kept(err) == (0, 2, 10)
    assert _cells(out / "results.csv") == {"a|line", "a|line9"}
    report = (out / "report.md").read_text()
    assert "2 cells: 1 scenes x 2 methods" in report and "crash" not in report and "window" not in report
    assert "10 of cells no longer in the suite" in caplog.text and "results.previous.csv" in caplog.text
    assert "use --resume" not in caplog.text


def test_resume_twice_changes_nothing_more(first_run, tmp_path, capsys):
    out = _copy(first_run, tmp_path)
    suite = tmp_path / "suite.yaml"
    suite.write_text(CHANGES["a seed changed"][0])
    assert _compare(capsys, suite, out, "--resume")[0] == 0
    text = (out / "results.csv").read_text()
    report = (out / "report.md").read_text()
    code, err = _compare(capsys, suite, out, "--resume")
    assert code == 0 and _kept(err) == (0, 12, 0), err
    assert (out / "results.csv").read_text() == text and (out / "report.md").read_text() == report


def test_positions_follow_the_suite(first_run, tmp_path, capsys):
    """Kept rows take the suite's current scene and method order (and name), so the report sorts them as run now."""
    out = _copy(first_run, tmp_path)
    suite = tmp_path / "suite.yaml"
    suite.write_text(CHANGES["scenes and methods reordered"][0].replace("name: r", "name: moved"))
    assert _compare(capsys, suite, out, "--resume")[0] == 0
    rows = {r["cell"]: r for r in read_results(out / "results.csv")}
    assert rows["window-2d-s1|crash"]["scene_index"] == "0" and rows["window-2d-s1|crash"]["method_index"] == "0"
    assert rows["window-2d-s2|line9"]["scene_index"] == "1" and rows["window-2d-s2|line9"]["method_index"] == "1"
    assert rows["a|line"]["scene_index"] == "3" and rows["a|line"]["method_index"] == "2"
    assert {r["suite"] for r in rows.values()} == {"moved"}
    report = (out / "report.md").read_text()
    assert report.index("### window-2d-s1") < report.index("### window-2d-s2") < report.index("### b") \
        < report.index("### a")
    assert sum(1 for r in rows.values() if r["scene_def"]) == 4     # each scene drawn once, whichever row kept it


def test_a_kept_scene_keeps_its_drawing_when_the_row_that_held_it_is_dropped(first_run, tmp_path, capsys):
    """scene_def is stored on the first row of a scene only: dropping that row must not lose the scene's figure."""
    out = _copy(first_run, tmp_path)
    holders = {r["cell"] for r in read_results(out / "results.csv") if r["scene_def"]}
    suite = tmp_path / "suite.yaml"
    methods = [m for m in BASE_METHODS if not any(f"|{lbl}" in c for c in holders
                                                  for lbl in [re.search(r"label: ([\w]+)", m)[1]])]
    assert methods and len(methods) < len(BASE_METHODS)
    suite.write_text(_text(BASE_SCENES, methods))
    assert _compare(capsys, suite, out, "--resume")[0] == 0
    rows = read_results(out / "results.csv")
    assert {r["scene"] for r in rows if r["scene_def"]} == {r["scene"] for r in rows}


# ---------------------------------------------------------------------------------------------------- malformed rows
def _edit(results: Path, cell: str, values: dict[str, str]) -> None:
    rows = read_results(results)
    for r in rows:
        if r["cell"] == cell:
            r.update(values)
    with open(results, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


MALFORMED = [
    {"status": ""}, {"success": "yes"}, {"success": "maybe"}, {"success": ""}, {"path": "[[1, 2], [3]]"},
    {"path": "not json"}, {"path": '{"a": 1}'}, {"trajectory": "[[1, 2], ["}, {"path_length_m": "abc"},
    {"wall_time_s": "1,5"}, {"min_clearance_m": "[]"}, {"scene_index": "x"}, {"method_index": "1.5"},
    {"path_points": "many"}, {"obstacles": "-"}, {"dimension": "7"}, {"kind": "ompl"}, {"scene": "elsewhere"},
    {"method": "other"}, {"flight": "{broken"}, {"flight": "[1, 2]"}, {"feasible": "sometimes"},
    {"scene_def": "{broken"}, {"scene_def": '{"bounds": 7}'}, {"points": "many"}, {"segments": "1e400x"},
]


@pytest.mark.parametrize("group", range(3))
def test_malformed_rows_of_current_cells_run_again(first_run, tmp_path, capsys, caplog, group):
    """Each damage of MALFORMED on a cell of its own (a third of them per run): exactly those cells run again,
    the warning names each one with the column, and the rows run again are the fresh ones."""
    out = _copy(first_run, tmp_path)
    fresh = {r["cell"]: r for r in read_results(first_run / "results.csv")}
    damage = dict(zip(sorted(fresh), MALFORMED[group::3], strict=False))
    for cell, values in damage.items():
        _edit(out / "results.csv", cell, values)
    suite = tmp_path / "suite.yaml"
    suite.write_text(BASE)
    code, err = _compare(capsys, suite, out, "--resume")
    assert code == 0, err
    assert _kept(err) == (len(damage), 12 - len(damage), len(damage)), err
    assert f"{len(damage)} malformed (" in caplog.text
    shown = re.search(r"malformed \((.*?)\)(;|$| \(the)", caplog.text)[1]
    first = sorted(damage, key=[r["cell"] for r in read_results(first_run / "results.csv")].index)[:3]
    for cell in first:                          # the warning names the first three, each with its column
        assert f"{cell} ({next(iter(damage[cell]))}: " in shown, (cell, shown)
    rows = {r["cell"]: r for r in read_results(out / "results.csv")}
    assert len(rows) == 12
    for cell in damage:
        for key in ("status", "success", "path", "path_length_m", "scene", "method", "kind", "dimension"):
            assert rows[cell][key] == fresh[cell][key], (cell, key)


def test_random_damage_is_rerun_and_nothing_else(first_run, tmp_path, capsys):
    """Seeded random damage to random columns of random rows: exactly the damaged cells that a check can tell run
    again; every other row stays as it was."""
    rng = random.Random(28)
    junk = ["x", "nan?", "[[", "{}", "1e999e", "true1", "-", "🙂", "[[1,2],[3,4]", '{"x":1}', "0x10", "1 2"]
    checked = ["status", "success", "path", "trajectory", "path_length_m", "wall_time_s", "min_clearance_m",
               "scene_index", "method_index", "path_points", "obstacles", "dimension", "kind", "scene", "method",
               "flight", "feasible", "duration_s", "solve_time_s"]
    out = _copy(first_run, tmp_path)
    before = {r["cell"]: r for r in read_results(out / "results.csv")}
    damaged = set()
    for cell in rng.sample(sorted(before), 5):
        key, value = rng.choice(checked), rng.choice(junk)
        if key == "status":                  # any text is a status: only an empty one is malformed
            value = ""
        if key == "flight" and value.startswith("{") and value.endswith("}"):
            continue                         # a JSON mapping is a flight record
        if cell in damaged or before[cell][key] == value:
            continue
        _edit(out / "results.csv", cell, {key: value})
        damaged.add(cell)
    suite = tmp_path / "suite.yaml"
    suite.write_text(BASE)
    code, err = _compare(capsys, suite, out, "--resume")
    assert code == 0, err
    assert _kept(err) == (len(damaged), 12 - len(damaged), len(damaged)), (damaged, err)
    after = {r["cell"]: r for r in read_results(out / "results.csv")}
    for cell in set(before) - damaged:
        assert after[cell]["wall_time_s"] == before[cell]["wall_time_s"], cell


def test_duplicate_rows_of_a_cell_keep_the_last(first_run, tmp_path, capsys):
    out = _copy(first_run, tmp_path)
    rows = read_results(out / "results.csv")
    extra = dict(rows[3], status="ok", wall_time_s="0.125")
    with open(out / "results.csv", "a", newline="", encoding="utf-8") as fh:
        csv.DictWriter(fh, fieldnames=COLUMNS).writerow(extra)
    suite = tmp_path / "suite.yaml"
    suite.write_text(BASE)
    code, err = _compare(capsys, suite, out, "--resume")
    assert code == 0 and _kept(err) == (0, 12, 1), err
    after = [r for r in read_results(out / "results.csv") if r["cell"] == rows[3]["cell"]]
    assert len(after) == 1 and after[0]["wall_time_s"] == "0.125"


def test_the_committed_results_are_well_formed():
    """Every row the runs of comparisons/results wrote passes the checks (no false alarm on real rows)."""
    from comparisons.runner import row_problem
    from tests.common import REPO

    files = sorted((REPO / "comparisons" / "results").glob("*/results.csv"))
    assert files
    for f in files:
        for r in read_results(f):
            assert row_problem(r) is None, (f, r["cell"], row_problem(r))


def test_the_report_drops_the_figures_of_what_left_the_suite(first_run, tmp_path, capsys):
    """A scene sheet an earlier report drew (more scenes then) and this one does not link is removed; files the
    report does not write stay."""
    out = _copy(first_run, tmp_path)
    figures = out / "figures"
    (figures / "scenes-2.png").write_bytes((figures / "scenes-1.png").read_bytes())
    (figures / "scenes-10.png").write_bytes(b"old")
    (figures / "mine.png").write_bytes(b"a user's own")
    (figures / "notes.txt").write_text("a user's own")
    suite = tmp_path / "suite.yaml"
    suite.write_text(_text(BASE_SCENES[:1], BASE_METHODS))
    assert _compare(capsys, suite, out, "--resume")[0] == 0
    report = (out / "report.md").read_text()
    assert "figures/scenes-1.png" in report and "scenes-2" not in report
    assert sorted(p.name for p in figures.iterdir()) == ["mine.png", "notes.txt", "scenes-1.png", "times.png"]


# ---------------------------------------------------------------------------------------------------- optplan matrix
MATRIX_BASE = {"planners": "sz, search", "solvers": "none, ipopt", "points": "20"}


def _matrix(planners: str, solvers: str, points: str) -> str:
    return ("name: mx\ntime_budget_s: 60\nscenes:\n" + OPEN.format(name="a", gx=3.5) + f"matrix: {{planners: "
            f"[{planners}], smoother_solvers: [{solvers}], points: [{points}], qp_solvers: [none]}}\n")


@pytest.fixture(scope="module")
def matrix_run(tmp_path_factory):
    import contextlib
    import io

    root = tmp_path_factory.mktemp("matrix")
    suite = root / "suite.yaml"
    suite.write_text(_matrix(**MATRIX_BASE))
    with contextlib.redirect_stderr(io.StringIO()):
        assert main(["compare", str(suite), "--out", str(root / "out"), "--jobs", "2", "--no-progress"]) == 0
    return root / "out"


@pytest.mark.parametrize("change, expect", [
    ({"solvers": "none"}, {"a|optplan sz", "a|optplan search"}),
    ({"points": "25"}, {"a|optplan sz", "a|optplan search", "a|optplan sz+ipopt/25", "a|optplan search+ipopt/25"}),
    ({"planners": "search"}, {"a|optplan search", "a|optplan search+ipopt/20"}),
    ({"planners": "search, sz"}, {"a|optplan sz", "a|optplan search", "a|optplan sz+ipopt/20",
                                   "a|optplan search+ipopt/20"}),
], ids=["smoother solver removed", "points changed", "planner removed", "planners reordered"])
def test_resume_after_the_optplan_matrix_changed(matrix_run, tmp_path, capsys, change, expect):
    out = _copy(matrix_run, tmp_path)
    before = {r["cell"]: r for r in read_results(out / "results.csv")}
    suite = tmp_path / "suite.yaml"
    suite.write_text(_matrix(**{**MATRIX_BASE, **change}))
    code, err = _compare(capsys, suite, out, "--resume")
    assert code == 0, err
    rows = {r["cell"]: r for r in read_results(out / "results.csv")}
    assert set(rows) == expect
    kept = expect & set(before)
    assert _kept(err) == (len(expect - kept), len(kept), len(set(before) - kept))
    for cell in kept:
        assert rows[cell]["wall_time_s"] == before[cell]["wall_time_s"]
    report = (out / "report.md").read_text()
    for cell in set(before) - expect:
        assert f"| {cell.split('|')[1]} |" not in report
