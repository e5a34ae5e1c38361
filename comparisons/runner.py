"""Run a suite: every cell in worker processes (or on a Dask cluster), each under a wall-time budget, rows appended
to ``results.csv`` as they finish.

Parallelism comes from :class:`concurrent.futures.ProcessPoolExecutor` (local) or :mod:`distributed`
(``scheduler=ADDRESS``); both call the same :func:`execute`. Inside a worker each cell runs in a child forked from the
worker, so a cell that exceeds its budget is killed (status ``timeout``) and one that raises or dies is recorded as
``error: ...``; the worker and the run go on.

Nothing of an earlier run is lost: a fresh run moves the old ``results.csv`` to ``results.previous.csv`` only when it
has produced its first row (a run that fails to start leaves both files as they were), and ``--resume`` keeps a row
only when its cell is still in the suite, its ``cell_hash`` (the scene and the method's settings) matches the suite's
and its result is well formed (:func:`row_problem`), so an edited scene is re-run and the rows of cells that left the
suite leave ``results.csv`` (a resume that drops rows keeps the file as it was as ``results.previous.csv``).
Local pool workers exit when the run's process dies, even by SIGKILL (Linux: ``PR_SET_PDEATHSIG``; elsewhere a
thread that watches the parent), and each cell's child dies with its worker.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import math
import os
import pickle
import select
import signal
import sys
import threading
import time
import traceback
from collections.abc import Generator, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from comparisons.cells import Cell, peer_available, run_cell
from comparisons.suite import Suite, load_suite
from optplan.errors import InputError

__all__ = ["COLUMNS", "MAX_JOBS", "PACKAGES", "RunSummary", "cells_of", "cell_hash", "execute", "run_suite",
           "read_results", "row_problem"]

log = logging.getLogger(__name__)

PACKAGES = ("casadi", "numpy", "scipy", "cvxpy", "osqp", "clarabel", "ompl", "rotorpy", "minsnap-trajectories",
            "toppra", "distributed")
"""Libraries whose versions go into every row's ``machine`` column (and the report header)."""

COLUMNS = (
    "suite", "cell", "scene", "scene_index", "family", "seed", "dimension", "obstacles", "clearance_m",
    "method", "method_index", "kind", "planner", "smoother_solver", "points", "qp_solver", "method_used",
    "status", "success", "error", "build_time_s", "solve_time_s", "time_s", "planner_time_s", "smoother_time_s",
    "minsnap_time_s", "wall_time_s", "iterations", "path_points", "segments", "planner_length_m", "path_length_m",
    "min_clearance_m", "smoothness", "snap_integral", "duration_s", "feasible", "traj_min_clearance_m", "max_speed_mps",
    "max_accel_mps2", "violations", "toppra_duration_s", "duration_vs_toppra",
    "flight", "time_budget_s", "rng_seed", "path", "trajectory", "scene_def",
    "cell_hash", "machine",
)
"""The columns of ``results.csv``; ``machine`` is last and never empty, so a half-written row is recognised."""

MAX_JOBS = 256
"""The most local worker processes a run starts (never more than it has cells to run)."""

_GRACE_S = 5.0
_CONNECT_TIMEOUT_S = 10.0
"""How long ``--scheduler`` waits for the Dask scheduler to answer."""
_PARENT_POLL_S = 0.5


@dataclass(frozen=True)
class RunSummary:
    """What :func:`run_suite` did: cells in the suite, skipped as finished (``--resume``), run, and per status."""

    results_csv: Path
    total: int
    resumed: int
    ran: int
    ok: int
    failed: int
    timeouts: int
    errors: int
    skipped: int = 0
    """Cells of peers that are not installed here."""
    dropped: int = 0
    """Rows of the earlier ``results.csv`` that ``--resume`` did not keep: of cells no longer in the suite, run on
    another version of their scene or method, malformed, or repeated (see :func:`run_suite`)."""


