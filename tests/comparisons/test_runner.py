"""The runner: a tiny suite end to end, failing, dying and hanging cells recorded without stopping the run,
interrupt and --resume, a local Dask cluster giving the same rows as the local run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from apf import load_scene
from comparisons.report import write_report
from comparisons.runner import COLUMNS, read_results, run_suite
from comparisons.suite import PAPER_METHODS, load_suite
from optplan.planners import plan_path
from tests.common import REPO

SCENES = REPO / "scenes"

USER_SUITE = """\
name: user
time_budget_s: {budget}
scenes:
  - {{family: window, dimension: 2, seeds: [0]}}
  - scene: {{name: open-2d, dimension: 2, bounds: {{min: [0, 0], max: [4, 4]}}, start: [0.5, 0.5],
            goal: [3.5, 3.5], clearance: 0.2}}
methods:
  - {{label: straight, callable: "tests.comparisons.methods:straight", options: {{points: 5}}}}
  - {{label: crash, callable: "tests.comparisons.methods:crash"}}
  - {{label: die, callable: "tests.comparisons.methods:die"}}
{extra}"""

HANG = '  - {label: hang, callable: "tests.comparisons.methods:hang"}\n'

TINY = f"""\
name: tiny
time_budget_s: 120
scenes:
  - file: {SCENES / "paper-2d.yaml"}
  - file: {SCENES / "paper-3d.yaml"}
matrix:
  planners: [sz, mip]
  smoother_solvers: [ipopt]
  points: [30]
  qp_solvers: [OSQP]
"""

HANG_GUARD_S = 600
"""How long a test waits for a run in a child process before calling it hung (never reached by a run that works,
however loaded the machine)."""

DETERMINISTIC = ("cell", "scene", "method", "status", "success", "error", "path_points", "path_length_m",
                 "min_clearance_m", "segments", "feasible", "path")


def _suite(tmp_path: Path, text: str, name: str = "suite.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _by_cell(rows):
    return {r["cell"]: r for r in rows}


def test_failing_dying_and_hanging_cells_do_not_stop_the_run(tmp_path):
    suite = _suite(tmp_path, USER_SUITE.format(budget=2, extra=HANG))
    summary = run_suite(suite, tmp_path / "out", jobs=2, progress=False)   # the hang never ends: returning is
    rows = _by_cell(read_results(summary.results_csv))                   # the proof that it was cut
    assert len(rows) == summary.total == 8
    assert rows["open-2d|straight"]["status"] == "ok" and rows["open-2d|straight"]["success"] == "true"
    # the straight line through the window's wall is judged by exact geometry and fails
    assert rows["window-2d-s0|straight"]["success"] == "false"
    assert rows["window-2d-s0|straight"]["status"].startswith("failed")
    for scene in ("open-2d", "window-2d-s0"):
        assert rows[f"{scene}|crash"]["error"].startswith("error: RuntimeError: deliberate failure")
        assert "died" in rows[f"{scene}|die"]["error"]
        assert rows[f"{scene}|hang"]["status"] == "timeout"
        assert float(rows[f"{scene}|hang"]["wall_time_s"]) >= 2          # killed at its budget, not before
    assert (summary.ok, summary.failed, summary.timeouts, summary.errors) == (1, 1, 2, 4)


def test_resume_runs_only_the_missing_cells_and_drops_a_torn_row(tmp_path):
    suite = _suite(tmp_path, USER_SUITE.format(budget=5, extra=""))
    out = tmp_path / "out"
    first = run_suite(suite, out, jobs=1, progress=False, only=["open-2d|straight", "open-2d|crash"])
    assert first.ran == 2
    with open(first.results_csv, "a") as fh:       # an interrupted write: half a row
        fh.write("user,window-2d-s0|die,window-2d-s0,0,")
    again = run_suite(suite, out, jobs=1, progress=False, resume=True)
    assert (again.total, again.resumed, again.ran) == (6, 2, 4)
    rows = read_results(again.results_csv)
    assert sorted(r["cell"] for r in rows) == sorted(set(r["cell"] for r in rows))
    assert len(rows) == 6
    assert list(rows[0]) == list(COLUMNS)


def _shell_signals() -> None:
    """In the child before it runs: SIGINT delivered and handled as a shell starts a command (the test process's
    own mask and handlers are not the user's: under a parent that ignores SIGINT, as a script's ``pytest &`` does,
    the compare would ignore the test's Ctrl-C and run on)."""
    signal.pthread_sigmask(signal.SIG_SETMASK, set())
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupted_cli_run_keeps_its_rows_and_resumes(tmp_path):
    suite = _suite(tmp_path, USER_SUITE.format(budget=30, extra=HANG))
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from optplan.cli import main; sys.exit(main(sys.argv[1:]))",
           "compare", str(suite), "--out", str(out), "--jobs", "1", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stderr=subprocess.PIPE, text=True, preexec_fn=_shell_signals)
    deadline = time.monotonic() + HANG_GUARD_S      # a hang guard, not a speed check: the three quick cells
    while proc.poll() is None and time.monotonic() < deadline and len(read_results(out / "results.csv")) < 3:
        time.sleep(0.2)
    assert len(read_results(out / "results.csv")) >= 3
    proc.send_signal(signal.SIGINT)
    try:    # a hang guard, not a speed check (the hang it once met: tests/comparisons/test_interrupt.py)
        _, err = proc.communicate(timeout=HANG_GUARD_S)   # read stderr meanwhile: a full pipe would block the exit
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err[-2000:]
    kept = read_results(out / "results.csv")
    assert 3 <= len(kept) < 8
    suite.write_text(USER_SUITE.format(budget=2, extra=HANG))        # the hang now times out quickly
    summary = run_suite(suite, out, jobs=2, progress=False, resume=True)
    assert summary.resumed == len(kept) and summary.resumed + summary.ran == 8
    rows = read_results(out / "results.csv")
    assert len({r["cell"] for r in rows}) == len(rows) == 8


