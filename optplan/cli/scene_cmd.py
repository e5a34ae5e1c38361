"""``optplan check`` and ``optplan field``: validate a scene, look at its field."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

import numpy as np

from apf import Scene
from optplan.cli.common import add_scene_arguments, count_noun, save_figure, scene_from_args

if TYPE_CHECKING:
    from apf import SafeZone  # CasADi: imported by the commands that use it

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("check", help="validate a scene and print a short summary")
    add_scene_arguments(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_check)

    p = sub.add_parser("field", help="draw a scene's potential field and safe zone")
    add_scene_arguments(p)
    p.add_argument("--plot", required=True, metavar="PNG", help="output image, written exactly there (PNG, or the "
                   "format of its suffix: .pdf, .svg ...)")
    p.add_argument("--slice", action="append", default=[], dest="slices", metavar="AXIS=VALUE",
                   help="3-D scenes: draw the field, safe zone and clearance band on the plane AXIS = VALUE "
                        "(x, y or z in metres; repeat for more; default: z at the start's height)")
    p.set_defaults(func=_field)


MAX_LISTED = 20
"""Most obstacles other than boxes that ``optplan check`` describes one by one."""


def scene_summary(scene: Scene, safe_zone: SafeZone) -> dict[str, Any]:
    """A short machine-readable description of a validated scene."""
    dist = scene.geometry.distance(np.array([scene.start, scene.goal]))
    kinds: dict[str, int] = {}
    for o in scene.obstacles:
        kinds[o.kind] = kinds.get(o.kind, 0) + 1
    shown = [dict(o.describe(), index=i) for i, o in enumerate(scene.obstacles) if o.kind != "box"][:MAX_LISTED]
    return {
        "scene": scene.name, "source": scene.source, "dimension": scene.dimension,
        "obstacles": len(scene.obstacles), "obstacle_types": kinds, "obstacle_details": shown,
        "clearance_m": scene.clearance, "ground_clearance_m": scene.ground_clearance,
        "bounds": {"min": scene.bounds_min.tolist(), "max": scene.bounds_max.tolist()},
        "start": scene.start.tolist(), "goal": scene.goal.tolist(),
        "straight_line_m": float(np.linalg.norm(scene.goal - scene.start)),
        "start_clearance_m": float(dist[0]), "goal_clearance_m": float(dist[1]),
        "u_safe": safe_zone.u_safe,
        "face_excess_m": float(safe_zone.face_excess().max()) if scene.obstacles else 0.0,
    }


def _check(args: argparse.Namespace) -> int:
    from apf import SafeZone

    scene = scene_from_args(args)
    summary = scene_summary(scene, SafeZone.from_scene(scene))
    if scene.survey is not None:
        summary["survey"] = survey_summary(scene)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{scene.source}: ok: scene '{scene.name}', {scene.dimension}-D, "
              f"{count_noun(summary['obstacles'], 'obstacle')}, "
              f"clearance {scene.clearance} m, start→goal {summary['straight_line_m']:.2f} m, "
              f"u_safe {summary['u_safe']:.4f} (safe zone begins up to {summary['face_excess_m']:.2f} m beyond "
              f"the clearance at faces)")
        if len(summary["obstacle_types"]) > 1 or "box" not in summary["obstacle_types"]:
            print("  obstacles: " + ", ".join(count_noun(n, k) for k, n in summary["obstacle_types"].items()))
        for o in summary["obstacle_details"]:
            details = ", ".join(f"{k} {_short(v)}" for k, v in o.items() if k not in ("type", "index"))
            print(f"  obstacles[{o['index']}]: {o['type']}: {details}")
        if "survey" in summary:
            v = summary["survey"]
            print(f"  survey: {v['area_m2']:.0f} m^2 of face at {v['slope_deg']:.0f} degrees, {v['gsd_cm']:g} cm/px "
                  f"with {v['camera']} from {v['standoff_m']:.1f} m, pitches {v['pitches_deg']}; fly it with "
                  "optplan survey")
    return 0


def survey_summary(scene: Scene) -> dict[str, Any]:
    """The survey section of a scene, checked: its target sampled, the standoff its GSD needs (an
    :class:`~optplan.errors.InputError` for a bad section, as ``optplan survey`` gives)."""
    from optplan.photogrammetry import survey_spec
    from optplan.photogrammetry.lanes import standoff_m
    from optplan.photogrammetry.target import build_target

    spec = survey_spec(scene.survey, scene.source)
    target = build_target(spec.target, scene, scene.source, coverage=spec.coverage)
    return {**spec.summary(), "area_m2": target.area_m2, "slope_deg": target.slope_deg,
            "standoff_m": standoff_m(spec)}


def _short(value: object) -> str:
    """A value of an obstacle's summary as a few characters (numbers rounded)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return str(value)


def _field_slice(text: str, scene: Scene) -> tuple[str, float]:
    """``"z=1.5"`` -> ``("z", 1.5)``, inside the scene's bounds; an :class:`InputError` naming ``--slice`` otherwise."""
    import math

    from apf.plot import AXIS_NAMES
    from optplan.errors import InputError

    axis, sep, value = text.partition("=")
    axis = axis.strip().lower()
    try:
        v = float(value)
    except ValueError:
        v = math.nan
    if not sep or axis not in AXIS_NAMES or not math.isfinite(v):
        raise InputError("command line", "--slice", text, "expected AXIS=VALUE with AXIS x, y or z, e.g. z=1.5")
    k = AXIS_NAMES.index(axis)
    lo, hi = float(scene.bounds_min[k]), float(scene.bounds_max[k])
    if not lo <= v <= hi:
        raise InputError("command line", "--slice", text, f"outside the scene's bounds along {axis}: [{lo:g}, {hi:g}]")
    return axis, v


def _field(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from apf import SafeZone
    from apf.plot import plot_scene, plot_slice
    from optplan.errors import InputError

    scene = scene_from_args(args)
    if scene.dimension == 2:
        if args.slices:
            raise InputError("command line", "--slice", args.slices[0], "a 2-D scene is drawn whole: --slice is for "
                             "3-D scenes")
        fig = plot_scene(scene).figure
    else:
        slices = [_field_slice(s, scene) for s in args.slices] or [("z", float(scene.start[2]))]
        fig = plt.figure(figsize=(7.5 * len(slices) + 6.5, 6.5))
        grid = fig.add_gridspec(1, len(slices) + 1, width_ratios=[7.5] * len(slices) + [6.5])
        safe_zone = SafeZone.from_scene(scene)
        for k, (axis, value) in enumerate(slices):
            plot_slice(scene, axis, value, ax=fig.add_subplot(grid[0, k]), safe_zone=safe_zone)
        ax = plot_scene(scene, ax=fig.add_subplot(grid[0, -1], projection="3d"), planes=slices)
        ax.set_title(f"{scene.name}: where the slices cut", fontsize=10)
        fig.tight_layout()
    out = save_figure(fig, args.plot, "--plot", dpi=120, bbox_inches="tight")
    print(f"wrote {out}")
    return 0
