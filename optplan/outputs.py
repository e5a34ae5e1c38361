"""The output folder of a plan (design contract): what :func:`write_outputs` writes for :func:`optplan.plan`, and
the writer every folder kind shares (:func:`write_folder`: staged, one writer, only optplan's own files replaced),
which :func:`optplan.write_survey` uses too.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from optplan._io import atomic_write, jsonable, signals_deferred
from optplan.errors import InputError
from optplan.folder import OUTPUT_FOLDERS, PLAN_FILES, STAGING_PREFIX, earlier_outputs, folder_lock, remove_old_lock
from optplan.setpoints import check_flyable, write_setpoints_csv

if TYPE_CHECKING:
    from optplan.pipeline import PlanResult

__all__ = ["write_outputs", "write_folder", "check_written", "plots_or_note", "finish_folder", "plan_plots",
           "plan_preview", "write_csv"]

log = logging.getLogger(__name__)


def write_outputs(result: PlanResult, out_dir: str | os.PathLike[str], *, plot: bool = True,
                  preview: bool = True) -> list[Path]:
    """Write the output folder of a plan (design contract) and return the files written.

    A failed plan writes ``summary.json`` and the paths it has, never setpoints or a trajectory. What a successful
    plan would have flown is judged again before anything is written (:func:`check_written`: a result changed
    after :func:`plan` is not written as a success). The folder is replaced as :func:`write_folder` says: never
    seen half-written, the earlier plan's files gone, no other file touched. ``plot`` draws ``plot.png``
    (``flight.png``), ``preview`` writes ``preview.html`` (:mod:`optplan.preview`).
    """
    return write_folder(out_dir, lambda staging: _write_files(result, staging, plot, preview), PLAN_FILES)


def write_folder(out_dir: str | os.PathLike[str], write: Callable[[Path], list[str]],
                 files: tuple[str, ...]) -> list[Path]:
    """Replace the output folder's plan with the files ``write(staging)`` writes (their names, ``summary.json``
    last; each one of the folder kind's ``files``, :data:`optplan.folder.PLAN_FILES` or ``SURVEY_FILES``), and
    return them.

    The folder always describes one plan and is never seen half-written: the files are written into a staging
    folder inside it; then, with SIGINT and SIGTERM held back, the earlier plan's ``summary.json`` is replaced by
    one that says the folder is being written (``success: false``, so ``export``, ``stream`` and ``fly`` take
    nothing from it, and its ``outputs`` name every file of both plans), the earlier plan's files this plan does not
    produce are removed (logged), and the new files are renamed into place, ``summary.json`` last. One writer at a
    time (:func:`optplan.folder.folder_lock`); a killed run leaves the earlier plan whole, or a folder that says it
    was cut short. Only files of the earlier plan (its ``summary.json``'s ``outputs``) are removed or replaced: a
    folder with files and no plan of ours is refused (:func:`optplan.folder.earlier_outputs`), and so is a plan
    that would replace a file the earlier plan did not write, before anything is changed. A plot that fails is
    logged and left out, it does not lose the plan.

    Raises
    ------
    InputError
        The folder holds files but no plan of ours, or a file this plan writes that is not the earlier plan's.
    """
    with folder_lock(out_dir) as out:
        earlier = earlier_outputs(out)
        for leftover in out.glob(f"{STAGING_PREFIX}*"):          # of a run killed while it wrote
            shutil.rmtree(leftover, ignore_errors=True)
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out))
        try:
            names = write(staging)
            undeclared = sorted(set(names) - set(files))
            if undeclared:      # a writer's slip: the folder's reader and the next writer would not know the file
                raise RuntimeError(f"wrote {', '.join(undeclared)}, not a file of this kind of folder ({files})")
            _refuse_theirs(out, earlier, names)
            with signals_deferred():
                if earlier:
                    log.warning("%s holds an earlier plan: replacing it", out)
                _atomic_text(out / "summary.json", json.dumps(_REPLACING | {"outputs": sorted(earlier | set(names))}))
                for name in sorted(earlier - set(names)):
                    if os.path.lexists(out / name):
                        log.warning("removing %s of an earlier plan: this plan does not produce it", out / name)
                        _remove(out / name)
                for name in names:                          # summary.json is the last one
                    if (out / name).is_dir():               # an earlier survey's flight folder
                        _remove(out / name)
                    os.replace(staging / name, out / name)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        remove_old_lock(out)
    return [out / name for name in names]


_REPLACING = {"success": False, "status": "incomplete: an optplan run was cut short while it wrote this folder",
              "reason": "the folder holds parts of two plans"}
"""The ``summary.json`` of a folder while its plan is replaced (left there if the run is killed meanwhile)."""


def _remove(path: Path) -> None:
    """Remove an earlier plan's file, or its flight or rehearsal folder (:data:`optplan.folder.OUTPUT_FOLDERS`)."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


def _refuse_theirs(out: Path, earlier: set[str], names: list[str]) -> None:
    """Refuse to replace a file (or remove a folder) that the earlier plan did not write."""
    theirs = [n for n in sorted(set(names) | earlier) if os.path.lexists(out / n)
              and (n not in earlier or (out / n).is_dir() != (n in OUTPUT_FOLDERS) or (out / n).is_symlink())]
    if theirs:
        raise InputError("output folder", "--out", str(out), f"holds {', '.join(theirs)}, which its earlier plan did "
                         "not write (not in its summary.json's outputs, or a folder): optplan replaces only its own "
                         "files; move them away or choose another --out")


def _write_files(result: PlanResult, folder: Path, plot: bool, preview: bool) -> list[str]:
    """Write the plan's files into ``folder``; their names, ``summary.json`` last."""
    scene = result.scene
    flown = result.success and result.minsnap is not None and result.setpoints is not None
    if flown:
        check_written(result)
    written: list[Path | str] = [write_csv(folder / "path.csv", ["x", "y", "z"], scene.lift(result.planner.path))]
    if result.smoother is not None and result.smoother.success:
        written.append(write_csv(folder / "smoothed.csv", ["x", "y", "z"], scene.lift(result.smoother.path)))
    if flown:
        minsnap, setpoints = result.minsnap, result.setpoints
        # flown: both set; check_written above found the trajectory (it raises without one)
        assert minsnap is not None and minsnap.trajectory is not None and setpoints is not None
        written.append(minsnap.trajectory.save(folder / "trajectory.json"))
        written.append(Path(write_setpoints_csv(setpoints, folder / "setpoints.csv")))
    summary = result.summary()
    if plot:
        written.extend(plots_or_note(lambda: plan_plots(result, folder), summary, "plot.png"))
    if preview:
        written.extend(plots_or_note(lambda: [plan_preview(result, folder)], summary, "preview.html"))
    return finish_folder(folder, written, summary)


def plan_preview(result: PlanResult, folder: Path) -> Path:
    """Write ``preview.html`` of ``result`` into the folder ``folder``."""
    from optplan.preview import PREVIEW_FILE, preview_of_plan, write_preview

    return write_preview(preview_of_plan(result), folder / PREVIEW_FILE)


def check_written(result: PlanResult) -> None:
    """Judge what a successful plan's folder would let be flown, again, before it is written: the setpoints by the
    one check of what is flown (:func:`optplan.setpoints.check_flyable`, in the result's scene for its vehicle), and
    the trajectory (what ``fly`` flies and ``--rate``/``--yaw`` re-sample) against them: its position, velocity and
    acceleration at every setpoint's time within 1 mm (1 mm/s, 1 mm/s²), and its duration the setpoints'.

    Raises
    ------
    SetpointLimitError, UnsafeSetpointsError
        The setpoints may not be flown (a result whose setpoints were changed after :func:`plan`).
    InputError
        The result has no trajectory, or one that is not the setpoints'.
    """
    sp, trajectory = result.setpoints, getattr(result.minsnap, "trajectory", None)
    src = "write_outputs()"
    if sp is None:
        raise InputError(src, "result.setpoints", None, "a successful plan needs its setpoints")
    check_flyable(sp, result.scene, result.vehicle)
    if trajectory is None:
        raise InputError(src, "result.minsnap.trajectory", None, "a successful plan needs its trajectory")
    if not 0.0 <= trajectory.duration - sp.t[-1] < 1.0 / sp.rate_hz + 1e-9 or sp.t[0] != 0.0:
        raise InputError(src, "result.minsnap.trajectory", f"{trajectory.duration:.6g} s", f"does not last as long as "
                         f"the setpoints ({sp.t[0]:.6g} to {sp.t[-1]:.6g} s at {sp.rate_hz:g} Hz): not their "
                         "trajectory")
    for order, (name, column) in enumerate((("position", sp.position), ("velocity", sp.velocity),
                                            ("acceleration", sp.acceleration))):
        gap = np.abs(np.asarray(trajectory.evaluate(sp.t, order), dtype=float) - column).max(axis=1)
        if gap.max() > 1e-3:
            k = int(np.argmax(gap))
            raise InputError(src, "result.minsnap.trajectory", f"{name} at t = {sp.t[k]:.3f} s", f"is {gap[k]:.3g} "
                             f"away from the setpoints': not their trajectory (changed after plan()?)")


def plots_or_note(draw: Callable[[], list[Path]], summary: dict[str, Any], what: str) -> list[Path]:
    """The figures ``draw()`` writes; a figure that fails is logged and noted in ``summary``, it must not lose a
    plan."""
    try:
        return draw()
    except Exception as e:  # any failure of a figure
        log.warning("the plot failed (%s: %s): %s left out", type(e).__name__, e, what)
        summary["plot_error"] = f"{type(e).__name__}: {e}"
        return []


def finish_folder(folder: Path, written: list[Path | str], summary: dict[str, Any]) -> list[str]:
    """Write ``summary.json`` (with its list of outputs) after the other files; every name, ``summary.json`` last."""
    names = [Path(p).name for p in written]
    summary["outputs"] = sorted(names) + ["summary.json"]
    _atomic_text(folder / "summary.json", json.dumps(jsonable(summary), indent=2) + "\n")
    return names + ["summary.json"]


def plan_plots(result: PlanResult, out: Path) -> list[Path]:
    """Draw ``plot.png`` (and ``flight.png`` after a simulated flight) of ``result`` into the folder ``out``."""
    from optplan.plots import plot_plan

    files = [plot_plan(result, out / "plot.png")]
    if result.flight is not None and result.flight.t.size:
        from optplan.fly import plot_flight

        files.append(Path(plot_flight(result.flight, result.scene, out / "flight.png")))
    return files


def _atomic_text(path: Path, text: str) -> Path:
    return atomic_write(path, lambda fh: fh.write(text))


def write_csv(path: Path, header: list[str], rows: np.ndarray) -> Path:
    """Write ``rows`` under ``header`` to the CSV file ``path`` (9 decimals, atomically)."""
    def write(fh: IO[str]) -> None:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(np.round(rows, 9).tolist())

    return atomic_write(path, write)