def cell_hash(scene: dict, method: Any) -> str:
    """The fingerprint of what a cell runs: its scene mapping and its method's kind and settings (16 hex digits).

    ``--resume`` keeps a finished row only when its ``cell_hash`` is the suite's: editing a scene or a method's
    options re-runs its cells. The budget is not part of it (a longer budget does not invalidate a finished row).
    """
    text = json.dumps({"scene": scene, "kind": method.kind, "options": method.options}, sort_keys=True,
                      separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cells_of(suite: Suite) -> list[Cell]:
    """Every (scene, method) cell of a suite, scenes outer, methods inner."""
    return [Cell(f"{name}|{m.label}", suite.name, name, data, prov, m, i, j, suite.time_budget_s, cell_hash(data, m))
            for i, (name, data, prov) in enumerate(suite.scenes) for j, m in enumerate(suite.methods)]


# ---------------------------------------------------------------------------------------------------- one cell
def _child(cell: Cell, fd: int) -> None:
    try:
        try:
            payload: tuple[str, Any] = ("ok", run_cell(cell))
        except BaseException as e:
            tb = traceback.extract_tb(e.__traceback__)
            where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
            payload = ("error", f"{type(e).__name__}: {e}{where}")
        data = pickle.dumps(payload)
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]
    finally:
        os.close(fd)
        os._exit(0)


def _parent_death_signal(sig: int) -> bool:
    """Linux: ask the kernel to send ``sig`` to this process when its parent dies; False where that is not possible.

    The kernel sends it when the thread that created this process ends, which for the runner is the thread that
    submits the cells (it lives as long as the run).
    """
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl(1, int(sig), 0, 0, 0) == 0   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return False


def _die_with_parent(worker: int) -> None:
    """In a cell's child: be killed when ``worker``, the process that forked it, dies (Linux; the worker kills it
    otherwise).

    ``worker`` is the pid the worker read before the fork. Read in the child, it could already be the reaper's: a
    worker stopped between the fork and that read (Ctrl-C as the next cell starts) left a child that passed the
    check, ran its cell as an orphan and held the worker's pipes open, so the pool never saw its worker die and the
    interrupted run waited for it forever.
    """
    _parent_death_signal(signal.SIGKILL)
    if os.getppid() != worker:   # the worker died before the signal was armed
        os._exit(1)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(_PARENT_POLL_S)
    log.debug("pool worker %d: the run (pid %d) is gone, exiting", os.getpid(), parent)
    os._exit(1)


def _exit_with_parent(parent: int) -> None:
    """In a pool worker: exit as soon as the run's process ``parent`` dies, however it dies (SIGKILL included).

    On Linux the kernel sends SIGTERM (``PR_SET_PDEATHSIG``); elsewhere a daemon thread polls :func:`os.getppid`.
    A worker whose parent is already gone (it died while the worker started) exits at once.
    """
    armed = _parent_death_signal(signal.SIGTERM)
    if os.getppid() != parent:
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent,), name="optplan-parent-watch", daemon=True).start()


def _guarded(cell: Cell) -> tuple[str, Any, float]:
    """Run ``cell`` in a forked child under its budget: ``("ok", row)``, ``("error", msg)`` or ``("timeout", msg)``."""
    r, w = os.pipe()
    t0 = time.perf_counter()
    worker = os.getpid()
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})   # no Ctrl-C between the fork and the try
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:      # whatever happens, the child never returns into the worker's code (it would become a worker)
            os.close(r)
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            _die_with_parent(worker)
            _child(cell, w)
        finally:
            os._exit(1)
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    os.close(w)
    chunks: list[bytes] = []
    deadline = t0 + cell.time_budget_s
    timed_out = False
    try:
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                timed_out = True
                break
            ready, _, _ = select.select([r], [], [], min(left, 1.0))
            if ready:
                chunk = os.read(r, 1 << 16)
                if not chunk:
                    break
                chunks.append(chunk)
    finally:
        os.close(r)
        if timed_out:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        _, status = os.waitpid(pid, 0)
    wall = time.perf_counter() - t0
    if timed_out:
        return "timeout", f"timeout: killed after the budget of {cell.time_budget_s:g} s", wall
    try:
        kind, value = pickle.loads(b"".join(chunks))
    except Exception:
        if os.WIFSIGNALED(status):
            why = f"killed by signal {os.WTERMSIG(status)}"
        else:
            why = f"exit code {os.WEXITSTATUS(status)}"
        return "error", f"the cell's process died ({why})", wall
    return kind, value, wall


