"""Nothing unsafe gets out of ``optplan compare``: no earlier results lost, no stale rows kept, no worker left
behind, no file written outside the output folder, no unbounded generator, no traceback for bad input."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from comparisons import runner
from comparisons.runner import COLUMNS, read_results, run_suite
from comparisons.suite import load_suite
from optplan.cli import main
from optplan.errors import InputError
from tests.common import REPO

STRAIGHT = "methods:\n  - {label: straight, callable: 'tests.comparisons.methods:straight'}\n"
OPEN = ("  - scene: {{name: open-2d, dimension: 2, bounds: {{min: [0, 0], max: [4, 4]}}, start: [0.5, 0.5], "
        "goal: {goal}, clearance: 0.2}}\n")
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
CLI = [sys.executable, "-c", "import sys; from optplan.cli import main; sys.exit(main(sys.argv[1:]))"]


def _suite(tmp_path: Path, text: str, name: str = "suite.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _fake_results(path: Path, n: int, tag: str) -> str:
    """A results.csv of ``n`` complete rows; returns its text."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for i in range(n):
            w.writerow({**dict.fromkeys(COLUMNS, ""), "suite": tag, "cell": f"{tag}-{i}|m", "scene": f"{tag}-{i}",
                        "scene_index": i, "method_index": 0, "method": "m", "kind": "callable", "status": "ok",
                        "machine": "test machine"})
    return path.read_text()


def _run_cli(args: list[str], capsys) -> tuple[int, str]:
    code = main(args)
    return code, capsys.readouterr().err


def _no_traceback(err: str) -> None:
    assert "Traceback" not in err and err.splitlines()[-1].startswith("optplan compare: error: "), err


# ---------------------------------------------------------------------------------------------------- earlier results
def test_a_bad_scheduler_touches_no_file(tmp_path, capsys):
    suite = _suite(tmp_path, "name: s\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n" + STRAIGHT)
    out = tmp_path / "out"
    current = _fake_results(out / "results.csv", 3, "current")
    previous = _fake_results(out / "results.previous.csv", 72, "previous")
    for _ in range(2):
        code, err = _run_cli(["compare", str(suite), "--out", str(out), "--no-progress", "--scheduler", "bogus"],
                             capsys)
        assert code == 2
        _no_traceback(err)
        assert "--scheduler" in err and "bogus" in err
    assert (out / "results.csv").read_text() == current
    assert (out / "results.previous.csv").read_text() == previous
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "results.previous.csv"]


