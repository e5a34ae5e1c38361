"""An ``optplan plan`` output folder read back: what downstream commands fly (README.md, "The folder is the truth
downstream").

``setpoints.csv`` is what will be flown. :func:`open_plan_folder` refuses a folder that holds nothing flyable and
says why (the plan failed, its simulated flight was rejected, it was planned without minimum snap, files are
missing) and what to run; :class:`PlanFolder` gives the folder's own setpoints (yaw included), trajectory, scene
and vehicle as ``summary.json`` records them.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from optplan.errors import InputError

__all__ = ["PlanFolder", "open_plan_folder", "folder_lock", "LOCK_FILE"]

_FLYABLE = ("trajectory.json", "setpoints.csv")
LOCK_FILE = ".optplan.lock"
"""The lock file inside an output folder that its one writer holds (``fcntl.flock``: released when the process
ends, however it ends)."""
_HELD: dict[Path, int] = {}


@contextlib.contextmanager
def folder_lock(path: str | os.PathLike) -> Iterator[Path]:
    """Hold the output folder ``path`` (created if needed) for one writer, or refuse a second one.

    Re-entrant within a process, so ``optplan plan`` holds its folder for the whole run and
    :func:`optplan.pipeline.write_outputs` takes it again to write.

    Raises
    ------
    InputError
        ``path`` exists and is not a folder, cannot be created or written, or another process holds it.
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise InputError("output folder", "--out", str(folder), "exists and is not a folder: choose another --out")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        key = folder.resolve()
        if key in _HELD:
            yield folder
            return
        fd = os.open(key / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise InputError("output folder", "--out", str(folder), f"cannot be written ({e.strerror or e})") from e
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        os.close(fd)
        raise InputError("output folder", "--out", str(folder), "another optplan run is writing this folder now: "
                         "wait for it to finish or choose another --out") from e
    _HELD[key] = fd
    try:
        yield folder
    finally:
        del _HELD[key]
        os.close(fd)


@dataclass(frozen=True)
class PlanFolder:
    """A complete, successful plan folder (see :func:`open_plan_folder`)."""

    path: Path
    """The folder."""
    summary: dict[str, Any]
    """Its ``summary.json``."""

    def setpoints(self, vehicle: str | os.PathLike | None = None):
        """The folder's ``setpoints.csv`` (yaw included), at its recorded rate, for ``vehicle`` (default the
        recorded one, see :meth:`vehicle`)."""
        from optplan.setpoints import read_setpoints_csv

        recorded = self.summary.get("setpoints", {})
        sp = read_setpoints_csv(self.path / "setpoints.csv", rate_hz=recorded.get("rate_hz"))
        if recorded.get("count") not in (None, len(sp)):
            raise InputError(str(self.path / "setpoints.csv"), "<rows>", len(sp),
                             f"summary.json records {recorded['count']} setpoints: the folder is not one plan; "
                             "re-run `optplan plan`")
        return dataclasses.replace(sp, vehicle=self.vehicle(vehicle))

    def trajectory(self):
        """The folder's ``trajectory.json``."""
        from optplan.trajectory import Trajectory

        return Trajectory.load(self.path / "trajectory.json")

    @property
    def yaw(self) -> dict[str, Any]:
        """The yaw the setpoints were sampled with (``summary.json``'s ``setpoints.yaw``: mode, look-at point,
        limits)."""
        return dict(self.summary.get("setpoints", {}).get("yaw") or {})

    def vehicle(self, override: str | os.PathLike | None = None):
        """The vehicle profile: ``override``, else the one recorded (a custom profile must be given again)."""
        from optplan.vehicle import BUILTIN_VEHICLES, load_vehicle

        if override is not None:
            return load_vehicle(override, source="--vehicle")
        name = self.summary.get("vehicle")
        if name is not None and name not in BUILTIN_VEHICLES:
            raise InputError(str(self.path / "summary.json"), "vehicle", name,
                             "was planned with a custom profile: give it with --vehicle FILE")
        return load_vehicle(name)

    def scene(self):
        """The scene the plan was made in: ``scene_file`` with the recorded start, goal and clearance (a relative
        path is taken from the working directory, then from the folder)."""
        from apf import load_scene

        summary_file = self.path / "summary.json"
        recorded = self.summary.get("scene_file")
        if not recorded or recorded == "<mapping>":
            raise InputError(str(summary_file), "scene_file", recorded,
                             "the plan records no scene file (planned from Python?): give --scene FILE")
        path = Path(recorded)
        if not path.is_absolute() and not path.is_file() and (self.path / path).is_file():
            path = self.path / path
        if not path.is_file():
            raise InputError(str(summary_file), "scene_file", recorded,
                             "no such scene file (moved?): give --scene FILE")
        return load_scene(path, start=self.summary.get("start"), goal=self.summary.get("goal"),
                          clearance=self.summary.get("clearance_m"))


def open_plan_folder(path: str | os.PathLike) -> PlanFolder:
    """Open the output folder of a successful ``optplan plan`` run, or say why there is nothing to fly in it.

    Raises
    ------
    InputError
        Not a folder with a ``summary.json``; a failed plan (its status, and that its simulated flight was
        rejected when it was); a plan without minimum snap; a folder missing ``trajectory.json`` or
        ``setpoints.csv``. Each message says what to run.
    """
    folder = Path(path)
    summary_file = folder / "summary.json"
    if not summary_file.is_file():
        raise InputError("command line", "DIR", str(folder), "is not an `optplan plan` output folder (no "
                         "summary.json): run `optplan plan SCENE --out DIR` first")
    try:
        summary = json.loads(summary_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(str(summary_file), "<file>", str(summary_file), f"cannot be read as JSON ({e})") from e
    if not isinstance(summary, dict):
        raise InputError(str(summary_file), "<top level>", type(summary).__name__, "expected a JSON object")
    rerun = f"re-run `optplan plan {summary.get('scene_file') or 'SCENE'} --out {folder}`"
    status, reason = summary.get("status", "?"), summary.get("reason", "")
    if not summary.get("success"):
        why = f"{status} ({reason})" if reason and reason != status else status
        if "flight" in summary:
            hint = ("the simulated flight did not track it safely; try a gentler --vehicle (e.g. intel-aero), or "
                    "plan without --fly to fly it anyway at your own risk")
            raise InputError(str(summary_file), "status", why, f"the plan was rejected: {hint}; then {rerun}")
        raise InputError(str(summary_file), "status", why, f"the plan failed, so nothing in the folder may be flown; "
                         f"fix the scene or the options and {rerun}")
    if "trajectory" not in summary:
        raise InputError(str(summary_file), "status", status, f"the plan has a path only (planned with --no-minsnap), "
                         f"no trajectory or setpoints: {rerun} without --no-minsnap")
    missing = [name for name in _FLYABLE if not (folder / name).is_file()]
    if missing:
        raise InputError(str(folder), "<files>", ", ".join(missing), f"missing although summary.json records a "
                         f"successful plan (the folder is incomplete): {rerun}")
    return PlanFolder(folder, summary)