def _scene_columns(cell: Cell) -> dict[str, Any]:
    m = cell.method
    d = cell.scene
    return {"suite": cell.suite, "cell": cell.cell_id, "scene": cell.scene_name, "scene_index": cell.scene_index,
            "family": cell.provenance.get("family", ""), "seed": cell.provenance.get("seed", ""),
            "dimension": d["dimension"], "obstacles": len(d.get("obstacles", [])), "clearance_m": d["clearance"],
            "method": m.label, "method_index": cell.method_index, "kind": m.kind,
            "planner": m.get("planner", m.get("peer", "")), "smoother_solver": m.get("smoother_solver", ""),
            "points": m.get("points", ""), "qp_solver": m.get("qp_solver", ""), "time_budget_s": cell.time_budget_s}


def _peer_missing(cell: Cell) -> str:
    m = cell.method
    if m.kind == "ompl" and not peer_available("ompl"):
        return "ompl"
    if m.kind == "trajectory-peer" and not peer_available(m.get("peer")):
        return m.get("peer")
    return ""


def execute(cell: Cell) -> dict[str, Any]:
    """Run one cell under its budget and return its complete row (every column but ``scene_def`` and ``machine``).

    This is what a worker process or a Dask worker calls; it never raises for a cell that fails.
    """
    row: dict[str, Any] = dict.fromkeys(COLUMNS, "")
    row.update(_scene_columns(cell))
    missing = _peer_missing(cell)
    if missing:
        row.update(status=f"skipped: {missing} is not installed (pip install optplan[peers])", success="")
        return row
    kind, value, wall = _guarded(cell)
    row["wall_time_s"] = wall
    if kind == "ok":
        unknown = sorted(set(value) - set(COLUMNS))
        if unknown:
            log.debug("cell %s: dropping unknown fields %s", cell.cell_id, unknown)
        row.update({k: v for k, v in value.items() if k in COLUMNS})
        b, s = row.get("build_time_s"), row.get("solve_time_s")
        if isinstance(b, int | float) and isinstance(s, int | float):
            row["time_s"] = b + s
    else:
        row.update(status=kind if kind == "timeout" else "error", success=False,
                   error=value if kind == "timeout" else f"error: {value}")
    return row


# ---------------------------------------------------------------------------------------------------- CSV
def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(round(v, 9))
    return "" if v is None else str(v)


def read_results(results_csv: str | Path) -> list[dict[str, str]]:
    """The complete rows of a ``results.csv`` (a half-written last row, from an interrupted run, is dropped).

    Raises
    ------
    InputError
        When the file exists but cannot be read, or is not UTF-8 CSV text (binary, UTF-16, Latin-1).
    """
    path = Path(results_csv)
    if not path.exists():
        return []
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as e:
        raise InputError(str(path), "<file>", str(path), f"cannot be read ({e.strerror or e})") from e
    except UnicodeDecodeError as e:
        raise InputError(str(path), "<file>", str(path), f"is not UTF-8 text (byte {e.start}): not a results.csv "
                         "written by optplan compare") from e
    except csv.Error as e:
        raise InputError(str(path), "<file>", str(path), f"is not a CSV file ({e}): not a results.csv written by "
                         "optplan compare") from e
    return [r for r in rows if r.get("machine") and r.get("cell")]


_KINDS = ("optplan", "ompl", "trajectory-peer", "callable")
_WHOLE = ("scene_index", "method_index", "obstacles", "dimension", "iterations", "path_points", "segments", "points",
          "seed", "rng_seed")
_NUMBERS = ("clearance_m", "build_time_s", "solve_time_s", "time_s", "planner_time_s", "smoother_time_s",
            "minsnap_time_s", "wall_time_s", "planner_length_m", "path_length_m", "min_clearance_m", "smoothness",
            "snap_integral", "duration_s", "traj_min_clearance_m", "max_speed_mps", "max_accel_mps2",
            "toppra_duration_s", "duration_vs_toppra", "time_budget_s")


def _is_points(value: Any) -> bool:
    """True when ``value`` is a list of points (lists of at least two numbers)."""
    return isinstance(value, list) and all(isinstance(p, list) and len(p) >= 2 and
                                           all(isinstance(v, int | float) for v in p) for p in value)


