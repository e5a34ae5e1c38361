"""The output formats of ``optplan export`` (and the files ``plan`` and ``survey`` write), one protocol and one
registry (:data:`FORMATS`).

A format is a :class:`Format`: a writer ``write(export, path) -> Path`` taking one :class:`Export` (the checked
setpoints and what a mission needs besides: the scene, the home position, how it ends, camera actions), the file
suffixes it is recognised by and whether it is a *mission* (flown by the autopilot as straight legs between
waypoints from a home position: ``export`` then checks the legs and the end against the scene first) or a *view* (a
picture of the flight, never flown: ``export`` gives it the survey's photos and target of a survey folder).

Adding a format is one module with ``FORMAT = Format(...)`` and one line in :data:`FORMATS` (``"name":
"module:FORMAT"``, or ``FORMATS.register`` from outside the package); ``optplan export --format`` reads its names
from there. A writer writes the whole file or nothing (:func:`optplan.setpoints.writers.atomic_write`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from apf.plugins import Registry
from optplan.errors import InputError

if TYPE_CHECKING:
    import numpy as np

    import apf
    from optplan.setpoints.mission import Actions, Home, MissionOptions
    from optplan.setpoints.sampling import Setpoints

__all__ = ["FORMATS", "Export", "Format", "SurveyView", "format_for"]



@dataclass(frozen=True)
class SurveyView:
    """A survey's photos and its target's outline, of one flight: what a view draws besides the track
    (:mod:`optplan.photogrammetry.view` gives them)."""

    photos: np.ndarray
    """``(k, 6)``: ``t,x,y,z,yaw,pitch`` of each photo (:data:`~optplan.photogrammetry.photos.PHOTO_COLUMNS`): the
    time on the setpoints' clock (s), the camera's ENU position (m), its heading (rad, ENU, counter-clockwise from
    east, the gimbal's yaw included) and the gimbal's pitch (degrees, 0 level, negative down)."""
    first_photo: int = 1
    """The number of the first photo (``photo_0001.jpg`` is 1), numbered on across the flights of a split survey."""
    outline: np.ndarray | None = None
    """``(m, 3)`` the target's outline, ENU, m, closed (the last corner the first); ``None``: not known."""


@dataclass(frozen=True)
class Export:
    """What one file is written from.

    Attributes
    ----------
    setpoints : Setpoints
        Checked against the vehicle's limits and the scene before (:func:`optplan.setpoints.check_flyable`).
    scene : apf.Scene or None
        A mission's straight legs and its end are checked against it; ``None``: not checked.
    home : Home or None
        The geodetic position of the ENU origin (a mission needs it).
    options : MissionOptions or None
        How a mission ends, its decimation and acceptance radius (``None``: the defaults).
    actions : mapping or None
        Camera and gimbal commands by sample index (a format that cannot carry them refuses them).
    survey : SurveyView or None
        A survey's photos and target's outline, which a view draws (:mod:`optplan.photogrammetry.view`; the other
        formats leave them out: they are not flown).
    """

    setpoints: Setpoints
    scene: apf.Scene | None = None
    home: Home | None = None
    options: MissionOptions | None = None
    actions: Actions | None = None
    survey: SurveyView | None = None


@dataclass(frozen=True)
class Format:
    """An output format (the protocol of :data:`FORMATS`)."""

    write: Callable[[Export, Path], Path]
    """Write the file (completely or not at all) and return its path."""
    suffixes: tuple[str, ...]
    """File suffixes (lower case, with the dot) that name this format when ``--format`` is not given."""
    description: str
    """A few words for listings."""
    mission: bool = False
    """Flown by the autopilot's mission logic as straight legs between waypoints from a home position."""
    view: bool = False
    """A picture of the flight, never flown, placed on the Earth from a home position (it draws ``Export.survey``)."""


def _home(export: Export, what: str) -> Home:
    if export.home is None:
        raise InputError(what, "home", None, "a mission needs the geodetic position of the ENU origin")
    return export.home


def _no_actions(export: Export, what: str) -> None:
    if export.actions:
        raise InputError(what, "actions", len(export.actions), "this format cannot carry camera or gimbal commands: "
                         "write a QGroundControl plan")


def _csv(export: Export, path: Path) -> Path:
    from optplan.setpoints.writers import write_setpoints_csv

    _no_actions(export, "csv")
    return Path(write_setpoints_csv(export.setpoints, path))


def _json(export: Export, path: Path) -> Path:
    from optplan.setpoints.writers import write_setpoints_json

    _no_actions(export, "json")
    return Path(write_setpoints_json(export.setpoints, path))


def _tlog(export: Export, path: Path) -> Path:
    from optplan.setpoints.tlog import write_tlog  # pymavlink

    _no_actions(export, "tlog")
    return Path(write_tlog(export.setpoints, path))


def _plan(export: Export, path: Path) -> Path:
    from optplan.setpoints.mission import write_qgc_plan

    return Path(write_qgc_plan(export.setpoints, path, _home(export, "plan"), scene=export.scene,
                               actions=export.actions, options=export.options))


def _wpl(export: Export, path: Path) -> Path:
    from optplan.setpoints.mission import write_wpl

    _no_actions(export, "wpl")
    return Path(write_wpl(export.setpoints, path, _home(export, "wpl"), scene=export.scene, options=export.options))


FORMATS: Registry[Format] = Registry("output format", {
    "csv": Format(_csv, (".csv",), "setpoints, one row per sample (the columns of setpoints.csv)"),
    "json": Format(_json, (".json",), "setpoints as JSON"),
    "tlog": Format(_tlog, (".tlog",), "MAVLink SET_POSITION_TARGET_LOCAL_NED messages, as a telemetry log"),
    "plan": Format(_plan, (".plan",), "QGroundControl mission", mission=True),
    "wpl": Format(_wpl, (".waypoints", ".txt"), "ArduPilot QGC WPL 110 mission", mission=True),
    "kml": "optplan.setpoints.kml:FORMAT",
    "kmz": "optplan.setpoints.kml:KMZ",
})
"""The output formats by name."""


def format_for(path: Path, name: str | None = None) -> str:
    """The format ``name`` names (any case), else the one whose suffix ``path`` has.

    Raises
    ------
    InputError
        For an unknown name, or a suffix no format has.
    """
    if name is not None:
        return FORMATS.resolve(name, lambda problem: InputError("command line", "--format", name, problem))
    suffix = path.suffix.lower()
    found = next((n for n, f in FORMATS.items() if suffix in f.suffixes), None)
    if found is None:
        raise InputError("command line", "--format", None, f"cannot tell the format from {path.name!r}; give "
                         f"--format {'|'.join(FORMATS)}")
    return found