def test_an_unreachable_scheduler_is_a_message(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(runner, "_CONNECT_TIMEOUT_S", 1.0)
    suite = _suite(tmp_path, "name: s\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n" + STRAIGHT)
    out = tmp_path / "out"
    code, err = _run_cli(["compare", str(suite), "--out", str(out), "--no-progress", "--scheduler",
                          "tcp://127.0.0.1:1"], capsys)
    assert code == 2
    _no_traceback(err)
    assert "no Dask scheduler answered" in err and not out.exists()


def test_results_previous_is_replaced_only_once_the_run_has_a_row(tmp_path, monkeypatch):
    suite = _suite(tmp_path, "name: s\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n" + STRAIGHT)
    out = tmp_path / "out"
    current = _fake_results(out / "results.csv", 3, "current")
    previous = _fake_results(out / "results.previous.csv", 72, "previous")

    def broken(cells, jobs):
        raise KeyboardInterrupt    # the run stops before its first row
        yield

    monkeypatch.setattr(runner, "_local", broken)
    with pytest.raises(KeyboardInterrupt):
        run_suite(suite, out, jobs=1, progress=False)
    assert (out / "results.csv").read_text() == current
    assert (out / "results.previous.csv").read_text() == previous
    monkeypatch.undo()
    run_suite(suite, out, jobs=1, progress=False)
    assert (out / "results.previous.csv").read_text() == current
    assert [r["cell"] for r in read_results(out / "results.csv")] == ["window-2d-s3|straight"]


def test_an_empty_results_csv_does_not_replace_the_previous_one(tmp_path):
    suite = _suite(tmp_path, "name: s\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n" + STRAIGHT)
    out = tmp_path / "out"
    previous = _fake_results(out / "results.previous.csv", 72, "previous")
    (out / "results.csv").write_text(",".join(COLUMNS) + "\n")          # a header and no row
    run_suite(suite, out, jobs=1, progress=False)
    assert (out / "results.previous.csv").read_text() == previous
    assert len(read_results(out / "results.csv")) == 1


# ---------------------------------------------------------------------------------------------------- --resume
def test_resume_reruns_an_edited_scene(tmp_path):
    text = "name: s\nscenes:\n  - {{family: window, dimension: 2, seeds: [3]}}\n" + OPEN + STRAIGHT.replace(
        "{", "{{").replace("}", "}}")
    suite = _suite(tmp_path, text.format(goal="[3.5, 3.5]"))
    out = tmp_path / "out"
    first = run_suite(suite, out, jobs=1, progress=False)
    assert first.ran == 2
    before = {r["cell"]: r for r in read_results(out / "results.csv")}
    assert all(len(r["cell_hash"]) == 16 for r in before.values())
    suite.write_text(text.format(goal="[3.5, 1.0]"))                    # the scene changed under the same name
    again = run_suite(suite, out, jobs=1, progress=False, resume=True)
    assert (again.resumed, again.ran) == (1, 1)
    after = {r["cell"]: r for r in read_results(out / "results.csv")}
    assert len(after) == 2
    assert after["window-2d-s3|straight"] == before["window-2d-s3|straight"]
    edited = after["open-2d|straight"]
    assert edited["cell_hash"] != before["open-2d|straight"]["cell_hash"]
    assert edited["path_length_m"] != before["open-2d|straight"]["path_length_m"]
    assert '"goal":[3.5,1.0]' in edited["scene_def"]
    nothing = run_suite(suite, out, jobs=1, progress=False, resume=True)
    assert (nothing.resumed, nothing.ran) == (2, 0)


def test_resume_reruns_rows_without_a_hash(tmp_path):
    """Rows of an older results.csv (no ``cell_hash``) cannot be trusted to match the suite: run again."""
    suite = _suite(tmp_path, "name: s\nscenes:\n" + OPEN.format(goal="[3.5, 3.5]") + STRAIGHT)
    out = tmp_path / "out"
    run_suite(suite, out, jobs=1, progress=False)
    (row,) = read_results(out / "results.csv")
    row["cell_hash"] = ""
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerow(row)
    again = run_suite(suite, out, jobs=1, progress=False, resume=True)
    assert (again.resumed, again.ran) == (0, 1)
    assert read_results(out / "results.csv")[0]["cell_hash"]


# ---------------------------------------------------------------------------------------------------- workers
def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its reaper counts as gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def _wait_gone(pids: list[int], seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


linux_only = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads process states from /proc")


@linux_only
def test_workers_and_cells_exit_when_compare_is_sigkilled(tmp_path):
    pids_dir = tmp_path / "pids"
    pids_dir.mkdir()
    scene = ("  - scene: {{name: {n}, dimension: 2, bounds: {{min: [0, 0], max: [4, 4]}}, start: [0.5, 0.5], "
             "goal: [3.5, 3.5], clearance: 0.2}}\n")
    suite = _suite(tmp_path, "name: k\ntime_budget_s: 120\nscenes:\n" + scene.format(n="a") + scene.format(n="b")
                   + f"methods:\n  - {{label: tell, callable: 'tests.comparisons.methods:hang_and_tell', "
                     f"options: {{dir: '{pids_dir}'}}}}\n")
    proc = subprocess.Popen(CLI + ["compare", str(suite), "--out", str(tmp_path / "out"), "--jobs", "2",
                                   "--no-progress"], cwd=tmp_path, env=ENV, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(list(pids_dir.glob("*.pids"))) < 2:
            time.sleep(0.1)
        files = sorted(pids_dir.glob("*.pids"))
        assert len(files) == 2, "the cells did not start"
        pids = [int(p) for f in files for p in f.read_text().split()]
        workers = pids[0::2]
        assert len(set(workers)) == 2 and all(_alive(p) for p in pids)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert _wait_gone(pids, 5.0) == [], "pool workers or cells outlived the killed compare"


WATCHED = textwrap.dedent("""\
    import sys, time
    from comparisons import runner
    if sys.argv[2] == "poll":
        runner._parent_death_signal = lambda sig: False     # as on a system without prctl
    runner._exit_with_parent(int(sys.argv[1]))
    print("ready", flush=True)
    time.sleep(60)
""")
PARENT = textwrap.dedent("""\
    import os, subprocess, sys, time
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid()), sys.argv[2]])
    print(child.pid, flush=True)
    time.sleep(60)
""")


def test_the_parent_watch_exits_at_the_first_poll_after_the_parent_is_gone(monkeypatch):
    """Where the kernel sends no signal, a worker notices its parent's death within one poll (a fake clock: the
    polls counted, no time read)."""
    parents = iter([100, 100, 100, 1])                # the run, then init once the run is gone
    sleeps = []
    monkeypatch.setattr(runner.os, "getppid", lambda: next(parents))
    monkeypatch.setattr(runner.time, "sleep", sleeps.append)

    def exit_(code):
        raise SystemExit(code)

    monkeypatch.setattr(runner.os, "_exit", exit_)
    with pytest.raises(SystemExit) as e:
        runner._watch_parent(100)
    assert e.value.code == 1 and sleeps == [runner._PARENT_POLL_S] * 3


@linux_only
@pytest.mark.parametrize("how", ["kernel", "poll"])
def test_a_worker_exits_when_its_parent_is_sigkilled(how):
    parent = subprocess.Popen([sys.executable, "-c", PARENT, WATCHED, how], env=ENV, stdout=subprocess.PIPE,
                              text=True)
    try:
        child = int(parent.stdout.readline())
        assert parent.stdout.readline().strip() == "ready"
        assert _alive(child)
    finally:
        parent.kill()
        parent.wait(timeout=10)
        parent.stdout.close()
    assert _wait_gone([child], 5.0) == []


# ---------------------------------------------------------------------------------------------------- names
@pytest.mark.parametrize("name, folder", [("../..", "compare-..-.."), ("..", "compare-.."), ("/dir", "compare--dir"),
                                          ("a/../../b", "compare-a-..-..-b")])
def test_a_suite_name_cannot_escape_the_results_folder(tmp_path, monkeypatch, capsys, name, folder):
    work = tmp_path / "work"
    work.mkdir()
    suite = _suite(tmp_path, f"name: '{name}'\nscenes:\n  - {{family: window, dimension: 2, seeds: [3]}}\n"
                   + STRAIGHT)
    monkeypatch.chdir(work)
    assert main(["compare", str(suite), "--jobs", "1", "--no-progress"]) == 0
    results = work / "out"          # by default never the tracked comparisons/results/
    assert [p.name for p in results.iterdir()] == [folder]
    assert (results / folder / "results.csv").exists() and (results / folder / "report.md").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["suite.yaml", "work"]
    assert sorted(p.name for p in work.iterdir()) == ["out"]
    assert not Path("/dir").exists() or name != "/dir"
    assert f"suite `{name}`" in (results / folder / "report.md").read_text()   # the name itself stays data


# ---------------------------------------------------------------------------------------------------- bounds
BAD = "name: t\nscenes:\n  - {{family: {family}, dimension: 2, options: {{{options}}}}}\n" + STRAIGHT.replace(
    "{", "{{").replace("}", "}}")


@pytest.mark.parametrize("family, options, key, problem", [
    ("forest", "pillars: -3", "scenes[0].options.pillars", "between 0 and 200"),
    ("forest", "pillars: 100000000", "scenes[0].options.pillars", "between 0 and 200"),
    ("forest", "pillars: 2.5", "scenes[0].options.pillars", "whole number"),
    ("forest", "size: .inf", "scenes[0].options.size", "expected a number"),
    ("forest", "size: 2", "scenes[0].options", "cannot make a scene"),
    ("maze", "rows: 100000", "scenes[0].options.rows", "between 1 and 30"),
    ("maze", "cols: true", "scenes[0].options.cols", "whole number"),
    ("window", "colour: red", "scenes[0].options.colour", "not an option of window"),
    ("window", "seed: 3", "scenes[0].options.seed", "not an option"),
])
def test_generator_options_are_bounded(tmp_path, monkeypatch, family, options, key, problem):
    """Refused before any work they would ask for: an option out of its bounds or of the wrong type generates no
    scene at all (counted, not timed: a busy machine changes nothing); options within bounds that cannot make a
    scene are refused at the one scene the entry asks for."""
    import comparisons.suite

    calls = []
    real = comparisons.suite.generate
    monkeypatch.setattr(comparisons.suite, "generate", lambda *a, **k: calls.append(a) or real(*a, **k))
    path = _suite(tmp_path, BAD.format(family=family, options=options))
    with pytest.raises(InputError) as e:
        load_suite(path)
    assert len(calls) == (1 if problem == "cannot make a scene" else 0)
    assert e.value.key == key and problem in e.value.problem and str(path) in str(e.value)


@pytest.mark.parametrize("text, key", [
    ("name: t\nscenes:\n  - {family: window, seeds: [-1]}\n" + STRAIGHT, "scenes[0].seeds"),
    ("name: t\nscenes:\n  - {family: window, seeds: " + str(list(range(1001))) + "}\n" + STRAIGHT, "scenes[0].seeds"),
    ("name: t\ntime_budget_s: .inf\nscenes:\n  - {family: window}\n" + STRAIGHT, "time_budget_s"),
    ("name: t\nscenes:\n  - {family: window}\nmatrix: {points: [1000000]}\n", "matrix.points"),
    ("name: [1, 2]\nscenes:\n  - {family: window}\n" + STRAIGHT, "name"),
])
def test_counts_and_budgets_are_bounded(tmp_path, text, key):
    with pytest.raises(InputError) as e:
        load_suite(_suite(tmp_path, text))
    assert e.value.key == key


def test_pillars_refused_on_the_command_line(tmp_path, capsys):
    for pillars in (-3, 100000000):
        path = _suite(tmp_path, BAD.format(family="forest", options=f"pillars: {pillars}"))
        code, err = _run_cli(["compare", str(path), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
        assert code == 2
        _no_traceback(err)
        assert "pillars" in err and str(pillars) in err and "between 0 and 200" in err
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------------------------------- bad files
def _encoded(tmp_path: Path, kind: str, name: str) -> Path:
    text = "name: café\nscenes:\n  - {family: window}\n" + STRAIGHT
    path = tmp_path / name
    if kind == "binary":
        path.write_bytes(bytes(range(256)) * 4)
    elif kind == "utf-16":
        path.write_text(text, encoding="utf-16")
    else:
        path.write_text(text, encoding="latin-1")
    return path


@pytest.mark.parametrize("kind", ["binary", "utf-16", "latin-1"])
def test_a_suite_file_that_is_not_utf8_exits_2(tmp_path, capsys, kind):
    path = _encoded(tmp_path, kind, "suite.yaml")
    code, err = _run_cli(["compare", str(path), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert code == 2
    _no_traceback(err)
    assert str(path) in err and "not UTF-8" in err


@pytest.mark.parametrize("kind", ["binary", "utf-16", "latin-1"])
def test_a_results_file_that_is_not_utf8_exits_2(tmp_path, capsys, kind):
    out = tmp_path / "out"
    out.mkdir()
    _encoded(out, kind, "results.csv")
    code, err = _run_cli(["compare", "--report-only", str(out)], capsys)
    assert code == 2
    _no_traceback(err)
    assert "results.csv" in err
    suite = _suite(tmp_path, "name: s\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n" + STRAIGHT)
    before = (out / "results.csv").read_bytes()
    code, err = _run_cli(["compare", str(suite), "--out", str(out), "--resume", "--no-progress"], capsys)
    assert code == 2
    _no_traceback(err)
    assert (out / "results.csv").read_bytes() == before


@pytest.mark.parametrize("entry", [
    "file: garbage.yaml",
    "scene: {name: s, dimension: abc, bounds: 7, start: x, goal: [1], clearance: 'no'}",
    "scene: {name: s, dimension: 2, bounds: {min: [0, 0], max: [4, 4]}, start: [0.5, 0.5], goal: [3, 3], "
    "clearance: 0.2, obstacles: [7, {type: box}]}",
    "file: [1, 2]",
    "rotorpy: garbage.yaml\n    start: [0, 0, 1]\n    goal: [1, 1, 1]",
])
def test_a_garbage_scene_in_a_suite_exits_2(tmp_path, capsys, entry):
    (tmp_path / "garbage.yaml").write_bytes(b"\x00\x01\xfe\xff garbage \x80" * 20)
    path = _suite(tmp_path, f"name: t\nscenes:\n  - {entry}\n" + STRAIGHT)
    code, err = _run_cli(["compare", str(path), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert code == 2
    _no_traceback(err)
    assert str(path) in err and "scenes[0]" in err


@pytest.mark.parametrize("column, value", [("scene_index", "x"), ("scene_def", "{broken"), ("path", "[[1, 2], [3]]"),
                                           ("scene_def", '{"bounds": 7}'), ("points", "many"), ("success", "yes"),
                                           ("wall_time_s", "abc"), ("flight", "[1]"), ("path_points", "2.5"),
                                           ("feasible", "1"), ("trajectory", "[[1, 2], ["), ("method_index", "")])
def test_a_hand_edited_results_file_exits_2(tmp_path, capsys, column, value):
    out = tmp_path / "out"
    _fake_results(out / "results.csv", 2, "r")
    rows = read_results(out / "results.csv")
    rows[1][column] = value
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    code, err = _run_cli(["compare", "--report-only", str(out)], capsys)
    assert code == 2
    _no_traceback(err)
    assert column in err and "r-1|m" in err and not (out / "report.md").exists()


def test_an_unreadable_results_csv_is_kept_as_the_previous_run(tmp_path):
    suite = _suite(tmp_path, "name: s\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n" + STRAIGHT)
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_bytes(b"\xff\xfe not ours to lose")
    run_suite(suite, out, jobs=1, progress=False)
    assert (out / "results.previous.csv").read_bytes() == b"\xff\xfe not ours to lose"
    assert len(read_results(out / "results.csv")) == 1


def test_cell_ids_cannot_collide(tmp_path):
    scene = ("  - scene: {{name: '{n}', dimension: 2, bounds: {{min: [0, 0], max: [4, 4]}}, start: [0.5, 0.5], "
             "goal: [3.5, 3.5], clearance: 0.2}}\n")
    text = ("name: t\nscenes:\n" + scene.format(n="a|b") + scene.format(n="a") + "methods:\n"
            "  - {label: c, callable: 'tests.comparisons.methods:straight'}\n"
            "  - {label: 'b|c', callable: 'tests.comparisons.methods:straight'}\n")
    with pytest.raises(InputError, match="same cell id") as e:
        load_suite(_suite(tmp_path, text))
    assert e.value.value == "a|b|c"


def test_jobs_are_bounded(tmp_path, capsys):
    suite = _suite(tmp_path, "name: s\nscenes:\n  - {family: window, dimension: 2, seeds: [3]}\n" + STRAIGHT)
    for jobs in ("0", "100000"):
        code, err = _run_cli(["compare", str(suite), "--out", str(tmp_path / "o"), "--jobs", jobs], capsys)
        assert code == 2 and "--jobs" in err
    assert not (tmp_path / "o").exists()
