"""An ``optplan plan`` output folder: written by one run at a time, read back by what flies it (README.md, "The
folder is the truth downstream").

``setpoints.csv`` is what will be flown. :func:`open_plan_folder` refuses a folder that holds nothing flyable and
says why (the plan failed, its simulated flight was rejected, it was planned without minimum snap, files are
missing, a field of ``summary.json`` has the wrong type or an absurd value) and what to run; :class:`PlanFolder`
gives the folder's own setpoints (yaw included), trajectory, scene and vehicle as ``summary.json`` records them.

The re-check of what is flown is bound to the plan: ``summary.json``'s ``reference`` (:func:`plan_reference`)
holds the sha256 of the scene file's bytes and of every file it references (a DEM, a mesh), a digest of each key
of the scene the plan was made in, and the digest of the vehicle's limits. :meth:`PlanFolder.scene` and
:meth:`PlanFolder.vehicle` refuse a scene or a vehicle that is not the plan's, and say what changed. The digests
catch edits and mix-ups, not forgery: whoever rewrites them by hand can make a folder say anything.

:func:`folder_lock` holds a folder for its one writer (``flock`` on the folder's own descriptor, so nothing is
left in it) and refuses a folder that holds files but no plan of ours: ``--out`` never deletes a file that
optplan did not write.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import math
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from optplan.errors import InputError

if TYPE_CHECKING:
    from apf.scene import Scene
    from optplan.setpoints.sampling import Setpoints
    from optplan.trajectory import Trajectory
    from optplan.vehicle import VehicleProfile

__all__ = ["PlanFolder", "open_plan_folder", "folder_lock", "plan_reference", "earlier_outputs", "OUTPUT_FILES",
           "PLAN_FILES", "SURVEY_FILES", "REHEARSAL_FILES", "OUTPUT_FOLDERS", "FLIGHT_FOLDERS", "MAX_FLIGHTS",
           "scene_sha256", "add_outputs", "read_summary"]

PLAN_FILES = ("summary.json", "path.csv", "smoothed.csv", "trajectory.json", "setpoints.csv", "plot.png",
              "flight.png", "preview.html")
"""The files of a plan's folder (``optplan plan``, :func:`optplan.outputs.write_outputs`)."""
MAX_FLIGHTS = 20
"""Most flights a survey is split into (more is a survey to plan in parts, or with a larger battery)."""
FLIGHT_FOLDERS = tuple(f"flight-{k}" for k in range(1, MAX_FLIGHTS + 1))
"""The folders of a survey's flights (``flight-1/``...), each a survey folder of one flight."""
REHEARSAL_FILES = ("rehearsal.json", "rehearsal.png", "rehearsal")
"""What a rehearsal adds to a survey's folder (``optplan rehearse``, ``optplan survey --rehearse``): its summary, its
picture, and ``rehearsal/`` (the rendered images and COLMAP's sparse model)."""
OUTPUT_FOLDERS = (*FLIGHT_FOLDERS, "rehearsal")
"""The outputs that are folders (replaced whole)."""
SURVEY_FILES = (*PLAN_FILES, "photos.csv", "mission.plan", "vehicle.params", "geo.txt", "reference.csv", "gcp.csv",
                "kept.csv", "survey.png", "mission.kmz", *REHEARSAL_FILES, *FLIGHT_FOLDERS)
"""The files of a survey's folder (``optplan survey``, :func:`optplan.photogrammetry.write_survey`): a plan's and
the survey's own."""
OUTPUT_FILES = tuple(dict.fromkeys(PLAN_FILES + SURVEY_FILES))
"""Every file an output folder of either kind may hold: a new plan replaces those of the earlier plan's that its
``summary.json`` lists (``outputs``), and no other file."""
STAGING_PREFIX = ".optplan-staging-"
"""The staging folders a writer makes inside the output folder (removed when it ends; a killed run's are removed by
the next writer)."""
_OLD_LOCK = ".optplan.lock"
"""The lock file earlier versions left in every output folder (removed by the next writer)."""
_FLYABLE = ("trajectory.json", "setpoints.csv")
_HELD: dict[Path, int] = {}
_MAX_CSV_ROW_BYTES = 512
"""More than a ``setpoints.csv`` row of 15 numbers takes (``write_setpoints_csv``: about 250 bytes)."""
_SCENE_KEYS = ("name", "dimension", "bounds", "start", "goal", "clearance", "ground_clearance", "field", "altitude",
               "obstacles", "vehicle", "origin", "survey")