def _check_scene_def(text: str) -> None:
    """Refuse a ``scene_def`` that is not a scene mapping with bounds, start, goal and boxes (``ValueError``, or the
    ``TypeError`` or ``AttributeError`` of a value of the wrong kind)."""
    d = json.loads(text)
    if not (isinstance(d, dict) and isinstance(d.get("bounds"), dict) and _is_points(
            [d["bounds"].get("min"), d["bounds"].get("max"), d.get("start"), d.get("goal")]) and
            isinstance(d.get("obstacles", []), list)):
        raise ValueError("expected a scene mapping with bounds, start and goal")
    for b in d.get("obstacles", []):
        if not (isinstance(b, dict) and _is_points([b.get("min"), b.get("max")])):
            raise ValueError("expected boxes with min and max")


def _whole(text: str) -> None:
    int(text)


def _number(text: str) -> None:
    float(text)


def _flag(text: str) -> None:
    if text not in ("true", "false"):
        raise ValueError("expected true, false or nothing")


def _point_list(text: str) -> None:
    if not _is_points(json.loads(text)):
        raise ValueError("expected a JSON list of points")


def _mapping(text: str) -> None:
    if not isinstance(json.loads(text), dict):
        raise ValueError("expected a JSON mapping")


_CHECKS = {**dict.fromkeys(_WHOLE, _whole), **dict.fromkeys(_NUMBERS, _number), "success": _flag, "feasible": _flag,
           "path": _point_list, "trajectory": _point_list, "flight": _mapping, "scene_def": _check_scene_def}
"""How each typed column of a non-empty cell of ``results.csv`` is checked (each raises on a bad value)."""


def _cell_mismatch(row: dict[str, str], cell: Cell) -> tuple[str, str] | None:
    """The first column of ``row`` that disagrees with the suite's ``cell`` (or with the row's own status)."""
    if row["kind"] not in _KINDS:
        return "kind", f"unknown kind (known: {', '.join(_KINDS)})"
    if not row["status"]:
        return "status", "empty"
    if not row.get("success") and not row["status"].startswith("skipped"):
        return "success", "empty for a cell that was not skipped"
    expected = {"scene": cell.scene_name, "method": cell.method.label, "kind": cell.method.kind,
                "dimension": str(cell.scene.get("dimension", ""))}
    for key, value in expected.items():
        if row.get(key) != value:
            return key, f"is not the suite's {value!r} for this cell"
    return None


def row_problem(row: dict[str, str], cell: Cell | None = None) -> tuple[str, str] | None:
    """The first column of a ``results.csv`` row that ``optplan compare`` could not have written, and why, or None.

    Checked: positions and counts are whole numbers, times, lengths and clearances numbers (``nan`` and ``inf``
    included), ``success`` and ``feasible`` true, false or empty, ``path`` and ``trajectory`` JSON lists of points,
    ``flight`` a JSON mapping, ``scene_def`` a scene mapping; with ``cell``, also that the row is that cell's (scene,
    method, kind, dimension), has a status, and a success unless it was skipped. ``--resume`` runs a cell again
    whose row has a problem; the report refuses such a row.
    """
    for key in ("scene_index", "method_index", "scene", "method", "suite", "kind", "status", "planner"):
        if row.get(key) is None or (key.endswith("_index") and not row[key]):
            return key, "missing"
    for key, check in _CHECKS.items():
        if row.get(key):
            try:
                check(row[key])
            except (ValueError, TypeError, AttributeError, RecursionError) as e:
                return key, str(e) or type(e).__name__
    return _cell_mismatch(row, cell) if cell is not None else None


def _holds_rows(path: Path) -> bool:
    """True when ``path`` holds complete rows, or cannot be read (then it is not ours to lose either)."""
    try:
        return bool(read_results(path))
    except InputError:
        return True


