"""Resuming a survey after a battery swap or an interruption: the photos already taken, read from the survey's
folder (``optplan survey SCENE --resume DIR --from-photo N``).

Photos are numbered in the order they are taken across the survey's flights (``photo_0001.jpg``... in ``geo.txt``
and ``reference.csv``; the rows of the survey folder's ``photos.csv``). Resuming from photo ``N`` keeps photos
``first`` to ``N - 1`` of the folder (and those it had kept itself, ``kept.csv``): their stations are not flown
again and they count in the coverage; the survey plans what is left, numbering its photos on from ``N``.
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

__all__ = ["Resume", "read_resume", "KEPT_COLUMNS"]

KEPT_COLUMNS = PHOTO_COLUMNS
"""The columns of ``kept.csv``."""
_SAME = ("gsd_cm", "overlap", "pitches_deg", "camera_profile")
"""What the resumed survey must ask for as the folder's did (else its stations are not the folder's)."""


@dataclass(frozen=True)
class Resume:
    """The photos kept from a survey's folder, and the number of the next one."""

    photos: Photos
    first_photo: int
    """The number the resumed survey's first photo gets (``N``)."""
    folder: str


def read_resume(folder: str | Path, from_photo: int, scene: apf.Scene, spec: SurveySpec) -> Resume:
    """The photos of the survey folder ``folder`` before photo ``from_photo`` (module docstring), checked to be of
    this scene's survey as ``spec`` asks for it.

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
    first = s.get("first_photo", 1)
    rows = read_photo_rows(folder / "photos.csv")
    last = first + len(rows) - 1
    if isinstance(from_photo, bool) or not isinstance(from_photo, int) or not first <= from_photo <= last:
        raise InputError("command line", "--from-photo", from_photo, f"expected the number of the first photo not "
                         f"taken, {first}..{last} (photo_{first:04d}.jpg to photo_{last:04d}.jpg of {folder})")
    kept = rows[:from_photo - first]
    if (folder / "kept.csv").is_file():         # a resumed survey's own kept photos come first
        kept = np.vstack([read_photo_rows(folder / "kept.csv"), kept])
    k = len(kept)
    photos = Photos(kept[:, 0], kept[:, 1:4], kept[:, 4], kept[:, 5], np.zeros(k, dtype=int), np.zeros(k),
                    np.zeros((0, 2)))
    return Resume(photos, from_photo, str(folder))


def _plain(v: Any) -> Any:
    return json.loads(json.dumps(v))
