"""The camera's heading on each lane drawn in ``survey.png`` (convergent views, :mod:`optplan.photogrammetry.lanes`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from optplan.photogrammetry.result import SurveyResult

__all__ = ["draw_headings"]


def draw_headings(ax: Any, result: SurveyResult) -> None:
    """On the elevation panel (along the face, up): an arrow at the middle of each lane towards where its camera
    turns along the face, labelled with the gimbal's yaw (degrees, positive to the right); nothing when every lane
    faces the face."""
    lanes, tg = result.lanes, result.target
    if lanes is None or tg is None or not any(ln.gimbal_yaw_deg for ln in lanes.lanes):
        return
    paths = [tg.face_coords(ln.path)[:, 0] for ln in lanes.lanes]
    length = 0.06 * (max(p.max() for p in paths) - min(p.min() for p in paths))
    for lane, s in zip(lanes.lanes, paths, strict=True):
        psi = lane.camera_yaw(lanes.yaw_rad)
        along = float(np.array([math.cos(psi), math.sin(psi), 0.0]) @ tg.u)
        mid = len(s) // 2
        x, z = float(s[mid]), float(lane.path[mid, 2])
        ax.annotate("", (x + math.copysign(length, along), z), (x, z), zorder=4,
                    arrowprops={"arrowstyle": "->", "color": "C2" if lane.gimbal_yaw_deg > 0 else "C4", "lw": 1.2})
        ax.annotate(f"{lane.gimbal_yaw_deg:+g}", (x, z), fontsize=6, xytext=(2, 3), textcoords="offset points",
                    color="C2" if lane.gimbal_yaw_deg > 0 else "C4")
    ax.plot([], [], c="C2", label=f"camera heading per lane: gimbal yaw +-{lanes.convergence_deg:g} deg (convergent)")