class _Writer:
    """Appends rows to ``results.csv``; touches nothing on disk until the first row arrives.

    Then, once: a fresh run, or a ``--resume`` that drops rows (``keep_previous``), moves an old ``results.csv``
    that holds complete rows to ``results.previous.csv``, and the file is rewritten with the kept rows (which drops
    a torn last line and the stale rows of ``--resume``). A run that produces no row leaves both files as they
    were, unless the kept rows differ from the file's (``rewrite``: a ``--resume`` that only drops or reorders).
    """

    def __init__(self, path: Path, existing: list[dict[str, str]], machine: str, keep_previous: bool,
                 rewrite: bool = False):
        self.path, self.existing, self.machine, self.keep_previous = path, existing, machine, keep_previous
        self.rewrite = rewrite
        self.scenes_with_def = {r["scene"] for r in existing if r.get("scene_def")}
        self.fh: io.TextIOWrapper | None = None

    def _open(self) -> None:
        path = self.path
        if self.keep_previous and path.exists() and _holds_rows(path):
            previous = path.with_name("results.previous.csv")
            os.replace(path, previous)     # a fresh run does not silently lose the last campaign
            log.warning("%s held an earlier run: kept as %s%s", path, previous,
                        "" if self.rewrite else " (use --resume to continue it instead)")
        tmp = path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(self.existing)
        os.replace(tmp, path)
        self.fh = open(path, "a", newline="", encoding="utf-8")

    def write(self, row: dict[str, Any], scene_def: dict) -> None:
        if self.fh is None:
            self._open()
        assert self.fh is not None   # _open opens it
        if row["scene"] not in self.scenes_with_def:
            row["scene_def"] = json.dumps(scene_def, separators=(",", ":"))
            self.scenes_with_def.add(row["scene"])
        row["machine"] = self.machine
        buf = io.StringIO()
        csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore").writerow({k: _fmt(row.get(k)) for k in COLUMNS})
        self.fh.write(buf.getvalue())   # one write per row, then flushed: a row is on disk as soon as it is done
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self) -> None:
        if self.fh is None and self.rewrite:
            self._open()
        if self.fh is not None:
            self.fh.close()


# ---------------------------------------------------------------------------------------------------- the run
def _worker_init(parent: int) -> None:
    """Initializer of a local pool worker: exit with the run's process, then import the heavy modules once."""
    _exit_with_parent(parent)
    _warm_up()


def _warm_up() -> None:
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        import optplan.pipeline  # noqa: F401 - import the heavy modules once per worker, before forking cells
    except Exception as e:
        log.debug("warm-up import failed: %s", e)


def _pool(jobs: int) -> ProcessPoolExecutor:
    """The local pool: ``jobs`` spawned workers that exit when this process dies (see :func:`_exit_with_parent`)."""
    return ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=_worker_init,
                               initargs=(os.getpid(),))


_WAIT_S = 0.5
"""How long :func:`_wait_first` waits with Ctrl-C held back, seconds (an interrupt is taken within this)."""


def _wait_first(pending: dict) -> set:
    """The futures of ``pending`` done after a wait of at most :data:`_WAIT_S`, with a Ctrl-C meanwhile held back
    and taken when the wait returns: a KeyboardInterrupt raised inside ``concurrent.futures.wait`` can leave futures'
    locks held (it takes them one by one), and the pool's shutdown then waits for them forever."""
    if threading.current_thread() is not threading.main_thread():
        return wait(pending, timeout=_WAIT_S, return_when=FIRST_COMPLETED)[0]
    held: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    try:
        return wait(pending, timeout=_WAIT_S, return_when=FIRST_COMPLETED)[0]
    finally:
        signal.signal(signal.SIGINT, previous)
        if held and callable(previous):
            previous(signal.SIGINT, None)           # Python's default handler raises KeyboardInterrupt here
        elif held and previous == signal.SIG_DFL:
            raise KeyboardInterrupt


def _local(cells: list[Cell], jobs: int) -> Generator[dict[str, Any], None, None]:
    pool = _pool(jobs)
    try:
        pending = {pool.submit(execute, c): c for c in cells}
        while pending:
            done = _wait_first(pending)
            for fut in done:
                cell = pending.pop(fut)
                try:
                    yield fut.result()
                except Exception as e:
                    row: dict[str, Any] = dict.fromkeys(COLUMNS, "")
                    row.update(_scene_columns(cell), status="error", success=False,
                               error=f"error: worker failed: {type(e).__name__}: {e}")
                    yield row
    finally:
        for proc in list(getattr(pool, "_processes", {}).values()):
            if proc.is_alive():
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


