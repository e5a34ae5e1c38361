"""Resuming a survey after a battery swap or an interruption: the photos already taken, read from the survey's
folder (``optplan survey SCENE --resume DIR --from-photo N``, or ``--from-log FLIGHT.ulg``).

Photos are numbered in the order they are taken across the survey's flights (``photo_0001.jpg``... in ``geo.txt``
and ``reference.csv``; the rows of the survey folder's ``photos.csv``). Resuming from photo ``N`` keeps photos
``first`` to ``N - 1`` of the folder (and those it had kept itself, ``kept.csv``): their stations are not flown
again and they count in the coverage; the survey plans what is left, numbering its photos on from ``N``.

From the PX4 flight log of the flight that stopped (:func:`photo_from_log`, through pyulog): where each photo was
taken, ``camera_capture`` (what PX4's camera feedback publishes at each trigger: latitude, longitude, altitude above
mean sea level) or else each ``camera_trigger`` at the vehicle's ``vehicle_global_position`` then; each matched to the
nearest planned photo within half the least spacing of the lanes and photos (in 3-D where the origin gives the
geoid's height, else in plan view); ``N`` is the one after the last matched.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import apf
from optplan.errors import InputError
from optplan.photogrammetry.photos import PHOTO_COLUMNS, Photos, read_photo_rows
from optplan.photogrammetry.spec import SurveySpec

__all__ = ["Resume", "read_resume", "photo_from_log", "KEPT_COLUMNS", "LOG_TOPICS"]

KEPT_COLUMNS = PHOTO_COLUMNS
"""The columns of ``kept.csv``."""
LOG_TOPICS = ("camera_capture", "camera_trigger", "vehicle_global_position")
"""The topics of a PX4 ULog a resume reads."""
_SAME = ("gsd_cm", "overlap", "pitches_deg", "camera_profile")
"""What the resumed survey must ask for as the folder's did (else its stations are not the folder's)."""


@dataclass(frozen=True)
class Resume:
    """The photos kept from a survey's folder, and the number of the next one."""

    photos: Photos
    first_photo: int
    """The number the resumed survey's first photo gets (``N``)."""
    folder: str


def read_resume(folder: str | Path, from_photo: int | None, scene: apf.Scene, spec: SurveySpec,
                log: str | Path | None = None) -> Resume:
    """The photos of the survey folder ``folder`` before photo ``from_photo``, or before the one after the last that
    the PX4 flight log ``log`` took (module docstring), checked to be of this scene's survey as ``spec`` asks for
    it.

    Raises
    ------
    InputError
        Not a successful survey folder of this scene and request; ``from_photo`` not one of its photos' numbers; a
        ``photos.csv`` or ``kept.csv`` that does not read back.
    """
    from optplan.folder import scene_sha256

    folder = Path(folder)
    summary_file = folder / "summary.json"
    try:
        summary = json.loads(summary_file.read_text())
    except (OSError, ValueError) as e:
        raise InputError("command line", "--resume", str(folder), f"is not a survey folder ({e}): give the --out "
                         "folder of the survey being flown") from None
    s = summary.get("survey") if isinstance(summary, dict) else None
    if not isinstance(s, dict) or summary.get("success") is not True:
        raise InputError(str(summary_file), "success", summary.get("success") if isinstance(summary, dict) else None,
                         "not a successful survey's folder: only a survey that was flown can be resumed")
    if isinstance(s.get("flight"), dict):
        raise InputError("command line", "--resume", str(folder), f"is flight {s['flight'].get('index')} of a survey "
                         f"in several: give the survey's folder ({folder.parent}), whose photos are numbered across "
                         "its flights (the flights before this one are kept then too)")
    ref = summary.get("reference", {})
    if not isinstance(ref, dict) or ref.get("scene_sha256") != scene_sha256(scene):
        raise InputError(str(summary_file), "reference.scene_sha256", ref.get("scene_sha256") if isinstance(
            ref, dict) else None, f"the folder's survey was planned in another scene (or the scene file {scene.source} "
                         "or its DEM changed since): resume with the scene it was planned in")
    asked = spec.summary()
    for key in _SAME:
        if _plain(s.get(key)) != _plain(asked[key]):
            raise InputError(str(summary_file), f"survey.{key}", s.get(key), f"the resumed survey asks for "
                             f"{asked[key]}: resume with the request the folder was planned with (its stations are "
                             "where it took its photos)")
    was = s.get("convergence_deg_requested", 0.0)      # a folder of an older optplan faced the face
    if _plain(was) != _plain(asked["convergence_deg_requested"]):
        raise InputError(str(summary_file), "survey.convergence_deg_requested", was, f"the resumed survey asks for "
                         f"{asked['convergence_deg_requested']:g} degrees of convergence: resume with the folder's "
                         f"(--convergence {was:g}; its lanes, and so its stations, depend on it)")
    first = s.get("first_photo", 1)
    rows = read_photo_rows(folder / "photos.csv")
    last = first + len(rows) - 1
    if log is not None:
        from_photo = photo_from_log(log, rows, s, scene)
    if isinstance(from_photo, bool) or not isinstance(from_photo, int) or not first <= from_photo <= last:
        raise InputError("command line", "--from-photo", from_photo, f"expected the number of the first photo not "
                         f"taken, {first}..{last} (photo_{first:04d}.jpg to photo_{last:04d}.jpg of {folder})")
    kept = rows[:from_photo - first]
    if (folder / "kept.csv").is_file():         # a resumed survey's own kept photos come first
        kept = np.vstack([read_photo_rows(folder / "kept.csv"), kept])
    k = len(kept)
    photos = Photos(kept[:, 0], kept[:, 1:4], kept[:, 4], kept[:, 5], np.zeros(k, dtype=int), np.zeros(k),
                    np.zeros((0, 2)), np.full(k, np.nan))
    return Resume(photos, from_photo, str(folder))


