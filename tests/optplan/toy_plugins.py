"""Toy plug-ins, one of each kind a user adds: each is this module's object plus one registry line
(``tests/optplan/test_plugins.py`` registers them and runs them through the command line)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from apf._validate import vector
from apf.obstacles.base import ParseContext
from apf.obstacles.box import Box
from optplan.planners import Effort, Planner, PlannerStatus, finish
from optplan.setpoints.formats import Export, Format


# -- a planner: the straight line, judged like every planner's path --------------------------------------------------
@dataclass(frozen=True)
class LineSettings:
    """The straight line from start to goal (nothing to set but its number of points)."""

    points: int = 2


def plan_line(scene, safe_zone, settings: LineSettings, *, planner: str, build_time_s: float):
    path = np.linspace(scene.start, scene.goal, settings.points)
    return finish(scene, path, PlannerStatus.OK, planner=planner, method="line",
                  effort=Effort(1, 0, build_time_s, 0.0))


PLANNER = Planner(LineSettings, plan_line)


# -- an output format: the positions as a GeoJSON-like line string in ENU metres ---------------------------------------
def write_track(export: Export, path: Path) -> Path:
    sp = export.setpoints
    path.write_text(json.dumps({"type": "LineString", "coordinates": sp.position.tolist(), "rate_hz": sp.rate_hz}))
    return path


FORMAT = Format(write_track, (".track",), "positions as a line string")


# -- an obstacle type: a cube given by its centre and edge -------------------------------------------------------------
@dataclass(frozen=True)
class Cube(Box):
    """``{type: cube, center: [x, y, z], edge: metres}``: an axis-aligned box with equal sides."""

    kind: ClassVar[str] = "cube"
    keys: ClassVar[frozenset[str]] = frozenset({"type", "center", "edge"})

    @classmethod
    def from_dict(cls, raw: Any, ctx: ParseContext) -> Cube:
        center = vector(raw["center"], ctx.dimension, ctx.source, f"{ctx.key}.center")
        half = float(raw["edge"]) / 2
        return cls(center - half, center + half, ctx.beta, ctx.gamma)
