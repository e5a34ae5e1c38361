"""The output folder of ``optplan survey``: the plan folder's files, ``photos.csv``, ``mission.plan``,
``vehicle.params``, ``mission.kmz``, ``survey.png``.

A survey that did not succeed writes ``summary.json``, the path it had and ``survey.png`` (where the coverage falls
short), never setpoints, a trajectory, photos or a mission: nothing that could be flown by mistake. A successful
survey's setpoints and trajectory are judged again before they are written
(:func:`optplan.outputs.check_written`), and its ``summary.json`` binds the re-check to the scene's files and the
vehicle (``reference``, :func:`optplan.folder.plan_reference`).

``mission.plan`` is the survey's mission (:mod:`optplan.photogrammetry.mission`: its items, replayed as PX4 flies
them before the survey is called ``ok``) and ``vehicle.params`` the PX4 parameters it relies on, as a
QGroundControl parameter file. ``mission.kmz`` is its picture for Google Earth (:mod:`optplan.setpoints.kml`: the
track, home, take-off, the photos and the target's outline), written where the survey has an origin.

A survey split into flights writes each into ``flight-1/``, ``flight-2/``... as the folder of a survey of one
flight (its setpoints judged again there), and beside them the photos of them all, ``gcp.csv``, ``survey.png``,
``mission.kmz`` of every flight and the summary; nothing there is flyable itself. After a resume ``kept.csv`` holds
the photos taken before it.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
from pathlib import Path
from typing import IO, Any

import numpy as np

from optplan._io import atomic_write
from optplan.folder import SURVEY_FILES
from optplan.outputs import check_written, finish_folder, plan_plots, plots_or_note, write_csv, write_folder
from optplan.photogrammetry.camera import TRIGGERS
from optplan.photogrammetry.georef import photo_geo, write_geo_txt, write_reference_csv
from optplan.photogrammetry.result import SurveyResult, flight_folder
from optplan.photogrammetry.resume import KEPT_COLUMNS
from optplan.px4.parameters import write_params_file
from optplan.setpoints import write_setpoints_csv

__all__ = ["write_survey"]


def write_survey(result: SurveyResult, out_dir: str | os.PathLike[str], *, plot: bool = True,
                 preview: bool = True) -> list[Path]:
    """Write the survey's output folder (see the module docstring) and return the files written.

    The mission is the one :func:`optplan.survey` planned and replayed (``result.mission``); without it (no origin
    and no ``home``, or a camera PX4 cannot fire) ``summary.json`` says why. The folder is replaced as
    :func:`optplan.outputs.write_folder` says.
    """
    return write_folder(out_dir, lambda staging: _files(result, staging, plot, preview), SURVEY_FILES)


def _rows(fh: IO[str], rows: list[dict[str, Any]]) -> None:
    w = csv.DictWriter(fh, list(rows[0]))
    w.writeheader()
    w.writerows(rows)


def _files(result: SurveyResult, folder: Path, plot: bool, preview: bool) -> list[str]:
    """The folder's files (module docstring); a survey of several flights gets a plan folder per flight
    (``flight-1/``...: each written as a survey of one flight, its photos numbered on) and, beside them, the photos
    of them all (``photos.csv`` with the flight of each, ``geo.txt``, ``reference.csv``), the markers, the picture
    and the summary."""
    plan = result.plan
    written: list[Path | str] = []
    summary = result.summary()
    if plan is not None:
        written.append(write_csv(folder / "path.csv", ["x", "y", "z"], plan.planner.path))
    if result.success and result.flights:
        for k, flight in enumerate(result.flights):
            sub = folder / flight_folder(k)
            sub.mkdir()
            _files(flight, sub, plot, preview)
            written.append(sub)
        written += _photo_files(result, folder, summary)
        written += plots_or_note(lambda: _kmz(result, folder, summary), summary, "mission.kmz")
        if result.flights[0].mission is None:
            summary["survey"]["mission"] = _no_mission(result)
    elif result.success:
        assert plan is not None         # a successful survey planned its flight (survey() sets it before OK)
        check_written(plan)             # what the folder lets be flown, judged again (a result changed after survey())
        minsnap, setpoints = plan.minsnap, plan.setpoints
        # check_written found the trajectory and the setpoints (it raises without them)
        assert minsnap is not None and minsnap.trajectory is not None and setpoints is not None
        written.append(minsnap.trajectory.save(folder / "trajectory.json"))
        written.append(write_setpoints_csv(setpoints, folder / "setpoints.csv"))
        written += _photo_files(result, folder, summary)
        written += plots_or_note(lambda: _kmz(result, folder, summary), summary, "mission.kmz")
        mission = result.mission
        if mission is not None:
            doc = mission.document
            written.append(atomic_write(folder / "mission.plan", lambda f: json.dump(doc, f, indent=2)))
            written.append(write_params_file(mission.parameters, folder / "vehicle.params"))
        else:
            summary["survey"]["mission"] = _no_mission(result)
    if result.rehearsal is not None:
        from optplan.rehearsal.run import write_rehearsal

        r = result.rehearsal
        written += write_rehearsal(folder, r.result, r.site, r.work)
        shutil.rmtree(r.work, ignore_errors=True)          # its images and model are the folder's now
    if plot:
        if plan is not None:
            written += plots_or_note(lambda: plan_plots(plan, folder), summary, "plot.png")
        if result.target is not None:
            from optplan.photogrammetry.plot import plot_survey

            written += plots_or_note(lambda: [plot_survey(result, folder / "survey.png")], summary, "survey.png")
    if preview:
        written += plots_or_note(lambda: [survey_preview(result, folder, summary)], summary, "preview.html")
    return finish_folder(folder, written, summary)


def survey_preview(result: SurveyResult, folder: Path, summary: dict[str, Any]) -> Path:
    """Write ``preview.html`` of the survey (``summary`` its ``summary.json``) into the folder ``folder``."""
    from optplan.preview import PREVIEW_FILE, preview_of_survey, write_preview

    return write_preview(preview_of_survey(result, summary), folder / PREVIEW_FILE)


def _no_mission(result: SurveyResult) -> str:
    """Why the survey has no ``mission.plan``."""
    if result.spec.camera.trigger == "dji":
        return f"left out: the camera {result.spec.camera.name} is {TRIGGERS['dji']}"
    return "left out: the scene has no origin (give --home LAT,LON,ALT)"


def _kmz(result: SurveyResult, folder: Path, summary: dict[str, Any]) -> list[Path]:
    """``mission.kmz`` of a successful survey (:func:`optplan.setpoints.kml.write_kml`: its flight, or each flight of
    a split survey), or nothing without an origin to place it on (``summary.json`` says so)."""
    from optplan.photogrammetry.view import survey_view
    from optplan.setpoints.formats import Export
    from optplan.setpoints.kml import write_kml

    if result.home is None:
        summary["survey"]["kmz"] = "left out: the scene has no origin (give --home LAT,LON,ALT)"
        return []
    exports = []
    for flight in result.flights or (result,):
        assert flight.plan is not None and flight.plan.setpoints is not None     # a successful survey's flights
        exports.append(Export(flight.plan.setpoints, flight.scene, result.home, survey=survey_view(flight)))
    return [write_kml(exports, folder / "mission.kmz", name=f"optplan survey {result.scene.name}")]


def _photo_files(result: SurveyResult, folder: Path, summary: dict[str, Any]) -> list[Path]:
    """``photos.csv`` (with the flight of each photo when the survey has several), the camera reference files,
    ``gcp.csv`` and, after a resume, ``kept.csv`` (the photos taken before it)."""
    photos, home, first = result.photos, result.home, result.first_photo
    assert photos is not None           # a successful survey has photos
    written = []
    columns = {"t": photos.t, "x": photos.position[:, 0], "y": photos.position[:, 1], "z": photos.position[:, 2],
               "yaw": photos.yaw, "pitch": photos.pitch_deg, "gimbal_yaw_deg": photos.gimbal_yaw_deg}
    if home is not None:
        geo = photo_geo(photos, home)
        columns.update(geo.columns())
        written += [write_geo_txt(geo, folder / "geo.txt", first),
                    write_reference_csv(geo, folder / "reference.csv", first)]
    if result.flights:
        columns["flight"] = np.concatenate([np.full(len(f.photos), k + 1) for k, f in enumerate(result.flights)
                                            if f.photos is not None])
    written.append(write_csv(folder / "photos.csv", list(columns), np.column_stack(list(columns.values()))))
    rows = summary["survey"].get("gcp")         # the markers, as summary.json has them
    if rows:
        written.append(atomic_write(folder / "gcp.csv", lambda f: _rows(f, rows)))
    if result.kept is not None and len(result.kept):
        k = result.kept
        written.append(write_csv(folder / "kept.csv", list(KEPT_COLUMNS), np.column_stack(
            [k.t, k.position, k.yaw, k.pitch_deg])))
    return written