_BOUND_FIELDS = {"start": "start", "goal": "goal", "clearance_m": "clearance", "ground_clearance_m": "ground_clearance"}
"""summary.json's fields that the re-check loads the scene with, and the scene key each one must equal."""


# -- the one writer ------------------------------------------------------------------------------------------------

@contextlib.contextmanager
def folder_lock(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold the output folder ``path`` (created if needed) for one writer, or refuse a second one.

    The lock is ``fcntl.flock`` on the folder's own descriptor (released when the process ends, however it ends;
    no file is left in the folder). Re-entrant within a process, so ``optplan plan`` holds its folder for the whole
    run and :func:`optplan.outputs.write_outputs` takes it again to write. On first taking it, a folder that holds
    files but no plan of ours is refused (:func:`earlier_outputs`), before any planning.

    Raises
    ------
    InputError
        ``path`` exists and is not a folder, cannot be created or written, another process holds it, or it holds
        files and no ``summary.json`` of an optplan plan.
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise InputError("output folder", "--out", str(folder), "exists and is not a folder: choose another --out")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        key = folder.resolve()
        held = key in _HELD
        fd = None if held else os.open(key, os.O_RDONLY | os.O_DIRECTORY)
    except OSError as e:
        raise InputError("output folder", "--out", str(folder), f"cannot be written ({e.strerror or e})") from e
    if held:
        yield folder
        return
    assert fd is not None  # opened above when the folder was not held
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        os.close(fd)
        raise InputError("output folder", "--out", str(folder), "another optplan run is writing this folder now: "
                         "wait for it to finish or choose another --out") from e
    _HELD[key] = fd
    try:
        if not os.access(key, os.W_OK | os.X_OK):
            raise InputError("output folder", "--out", str(folder), "cannot be written (permission denied)")
        earlier_outputs(folder)
        yield folder
    finally:
        del _HELD[key]
        os.close(fd)


def earlier_outputs(folder: str | os.PathLike[str]) -> set[str]:
    """The files of the plan ``folder`` holds, which a new plan may replace: its ``summary.json``'s ``outputs``
    (names of :data:`OUTPUT_FILES`); the empty set for an empty folder (or one holding only what a writer leaves
    when it is killed).

    Raises
    ------
    InputError
        The folder holds files but no ``summary.json`` of an optplan plan (none, unreadable, or without an
        ``outputs`` list of optplan's file names): nothing in it is replaced; choose an empty folder or a new one.
    """
    folder = Path(folder)
    entries = sorted(p.name for p in folder.iterdir() if not (p.name.startswith(STAGING_PREFIX) or p.name == _OLD_LOCK))
    if not entries:
        return set()
    outputs = _outputs_of(folder / "summary.json")
    if outputs is None:
        shown = ", ".join(entries[:6]) + (f" and {len(entries) - 6} more" if len(entries) > 6 else "")
        why = "no summary.json" if "summary.json" not in entries else "a summary.json that optplan did not write"
        raise InputError("output folder", "--out", str(folder), f"holds files of its own ({shown}) and {why}: "
                         "optplan replaces only the files of its own earlier plan, so it writes nothing here; choose "
                         "an empty folder or a new one for --out")
    return outputs


def _outputs_of(summary_file: Path) -> set[str] | None:
    """The ``outputs`` of an optplan ``summary.json``, or ``None`` when it is not one."""
    from apf.scene import load_document

    if summary_file.is_symlink() or not summary_file.is_file():
        return None
    try:
        summary = load_document(summary_file, fmt="json", error=InputError)
    except InputError:
        return None
    outputs = summary.get("outputs") if isinstance(summary, Mapping) else None
    if not (isinstance(outputs, list) and "summary.json" in outputs
            and all(isinstance(n, str) and n in OUTPUT_FILES for n in outputs)):
        return None
    return set(outputs)


def add_outputs(folder: Path, names: tuple[str, ...], change: Callable[[dict[str, Any]], None] | None = None) -> None:
    """Add ``names`` (files written into an existing output folder, under its lock) to its ``summary.json``'s
    ``outputs``, so the next plan replaces them, after ``change(summary)`` if given."""
    from optplan._io import atomic_write, jsonable

    file = folder / "summary.json"
    summary = json.loads(file.read_text())
    summary["outputs"] = sorted(set(summary.get("outputs", [])) | set(names))
    if change is not None:
        change(summary)
    text = json.dumps(jsonable(summary), indent=2) + "\n"
    atomic_write(file, lambda fh: fh.write(text))