def _connect(address: Any) -> tuple[Any, bool]:
    """A Dask client for ``address`` (a scheduler address or a client) and whether we own it (and close it).

    Raises
    ------
    InputError
        When Dask distributed is not installed, or the address is not one or its scheduler does not answer within
        ``_CONNECT_TIMEOUT_S``; raised before the run touches any file.
    """
    try:
        from distributed import Client
    except ImportError as e:
        raise InputError("command line", "--scheduler", address,
                         "needs Dask distributed: pip install 'optplan[cluster]'") from e
    if isinstance(address, Client):
        return address, False
    if not isinstance(address, str) or not address.strip():
        raise InputError("command line", "--scheduler", address, "expected a scheduler address, e.g. tcp://host:8786")
    try:
        return Client(address, timeout=_CONNECT_TIMEOUT_S), True
    except (ValueError, TypeError) as e:
        raise InputError("command line", "--scheduler", address,
                         f"not a scheduler address ({e}); expected e.g. tcp://host:8786") from e
    except (OSError, TimeoutError) as e:
        raise InputError("command line", "--scheduler", address,
                         f"no Dask scheduler answered within {_CONNECT_TIMEOUT_S:g} s ({type(e).__name__}: {e})") from e


def _dask(cells: list[Cell], client: Any, own: bool) -> Generator[dict[str, Any], None, None]:
    from distributed import as_completed

    try:
        futures = [client.submit(execute, c, key=f"optplan-cell-{i}-{abs(hash(c.cell_id))}", pure=False)
                   for i, c in enumerate(cells)]
        by_key = {f.key: c for f, c in zip(futures, cells, strict=True)}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as e:
                row: dict[str, Any] = dict.fromkeys(COLUMNS, "")
                row.update(_scene_columns(by_key[fut.key]), status="error", success=False,
                           error=f"error: dask task failed: {type(e).__name__}: {e}")
                yield row
    finally:
        if own:
            client.close()


_DROPPED = {"gone": "of cells no longer in the suite", "edited": "run on another version of their scene or method",
            "malformed": "malformed", "repeated": "repeating a cell (its last row kept)"}
"""Why ``--resume`` drops a row, as its warning says it."""


def _refreshed(row: dict[str, str], cell: Cell) -> dict[str, str]:
    """A kept row with the suite's current name, positions and provenance (they order the report; no result)."""
    return {**row, "suite": cell.suite, "scene_index": str(cell.scene_index), "method_index": str(cell.method_index),
            "family": str(cell.provenance.get("family", "")), "seed": str(cell.provenance.get("seed", ""))}


def _with_scene_defs(rows: list[dict[str, str]], cells: dict[str, Cell]) -> list[dict[str, str]]:
    """``rows`` with each scene's drawing (``scene_def``) on one of them: it is stored once per scene, and the row
    that held it may be the one dropped."""
    drawn = {r["scene"] for r in rows if r.get("scene_def")}
    for r in rows:
        if r["scene"] not in drawn:
            r["scene_def"] = json.dumps(cells[r["cell"]].scene, separators=(",", ":"))
            drawn.add(r["scene"])
    return rows


def _still_valid(rows: list[dict[str, str]], cells: list[Cell], path: Path) -> tuple[list[dict[str, str]], int]:
    """The rows ``--resume`` keeps, and how many it drops.

    A row is kept only when its cell is in the suite, its ``cell_hash`` is the cell's and its result is well formed
    (:func:`row_problem`); of a cell written twice, the last such row. Rows of cells no longer in the suite are
    dropped for good, the others' cells run again. Kept rows stay in the file's order and take the suite's name,
    positions and provenance (:func:`_refreshed`).
    """
    by_id = {c.cell_id: c for c in cells}
    last: dict[str, dict[str, str]] = {}
    why: dict[str, list[str]] = {k: [] for k in _DROPPED}
    for r in rows:
        cell = by_id.get(r["cell"])
        problem = row_problem(r, cell) if cell is not None else None
        if cell is None:
            why["gone"].append(r["cell"])
        elif r.get("cell_hash") != cell.cell_hash:
            why["edited"].append(r["cell"])
        elif problem is not None:
            why["malformed"].append(f"{r['cell']} ({problem[0]}: {problem[1]})")
        else:
            if r["cell"] in last:
                why["repeated"].append(r["cell"])
            last[r["cell"]] = r
    kept = _with_scene_defs([_refreshed(r, by_id[cell]) for cell, r in last.items()], by_id)
    dropped = sum(len(v) for v in why.values())
    if dropped:
        parts = [f"{len(v)} {_DROPPED[k]} ({', '.join(v[:3])}{', ...' if len(v) > 3 else ''})"
                 for k, v in why.items() if v]
        log.warning("%s: --resume drops %d of its %d rows: %s; only cells of the suite run again (the file as it "
                    "was: results.previous.csv)", path, dropped, len(rows), "; ".join(parts))
    return kept, dropped


