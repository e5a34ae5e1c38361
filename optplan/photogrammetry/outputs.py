"""The output folder of ``optplan survey``: the plan folder's files, ``photos.csv``, ``mission.plan``, ``survey.png``.

A survey that did not succeed writes ``summary.json``, the path it had and ``survey.png`` (where the coverage falls
short), never setpoints, a trajectory, photos or a mission: nothing that could be flown by mistake. A successful
survey's setpoints and trajectory are judged again before they are written
(:func:`optplan.outputs.check_written`), and its ``summary.json`` binds the re-check to the scene's files and the
vehicle (``reference``, :func:`optplan.folder.plan_reference`).

``mission.plan`` (QGroundControl, PX4): take-off, the lane speed as the mission's ground speed
(``MAV_CMD_DO_CHANGE_SPEED`` = 178: the blur limit holds for the whole mission), the trajectory's waypoints
(:func:`optplan.setpoints.write_qgc_plan`, legs checked against the clearance) and, per lane, at the start of its
straight run a gimbal pitch (``MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW`` = 1000: pitch, yaw 0 relative to the vehicle),
at its first station distance triggering (``MAV_CMD_DO_SET_CAM_TRIGG_DIST`` = 206: the photo spacing, one photo at
once) and at the end of the run the trigger stopped (distance 0); then return to launch.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from optplan.folder import SURVEY_FILES
from optplan.outputs import check_written, finish_folder, plan_plots, plots_or_note, write_csv, write_folder
from optplan.photogrammetry.result import SurveyResult
from optplan.setpoints import write_setpoints_csv
from optplan.setpoints.mission import Home, write_qgc_plan

__all__ = ["write_survey", "mission_actions", "MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW",
           "MAV_CMD_DO_SET_CAM_TRIGG_DIST"]

MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_CAM_TRIGG_DIST = 206
MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW = 1000


def write_survey(result: SurveyResult, out_dir: str | os.PathLike[str], *, plot: bool = True,
                 home: Home | Sequence[float] | None = None) -> list[Path]:
    """Write the survey's output folder (see the module docstring) and return the files written.

    ``home``: the geodetic position of the ENU origin for ``mission.plan``; default the scene's ``origin``. Without
    either the mission is left out (said in ``summary.json``). The folder is replaced as
    :func:`optplan.outputs.write_folder` says.
    """
    return write_folder(out_dir, lambda staging: _files(result, staging, plot, home), SURVEY_FILES)


def _files(result: SurveyResult, folder: Path, plot: bool, home: Home | Sequence[float] | None) -> list[str]:
    plan, scene = result.plan, result.scene
    written: list[Path | str] = []
    summary = result.summary()
    if plan is not None:
        written.append(write_csv(folder / "path.csv", ["x", "y", "z"], plan.planner.path))
    if result.success:
        assert plan is not None         # a successful survey planned its flight (survey() sets it before OK)
        check_written(plan)             # what the folder lets be flown, judged again (a result changed after survey())
        photos, minsnap, setpoints = result.photos, plan.minsnap, plan.setpoints
        # check_written found the trajectory and the setpoints (it raises without them); a successful survey has photos
        assert minsnap is not None and minsnap.trajectory is not None and setpoints is not None and photos is not None
        written.append(minsnap.trajectory.save(folder / "trajectory.json"))
        written.append(write_setpoints_csv(setpoints, folder / "setpoints.csv"))
        written.append(write_csv(folder / "photos.csv", ["t", "x", "y", "z", "yaw", "pitch"],
                                  np.column_stack([photos.t, photos.position, photos.yaw, photos.pitch_deg])))
        if home is None and scene.origin is not None:
            home = (scene.origin.lat, scene.origin.lon, scene.origin.alt)
        if home is None:
            summary["survey"]["mission"] = "left out: the scene has no origin (give --home LAT,LON,ALT)"
        else:
            written.append(write_qgc_plan(setpoints, folder / "mission.plan", home, plan.vehicle,
                                          scene=scene, actions=mission_actions(result)))
    if plot:
        if plan is not None:
            written += plots_or_note(lambda: plan_plots(plan, folder), summary, "plot.png")
        if result.target is not None:
            from optplan.photogrammetry.plot import plot_survey

            written += plots_or_note(lambda: [plot_survey(result, folder / "survey.png")], summary, "survey.png")
    return finish_folder(folder, written, summary)


def mission_actions(result: SurveyResult) -> dict[int, list[tuple[int, list[float | None]]]]:
    """``{setpoint index: [(command, params), ...]}`` of the camera and gimbal items (see the module docstring)."""
    plan, photos, lanes = result.plan, result.photos, result.lanes
    # the items of a successful survey's mission (write_survey asks only then): its plan, setpoints, photos and lanes
    assert plan is not None and plan.setpoints is not None and photos is not None and lanes is not None
    sp = plan.setpoints
    n = len(sp.t)

    def at(t: float) -> int:
        return int(np.clip(round(t * sp.rate_hz), 0, n - 1))

    actions: dict[int, list[tuple[int, list[float | None]]]] = {
        0: [(MAV_CMD_DO_CHANGE_SPEED, [1, lanes.speed_mps, -1, 0, 0, 0, 0])]}
    for k, lane in enumerate(lanes.lanes):
        t = photos.t[photos.lane == k]
        (begin, end) = photos.lane_t[k]
        actions.setdefault(at(begin), []).append(
            (MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [lane.pitch_deg, 0.0, None, None, 0, 0, 0]))
        actions.setdefault(at(t[0]), []).append((MAV_CMD_DO_SET_CAM_TRIGG_DIST,
                                                 [lanes.photo_spacing_m, 0, 1, 0, 0, 0, 0]))
        actions.setdefault(max(at(end), at(t[-1]) + 1), []).append((MAV_CMD_DO_SET_CAM_TRIGG_DIST,
                                                                    [0, 0, 0, 0, 0, 0, 0]))
    return actions