def remove_old_lock(folder: Path) -> None:
    """Remove the lock file an earlier optplan left in ``folder`` (the lock is no longer a file)."""
    with contextlib.suppress(OSError):
        (folder / _OLD_LOCK).unlink(missing_ok=True)


# -- the reference the re-check is bound to --------------------------------------------------------------------------

def plan_reference(scene: Any, vehicle: Any) -> dict[str, Any]:
    """What ``summary.json`` records so that the re-check of what is flown checks against the plan's own scene
    and vehicle (``reference``).

    ``scene_files``: the sha256 of the bytes of the scene file (``scene.source``) and of every file it references
    (a terrain's DEM, a mesh), ``None`` for a file that cannot be read; ``scene_sha256``: one digest of them all;
    ``scene_keys``: a digest of each key of the scene the plan was made in (:meth:`apf.Scene.to_dict`: bounds,
    obstacles, clearance, start ...), so that a scene changed after loading, or a recorded start or clearance
    edited, is not taken for the file's; ``vehicle_sha256``: a digest of the vehicle's limits (its name left out).
    A scene planned from a mapping (no file) records no files. Bytes rather than the loaded geometry: the hash
    needs no parse to check, names the file that changed, and does not depend on the reader's version.
    """
    entries = _scene_files(scene)
    return {"scene_sha256": _combined(entries), "scene_files": entries,
            "scene_keys": {k: _digest(v) for k, v in _scene_record(scene).items()},
            "vehicle_sha256": vehicle_digest(vehicle)}


def scene_sha256(scene: Any) -> str | None:
    """The digest of the bytes of the scene's file and of every file it references (``reference.scene_sha256``
    of :func:`plan_reference`); ``None`` when one cannot be read or the scene has no file."""
    entries = _scene_files(scene)
    return _combined(entries) if entries else None


def _scene_files(scene: Any) -> list[dict[str, Any]]:
    files = [] if _no_file(scene.source) else [(scene.source, Path(scene.source))] + _references(scene,
                                                                                                 scene.source)
    return [{"file": name, "sha256": _file_sha256(path)} for name, path in files]


def vehicle_digest(vehicle: Any) -> str:
    """The sha256 of a vehicle profile's limits (every field but its name)."""
    limits = {k: v for k, v in dataclasses.asdict(vehicle).items() if k != "name"}
    return _digest(limits)


def _no_file(source: str) -> bool:
    return not source or source.startswith("<")


def _references(scene: Any, scene_path: str | Path) -> list[tuple[str, Path]]:
    """``(name as the scene gives it, path)`` of every file the scene's obstacles were read from, found as the
    scene reader finds them (relative to the scene file's folder)."""
    out: dict[str, Path] = {}
    for obstacle in scene.obstacles:
        name = getattr(obstacle, "file", None)
        if isinstance(name, str) and name not in out:
            out[name] = _resolved(name, Path(scene_path))
    return list(out.items())


def _scene_record(scene: Any) -> dict[str, Any]:
    data = scene.to_dict()
    data["ground_clearance"] = scene.ground_clearance
    return {k: data.get(k) for k in _SCENE_KEYS}