def test_tiny_suite_end_to_end_and_report_regenerates_identically(tmp_path):
    suite = _suite(tmp_path, TINY)
    out = tmp_path / "out"
    summary = run_suite(suite, out, jobs=2, progress=False)
    rows = read_results(summary.results_csv)
    assert len(rows) == 4
    for r in rows:
        assert r["status"] not in ("error", "timeout"), r["error"]
        assert r["kind"] == "optplan" and r["path"]
        if r["success"] == "true":
            assert float(r["min_clearance_m"]) >= float(r["clearance_m"]) - 1e-6
            assert r["feasible"] == "true" and float(r["duration_s"]) > 0 and float(r["snap_integral"]) > 0
    report = write_report(summary.results_csv)
    text = report.read_text()
    for section in ("## Headline", "## The paper's results beside optplan's", "0.82 s", "2.17 s",
                    "| SZ shorter | SZ faster |", "## Per scene", "optplan 0.1.0", "### paper-3d"):
        assert section in text
    assert (out / "figures" / "scenes-1.png").stat().st_size > 1000
    assert (out / "figures" / "times.png").exists()
    again = write_report(summary.results_csv, tmp_path / "again", figures=False)
    assert again.read_text() == text
    write_report(summary.results_csv)
    assert report.read_text() == text


def test_the_papers_methods_as_published_run_unshortened_and_get_their_row(tmp_path):
    """Issue 35: the paper suite runs the paper's methods as published (its own paths, not shortened) beside
    optplan's, and the paper table says the paper's conclusions for them row by row."""
    suite = _suite(tmp_path, TINY.replace("[sz, mip]", "[sz-paper, mip-paper]").replace(
        f"  - file: {SCENES / 'paper-3d.yaml'}\n", ""))
    summary = run_suite(suite, tmp_path / "out", jobs=2, progress=False)
    rows = {r["method"].split("+")[0]: r for r in read_results(summary.results_csv)}
    scene = load_scene(SCENES / "paper-2d.yaml")
    for name, (planner, settings) in PAPER_METHODS.items():
        row = rows[f"optplan {name}"]
        assert row["success"] == "true" and row["method_used"] == planner
        raw = plan_path(scene, planner, settings, shorten=None)
        assert float(row["planner_length_m"]) == pytest.approx(raw.length_m, rel=1e-6)
    sz, mip = (float(rows[f"optplan {n}"]["planner_length_m"]) for n in PAPER_METHODS)
    text = write_report(summary.results_csv, tmp_path / "report", figures=False).read_text()
    row = next(line for line in text.splitlines() if line.startswith("| as published: paper-2d |"))
    assert row.split(" | ")[-2] == ("yes" if sz < mip else "no")        # SZ shorter, as the paper says
    assert "| optplan: paper-2d |" not in text                          # optplan's planners were not run


def test_local_dask_cluster_gives_the_same_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    text = USER_SUITE.format(budget=60, extra="") + ("matrix: {planners: [sz], smoother_solvers: [ipopt], "
                                                     "points: [30], qp_solvers: [OSQP]}\n")
    suite = _suite(tmp_path, text)
    local = run_suite(suite, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as c, \
            distributed.Client(c) as client:
        remote = run_suite(suite, tmp_path / "dask", scheduler=client, progress=False)
    a, b = _by_cell(read_results(local.results_csv)), _by_cell(read_results(remote.results_csv))
    assert set(a) == set(b) and len(a) == 8
    for cell in a:
        for key in DETERMINISTIC:
            assert a[cell][key] == b[cell][key], (cell, key)


def test_fly_column(tmp_path):
    """``fly: true`` adds the RotorPy flight of each trajectory to its row."""
    pytest.importorskip("rotorpy", reason="the sim extra (RotorPy) is not installed")
    suite = _suite(tmp_path, f"""\
name: flying
time_budget_s: 120
scenes:
  - file: {SCENES / "rotorpy-double-pillar.yaml"}
matrix:
  planners: [sz]
  smoother_solvers: [ipopt]
  points: [30]
  qp_solvers: [ACTIVE-SET]
  fly: true
""")
    run_suite(load_suite(suite), tmp_path / "out", jobs=1, progress=False)
    (row,) = read_results(tmp_path / "out" / "results.csv")
    flight = json.loads(row["flight"])
    assert row["status"] == "ok" and flight["collision"] is False and flight["tracking_error_mean_m"] < 0.10


def test_a_fresh_run_keeps_the_previous_results(tmp_path):
    suite = _suite(tmp_path, TINY.replace("planners: [sz, mip]", "planners: [sz]").replace(
        f"  - file: {SCENES / 'paper-3d.yaml'}\n", ""))
    out = tmp_path / "out"
    run_suite(load_suite(suite), out, jobs=1, progress=False)
    first = (out / "results.csv").read_text()
    run_suite(load_suite(suite), out, jobs=1, progress=False)
    assert (out / "results.previous.csv").read_text() == first and len(read_results(out / "results.csv")) == 1