def run_suite(suite: Suite | str | os.PathLike, out_dir: str | os.PathLike, *, jobs: int | None = None,
              resume: bool = False, scheduler: Any = None, progress: bool = True,
              only: Iterable[str] | None = None) -> RunSummary:
    """Run every cell of a suite and append each finished row to ``out_dir/results.csv``.

    Parameters
    ----------
    suite : Suite or path
        A loaded suite or a suite file.
    out_dir : path
        Output folder (created); ``results.csv`` lives there.
    jobs : int, optional
        Worker processes (default: the number of CPUs), at most :data:`MAX_JOBS` and the number of cells to run.
        Ignored with ``scheduler``.
    resume : bool
        Keep the finished rows of an existing ``results.csv`` whose ``cell_hash`` still matches and run the other
        cells (missing, or with an edited scene or method); without it an existing ``results.csv`` is moved to
        ``results.previous.csv`` (one generation) when the first new row is written, and the run starts afresh.
    scheduler : str or distributed.Client, optional
        Address of a Dask distributed scheduler (or a client): the cells run there instead of locally.
    progress : bool
        Show a progress bar (tqdm) on stderr.
    only : iterable of str, optional
        Run only these cell ids (tests, re-runs).

    Raises
    ------
    InputError
        Bad suite, unreadable ``results.csv`` (with ``resume``) or bad ``scheduler``: before any file is touched.
    """
    from tqdm import tqdm

    from comparisons._report import machine_header

    if not isinstance(suite, Suite):
        suite = load_suite(suite)
    out = Path(out_dir)
    path = out / "results.csv"
    all_cells = cells_of(suite)
    cells = all_cells
    if only is not None:
        keep = set(only)
        cells = [c for c in cells if c.cell_id in keep]
    stored = read_results(path) if resume else []
    existing, dropped = _still_valid(stored, all_cells, path)
    client, own = _connect(scheduler) if scheduler is not None else (None, False)
    out.mkdir(parents=True, exist_ok=True)
    done = {r["cell"] for r in existing}
    todo = [c for c in cells if c.cell_id not in done]
    resumed = len(cells) - len(todo)
    writer = _Writer(path, existing, machine_header(PACKAGES), keep_previous=not resume or dropped > 0,
                     rewrite=resume and existing != stored)
    counts = {"ok": 0, "failed": 0, "skipped": 0, "timeout": 0, "error": 0}
    defs = {c.cell_id: c for c in todo}
    bar = tqdm(total=len(cells), initial=resumed, desc=f"compare {suite.name}", unit="cell", file=sys.stderr,
               disable=not progress, dynamic_ncols=True)
    workers = max(1, min(jobs or os.cpu_count() or 1, MAX_JOBS, len(todo)))
    source = _dask(todo, client, own) if client is not None else _local(todo, workers)
    try:
        for row in source:
            cell = defs[row["cell"]]
            row["cell_hash"] = cell.cell_hash
            writer.write(row, cell.scene)
            status = row["status"]
            key = ("timeout" if status == "timeout" else "error" if status == "error"
                   else "skipped" if status.startswith("skipped") else "ok" if row.get("success") is True
                   else "failed")
            counts[key] += 1
            bar.set_postfix_str(f"{row['scene']}: {row['method']}: {status[:40]}", refresh=False)
            bar.update(1)
    finally:
        source.close()   # stops the workers (and so their cells) on an interrupt
        bar.close()
        writer.close()
    return RunSummary(path, len(cells), resumed, len(todo), counts["ok"], counts["failed"], counts["timeout"],
                      counts["error"], counts["skipped"], dropped)