def _canonical(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _canonical(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_canonical(v) for v in x]
    if isinstance(x, int | float) and not isinstance(x, bool):
        return float(x)
    return x


def _digest(x: Any) -> str:
    text = json.dumps(_canonical(x), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _file_sha256(path: Path) -> str | None:
    h = hashlib.sha256()
    try:
        if not path.is_file():
            return None
        with path.open("rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


def _combined(entries: list[dict[str, Any]]) -> str | None:
    if any(e["sha256"] is None for e in entries):
        return None
    return _digest([[e["file"], e["sha256"]] for e in entries])


# -- reading a folder ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PlanFolder:
    """A complete, successful plan folder (see :func:`open_plan_folder`: its summary's fields are checked)."""

    path: Path
    """The folder."""
    summary: dict[str, Any]
    """Its ``summary.json``."""

    @property
    def _file(self) -> str:
        return str(self.path / "summary.json")

    def setpoints(self, vehicle: str | Path | None = None) -> Setpoints:
        """The folder's ``setpoints.csv`` (yaw included), at its recorded rate, for ``vehicle`` (default the
        recorded one, see :meth:`vehicle`).

        The file must hold ``setpoints.count`` rows (its size is checked before it is read), one every
        ``1 / setpoints.rate_hz`` seconds and the last at ``setpoints.duration_s``
        (:func:`optplan.setpoints.sampling.sample_times`): a summary that says another rate would send the setpoints
        faster or slower than they were checked.
        """
        import numpy as np

        from optplan.setpoints import read_setpoints_csv
        from optplan.setpoints.sampling import sample_times

        recorded = self.summary["setpoints"]
        count, rate = recorded["count"], recorded["rate_hz"]
        csv = self.path / "setpoints.csv"
        size = csv.stat().st_size
        if size > (count + 1) * _MAX_CSV_ROW_BYTES:
            raise InputError(str(csv), "<file>", f"{size} bytes", f"is larger than the {count} rows summary.json "
                             "records (setpoints.count) can be: the folder is not one plan; re-run `optplan plan`")
        sp = read_setpoints_csv(csv, rate_hz=rate)
        if len(sp) != count:
            raise InputError(str(csv), "<rows>", len(sp), f"summary.json records {count} setpoints "
                             "(setpoints.count): the folder is not one plan; re-run `optplan plan`")
        due = sample_times(recorded["duration_s"], rate)
        gap = np.abs(sp.t - due)
        if gap.max() > 1e-6:
            k = int(np.argmax(gap))
            raise InputError(self._file, "setpoints.rate_hz", rate, f"is not the rate of setpoints.csv (sample {k} "
                             f"at t = {sp.t[k]:.6g} s, not {due[k]:.6g} s): "
                             "they would be sent faster or slower than they were checked; re-run `optplan plan`")
        return dataclasses.replace(sp, vehicle=self.vehicle(vehicle))

    def trajectory(self) -> Trajectory:
        """The folder's ``trajectory.json``."""
        from optplan.trajectory import Trajectory

        return Trajectory.load(self.path / "trajectory.json")

    @property
    def yaw(self) -> dict[str, Any]:
        """The yaw the setpoints were sampled with (``summary.json``'s ``setpoints.yaw``: mode, look-at point,
        limits)."""
        return dict(self.summary["setpoints"]["yaw"])

    def vehicle(self, override: str | Path | None = None) -> VehicleProfile:
        """The vehicle profile: ``override``, else the one recorded (a custom profile must be given again); either
        must have the limits the plan was made for (``reference.vehicle_sha256``).

        Raises
        ------
        InputError
            A custom profile not given; a profile whose limits are not the plan's (another vehicle, an edited
            profile file, an edited ``vehicle`` in ``summary.json``, a built-in changed by another optplan).
        """
        from optplan.vehicle import BUILTIN_VEHICLES, load_vehicle

        name = self.summary["vehicle"]
        if override is not None:
            profile = load_vehicle(override, source="--vehicle")
            source, key, value = "command line", "--vehicle", str(override)
        elif name not in BUILTIN_VEHICLES:
            raise InputError(self._file, "vehicle", name, "was planned with a custom profile: give it with "
                             "--vehicle FILE")
        else:
            profile = load_vehicle(name)
            source, key, value = self._file, "vehicle", name
        if vehicle_digest(profile) != self.summary["reference"]["vehicle_sha256"]:
            raise InputError(source, key, value, f"is not the vehicle profile the plan was made for ({self._file} "
                             f"records {name!r} and the digest of its limits): give that profile, or plan for this "
                             f"one (`optplan plan SCENE --vehicle {value} --out {self.path}`)")
        return profile

    def scene(self) -> Scene:
        """The scene the plan was made in: ``scene_file`` with the recorded start, goal and clearance (a relative
        path is taken from the working directory, then from the folder), refused unless its files and every key
        are the plan's (``reference``).

        Raises
        ------
        InputError
            No scene file recorded or found; the scene file or a file it references (DEM, mesh) changed since the
            plan (a mismatched sha256) or cannot be read; a recorded start, goal, clearance or ground clearance
            that is not the plan's; a loaded scene that is not the one the plan was made in (say, changed in Python
            after loading).
        """
        from apf import load_scene

        recorded = self.summary.get("scene_file")
        if not recorded or _no_file(recorded):
            raise InputError(self._file, "scene_file", recorded,
                             "the plan records no scene file (planned from Python?): give --scene FILE")
        if not self.summary["reference"]["scene_files"]:
            raise InputError(self._file, "reference.scene_files", [], f"records no sha256 of the scene file "
                             f"{recorded}, so nothing binds the setpoints to it: {self._rerun}")
        path = Path(recorded)
        if not path.is_absolute() and not path.is_file() and (self.path / path).is_file():
            path = self.path / path
        if not path.is_file():
            raise InputError(self._file, "scene_file", recorded, "no such scene file (moved?): give --scene FILE")
        self._check_bound_fields()
        self._check_files(path)
        s = self.summary
        scene = load_scene(path, start=s["start"], goal=s["goal"], clearance=s["clearance_m"])
        keys = s["reference"]["scene_keys"]
        changed = [k for k, v in _scene_record(scene).items() if keys.get(k) != _digest(v)]
        if changed or set(keys) != set(_SCENE_KEYS):
            what = ", ".join(changed) or "keys"
            raise InputError(self._file, "reference.scene_keys", what, f"the scene {recorded} gives is not the scene "
                             f"the plan was made in (its {what} differ: changed after loading, or by another optplan "
                             f"version): {self._rerun}")
        return scene

    @property
    def _rerun(self) -> str:
        return f"re-run `optplan plan {self.summary.get('scene_file') or 'SCENE'} --out {self.path}`"

    def _check_bound_fields(self) -> None:
        keys = self.summary["reference"]["scene_keys"]
        for field, key in _BOUND_FIELDS.items():
            value = self.summary[field]
            if keys.get(key) != _digest(value):
                raise InputError(self._file, field, value, f"is not the {key.replace('_', ' ')} the plan was made "
                                 f"with (reference.scene_keys.{key}: edited after the plan?): {self._rerun}")

    def _check_files(self, scene_path: Path) -> None:
        """The scene file's and its references' bytes against the recorded sha256 (before anything is parsed)."""
        ref = self.summary["reference"]
        entries = ref["scene_files"]
        if _combined(entries) != ref["scene_sha256"]:
            raise InputError(self._file, "reference.scene_sha256", ref["scene_sha256"], "is not the digest of "
                             f"reference.scene_files (summary.json edited after the plan?): {self._rerun}")
        paths = [scene_path] + [_resolved(e["file"], scene_path) for e in entries[1:]]
        for k, (entry, path) in enumerate(zip(entries, paths, strict=True)):
            now = _file_sha256(path)
            key = "scene_file" if k == 0 else f"reference.scene_files[{k}]"
            value = self.summary["scene_file"] if k == 0 else entry["file"]
            if now is None:
                raise InputError(self._file, key, value, f"{path} cannot be read: the scene the plan was made in is "
                                 "not there; restore it or give --scene FILE")
            if entry["sha256"] is None:
                raise InputError(self._file, key, value, f"could not be read when the plan was written, so nothing "
                                 f"binds the setpoints to it: {self._rerun}")
            if now != entry["sha256"]:
                raise InputError(self._file, key, value, f"{path} changed since the plan (sha256 "
                                 f"{entry['sha256'][:12]}... recorded, {now[:12]}... now): the setpoints were "
                                 f"checked in another scene; {self._rerun}")


def _resolved(name: str, scene_path: Path) -> Path:
    path = Path(name).expanduser()
    return path if path.is_absolute() else scene_path.parent / path


def read_summary(folder: Path, commands: str = "optplan plan") -> dict[str, Any]:
    """The ``summary.json`` of an output folder, a JSON object (``commands``: what writes such a folder, for the
    message).

    Raises
    ------
    InputError
        No ``summary.json`` there, or one that does not read as a JSON object.
    """
    from apf.scene import load_document

    file = folder / "summary.json"
    if not file.is_file():
        first = commands.split(" or ")[0]
        raise InputError("command line", "DIR", str(folder), f"is not an {commands} output folder (no "
                         f"summary.json): run {first.rstrip('`')} SCENE --out DIR` first")
    summary = load_document(file, fmt="json", error=InputError)
    if not isinstance(summary, dict):
        raise InputError(str(file), "<top level>", type(summary).__name__, "expected a JSON object")
    return summary


def open_plan_folder(path: str | os.PathLike[str]) -> PlanFolder:
    """Open the output folder of a successful ``optplan plan`` run, or say why there is nothing to fly in it.

    Every field of ``summary.json`` that is read downstream is checked for its type and range (``success`` is a
    success only when it is JSON ``true``; ``setpoints.rate_hz`` within the setpoint rates; counts and durations
    bounded) before anything else is read.

    Raises
    ------
    InputError
        Not a folder with a ``summary.json``; a failed plan (its status, and that its simulated flight was
        rejected when it was); a plan without minimum snap; a folder missing ``trajectory.json`` or
        ``setpoints.csv``; a folder of an older optplan (no ``reference``); a field of the wrong type or out of
        range (the file, the key and the value). Each message says what to run.
    """
    folder = Path(path)
    summary_file = folder / "summary.json"
    summary = read_summary(folder, "`optplan plan`")
    check = _Checker(str(summary_file))
    scene_file = summary.get("scene_file")
    if scene_file is not None:
        check.text(scene_file, "scene_file")
    rerun = f"re-run `optplan plan {scene_file or 'SCENE'} --out {folder}`"
    _check_outcome(summary, check, rerun)
    missing = [name for name in _FLYABLE if not (folder / name).is_file()]
    if missing:
        raise InputError(str(folder), "<files>", ", ".join(missing), f"missing although summary.json records a "
                         f"successful plan (the folder is incomplete): {rerun}")
    _check_flyable_fields(summary, check, rerun)
    return PlanFolder(folder, summary)


def _check_outcome(summary: dict[str, Any], check: _Checker, rerun: str) -> None:
    """Refuse a plan that did not succeed (``success`` must be JSON ``true``) or has no trajectory."""
    success = summary.get("success")
    if not isinstance(success, bool):
        raise InputError(check.source, "success", success, "expected true or false (JSON): only true is a "
                         f"successful plan; {rerun}")
    status = check.text(summary.get("status", "?"), "status")
    reason = check.text(summary.get("reason", ""), "reason", empty=True)
    if not success:
        why = f"{status} ({reason})" if reason and reason != status else status
        if "flight" in summary:
            hint = ("the simulated flight did not track it safely; try a gentler --vehicle (e.g. intel-aero), or "
                    "plan without --fly to fly it anyway at your own risk")
            raise InputError(check.source, "status", why, f"the plan was rejected: {hint}; then {rerun}")
        raise InputError(check.source, "status", why, f"the plan failed, so nothing in the folder may be flown; "
                         f"fix the scene or the options and {rerun}")
    survey = summary.get("survey")
    flights = survey.get("flights") if isinstance(survey, dict) else None
    if flights:
        here = Path(check.source).parent
        names = ", ".join(str(here / name) for name in FLIGHT_FOLDERS[:len(flights)]) if isinstance(
            flights, list) else "flight-1, ..."
        raise InputError(check.source, "survey.flights", f"{len(flights)} flights", "the survey is flown in "
                         f"several flights, each from its own folder: give them one at a time, in order: {names} "
                         "(docs/survey.md, Several flights)")
    if "trajectory" not in summary:
        raise InputError(check.source, "status", status, f"the plan has a path only (planned with --no-minsnap), "
                         f"no trajectory or setpoints: {rerun} without --no-minsnap")
    check.mapping(summary["trajectory"], "trajectory")


def _check_flyable_fields(summary: dict[str, Any], check: _Checker, rerun: str) -> None:
    """The types and ranges of the fields the setpoints, scene and vehicle are read with."""
    from optplan.setpoints.sampling import MAX_RATE_HZ, MAX_SAMPLES, MIN_RATE_HZ, YAW_MODES

    if "reference" not in summary:
        raise InputError(check.source, "reference", None, "is missing: the folder was written by an older optplan, "
                         "which did not bind the re-check to the plan's scene and vehicle; " + rerun)
    _check_reference(check.mapping(summary["reference"], "reference"), check)
    check.text(summary.get("vehicle"), "vehicle")
    if "survey" in summary:                             # a survey's folder (``stream`` sends its photos.csv)
        check.mapping(summary["survey"], "survey")
    for key in ("start", "goal"):
        check.vector(summary.get(key), key)
    for key in ("clearance_m", "ground_clearance_m"):
        check.number(summary.get(key), key, 0.0, math.inf)
    sp = check.mapping(summary.get("setpoints"), "setpoints")
    count = check.integer(sp.get("count"), "setpoints.count", 1, MAX_SAMPLES)
    rate = check.number(sp.get("rate_hz"), "setpoints.rate_hz", MIN_RATE_HZ, MAX_RATE_HZ, low_open=True)
    duration = check.number(sp.get("duration_s"), "setpoints.duration_s", 0.0, MAX_SAMPLES / MIN_RATE_HZ)
    if count != max(math.floor(duration * rate + 1e-9), 1) + 1:     # as sample_times() samples
        raise InputError(check.source, "setpoints.count, rate_hz, duration_s", f"{count}, {rate:g}, {duration:g}",
                         f"do not agree ({count} setpoints at {rate:g} Hz do not last {duration:g} s): the "
                         f"setpoints would be sent faster or slower than they were checked; {rerun}")
    yaw = check.mapping(sp.get("yaw"), "setpoints.yaw")
    mode = check.text(yaw.get("mode"), "setpoints.yaw.mode")
    if mode not in YAW_MODES:
        raise InputError(check.source, "setpoints.yaw.mode", mode, f"expected one of {', '.join(YAW_MODES)}")
    if yaw.get("look_at") is not None:
        check.vector(yaw["look_at"], "setpoints.yaw.look_at")
    for key, value in yaw.items():
        if key not in ("mode", "look_at") and value is not None:
            check.number(value, f"setpoints.yaw.{key}", -math.inf, math.inf)


def _check_reference(ref: Mapping[str, Any], check: _Checker) -> None:
    for key in ("scene_sha256", "vehicle_sha256"):
        if key == "scene_sha256" and ref.get(key) is None:
            continue                                   # a scene file that could not be read: scene() refuses it
        check.sha256(ref.get(key), f"reference.{key}")
    files = ref.get("scene_files")
    if not isinstance(files, list) or len(files) > 10_000:
        raise InputError(check.source, "reference.scene_files", files, "expected a list of {file, sha256}")
    for k, entry in enumerate(files):
        entry = check.mapping(entry, f"reference.scene_files[{k}]")
        check.text(entry.get("file"), f"reference.scene_files[{k}].file")
        if entry.get("sha256") is not None:
            check.sha256(entry.get("sha256"), f"reference.scene_files[{k}].sha256")
    keys = check.mapping(ref.get("scene_keys"), "reference.scene_keys")
    for key, value in keys.items():
        check.sha256(value, f"reference.scene_keys.{key}")


@dataclass(frozen=True)
class _Checker:
    """Type and range checks of ``summary.json``'s fields: an :class:`InputError` naming the file, key and value."""

    source: str

    def fail(self, value: Any, key: str, want: str) -> InputError:
        return InputError(self.source, key, value, f"expected {want}: summary.json was edited or is not an optplan "
                          "plan's; re-run `optplan plan`")

    def mapping(self, value: Any, key: str) -> Mapping[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(value, key, "a JSON object")
        return value

    def text(self, value: Any, key: str, empty: bool = False) -> str:
        if not isinstance(value, str) or (not empty and not value.strip()) or "\0" in value or len(value) > 4096:
            raise self.fail(value, key, "a string" if empty else "a non-empty string")
        return value

    def number(self, value: Any, key: str, low: float, high: float, low_open: bool = False) -> float:
        ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
        if not ok or not (low < value <= high if low_open else low <= value <= high):
            span = f"{'above' if low_open else 'at least'} {low:g} and at most {high:g}"
            raise self.fail(value, key, "a finite number" + (f" {span}" if math.isfinite(high) else
                                                            f" of at least {low:g}" if math.isfinite(low) else ""))
        return float(value)

    def integer(self, value: Any, key: str, low: int, high: int) -> int:
        if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
            raise self.fail(value, key, f"a whole number from {low} to {high:,}")
        return value

    def vector(self, value: Any, key: str) -> list[float]:
        if not (isinstance(value, list) and len(value) in (2, 3)):
            raise self.fail(value, key, "a list of 2 or 3 finite numbers")
        return [self.number(v, key, -1e7, 1e7) for v in value]

    def sha256(self, value: Any, key: str) -> str:
        if not (isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)):
            raise self.fail(value, key, "a sha256 (64 hexadecimal digits)")
        return value