def _plain(v: Any) -> Any:
    return json.loads(json.dumps(v))


def photo_from_log(log: str | Path, planned: np.ndarray, survey: dict[str, Any], scene: apf.Scene) -> int:
    """The number of the first photo not taken (module docstring) by the flight the PX4 ULog ``log`` recorded, of
    the survey whose photos are ``planned`` (``photos.csv``'s rows) and whose summary is ``survey`` (the ``survey``
    key of its ``summary.json``).

    Raises
    ------
    InputError
        A file that is not a ULog; a log without photos or whose photos match none planned; a scene without an
        origin (the log's positions cannot be placed); a survey of which the log took the last photo.
    """
    from optplan.setpoints.mission import Home

    log = Path(log)
    home = Home.of_scene(scene)
    if home is None:
        raise InputError("command line", "--from-log", str(log), f"the scene {scene.name!r} has no origin, so the "
                         "log's latitudes and longitudes cannot be placed in it: give --from-photo N")
    lat, lon, alt = _logged_photos(log)
    if home.geoid_height_m is None:     # heights above mean sea level unknown: matched in plan view
        taken = home.enu(lat, lon, np.full(len(lat), home.alt))[:, :2]
    else:
        taken = home.enu(lat, lon, alt + home.geoid_height_m)
    s = survey
    lanes = s.get("lanes", {})
    spacing = [v for v in [lanes.get("photo_spacing_m"), *lanes.get("lane_spacing_m", [])]
               if isinstance(v, int | float) and v > 0]
    tol = 0.5 * min(spacing, default=1.0)
    d = np.linalg.norm(taken[:, None] - planned[None, :, 1:1 + taken.shape[1]], axis=2)
    near = d.min(axis=1) <= tol
    if not near.any():
        raise InputError(str(log), "camera_capture", f"{len(taken)} photos", f"none within {tol:.1f} m of a photo "
                         "planned in the survey resumed: the log is of another survey (or its positions are off): give "
                         "--from-photo N")
    first = int(s.get("first_photo", 1))
    nxt = first + int(d[near].argmin(axis=1).max()) + 1
    if nxt > first + len(planned) - 1:
        raise InputError(str(log), "camera_capture", f"{len(taken)} photos", "the log's flight took the survey's last "
                         "photo: nothing is left to fly")
    return nxt


def _logged_photos(log: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude, longitude (degrees) and altitude above mean sea level (m) of each photo a PX4 ULog recorded."""
    from pyulog import ULog

    try:
        data = {d.name: d.data for d in ULog(str(log), list(LOG_TOPICS)).data_list}
    except Exception as e:      # pyulog raises what its parser meets (struct, index, value errors) on a bad file
        raise InputError("command line", "--from-log", str(log), f"not a PX4 ULog that reads ({type(e).__name__}: "
                         f"{e})") from None
    if "camera_capture" in data:
        c = data["camera_capture"]
        ok = c["result"] != 0                   # 1 a photo confirmed, -1 a trigger without feedback; 0 failed
        return c["lat"][ok], c["lon"][ok], c["alt"][ok].astype(float)
    if "camera_trigger" in data and "vehicle_global_position" in data:
        t, g = data["camera_trigger"]["timestamp"].astype(float), data["vehicle_global_position"]
        gt = g["timestamp"].astype(float)
        return (np.interp(t, gt, g["lat"]), np.interp(t, gt, g["lon"]),
                np.interp(t, gt, g["alt"].astype(float)))
    raise InputError("command line", "--from-log", str(log), "holds no photo (no camera_capture, nor camera_trigger "
                     "with vehicle_global_position): was the camera trigger on (TRIG_MODE)? Give --from-photo N")
