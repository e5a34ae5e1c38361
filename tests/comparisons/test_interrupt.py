"""Ctrl-C of ``optplan compare`` when a cell's child is slow to start: the compare still exits (130), and no cell
outlives it.

The cause of the interrupted-compare test's rare hang: each cell runs in a child forked from its pool worker, and
the child asked the kernel to kill it with the worker (``PR_SET_PDEATHSIG``), checking the worker was still there
against ``os.getppid()`` read *in the child*. A worker stopped between the fork and that read (Ctrl-C lands just as
the next cell starts; on this machine the read comes 19 ms after the fork in median and up to 87 ms under load)
left the child's "parent" already the reaper's: the check passed, the child ran its cell on, an orphan, and held
the worker's pipes open, so the pool never saw its worker die and the compare waited for it forever. The tests
below stretch that window deterministically: a ``sitecustomize`` on ``PYTHONPATH`` makes the first ``os.getppid()``
of every process forked from a pool worker wait, as a child the scheduler has not run yet would.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests.common import REPO
from tests.comparisons.test_safety import _alive, _wait_gone, linux_only

SLOW_FORK = textwrap.dedent("""\
    import os
    import time

    _BORN = os.getpid()
    _getppid = os.getppid

    def getppid():
        here = os.getpid()
        mark = os.path.join(os.environ["SLOW_FORK_DIR"], f"{here}.child")
        if here != _BORN and not os.path.exists(mark):    # the first call in a process forked from this one
            with open(mark + ".tmp", "w") as fh:
                fh.write(str(here))
            os.replace(mark + ".tmp", mark)
            time.sleep(float(os.environ["SLOW_FORK_S"]))
        return _getppid()

    os.getppid = getppid
""")

SCENE = ("  - scene: {{name: {n}, dimension: 2, bounds: {{min: [0, 0], max: [4, 4]}}, start: [0.5, 0.5], "
         "goal: [3.5, 3.5], clearance: 0.2}}\n")


def _shell_signals() -> None:
    signal.pthread_sigmask(signal.SIG_SETMASK, set())
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(tmp_path: Path, methods: str, scenes: int, delay_s: float) -> tuple[subprocess.Popen, Path]:
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SLOW_FORK)
    marks = tmp_path / "marks"
    marks.mkdir()
    suite = tmp_path / "suite.yaml"
    suite.write_text("name: slow\ntime_budget_s: 120\nscenes:\n" + "".join(SCENE.format(n=f"s{i}")
                                                                        for i in range(scenes)) + methods)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(REPO)]), "SLOW_FORK_DIR": str(marks),
           "SLOW_FORK_S": str(delay_s)}
    cmd = [sys.executable, "-c", "import sys; from optplan.cli import main; sys.exit(main(sys.argv[1:]))",
           "compare", str(suite), "--out", str(tmp_path / "out"), "--jobs", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True, preexec_fn=_shell_signals)
    return proc, marks


def _children(marks: Path, n: int) -> list[int]:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(marks.glob("*.child"))) < n:
        time.sleep(0.02)
    return [int(p.read_text()) for p in sorted(marks.glob("*.child"))]


def _stop(proc: subprocess.Popen, pids: list[int]) -> tuple[int | None, str]:
    """Wait for the interrupted compare (a hang guard, not a speed check); kill what is left either way."""
    try:
        _, err = proc.communicate(timeout=60)
        return proc.returncode, err
    except subprocess.TimeoutExpired:
        return None, "the interrupted compare did not exit"
    finally:
        for pid in pids:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


@linux_only
@pytest.mark.parametrize("scenes", [1, 2])
def test_ctrl_c_while_a_cell_starts_stops_the_compare_and_the_cell(tmp_path, scenes):
    """The worker dies (Ctrl-C of the compare) before the cell's child has checked for it: the child must die too,
    and the compare exit 130 (it waited forever for the orphan's pipes before)."""
    hang = "methods:\n  - {label: hang, callable: 'tests.comparisons.methods:hang'}\n"
    proc, marks = _start(tmp_path, hang, scenes, delay_s=30.0)
    pids = _children(marks, 1)
    assert pids, "no cell started"
    proc.send_signal(signal.SIGINT)            # the worker is stopped while its child is still in the window
    code, err = _stop(proc, pids)
    assert code == 130, err[-2000:]
    assert _wait_gone(pids, 10.0) == [], "a cell outlived the interrupted compare"


@linux_only
def test_a_slow_starting_child_still_runs_its_cell(tmp_path):
    """The same slow start without an interrupt: the cell runs and its row is written (the check does not kill a
    child whose worker is alive)."""
    straight = "methods:\n  - {label: straight, callable: 'tests.comparisons.methods:straight'}\n"
    proc, marks = _start(tmp_path, straight, 2, delay_s=0.3)
    code, err = _stop(proc, [])
    assert code == 0, err[-2000:]
    from comparisons.runner import read_results

    rows = read_results(tmp_path / "out" / "results.csv")
    assert sorted(r["status"] for r in rows) == ["ok", "ok"], [r["error"] for r in rows]
    assert len(list(marks.glob("*.child"))) == 2
