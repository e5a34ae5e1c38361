"""``optplan check`` and ``optplan field``: validate a scene, look at its field."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from apf import SafeZone, Scene, point_box_distance
from optplan.cli.common import add_scene_arguments, count_noun, scene_from_args

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check", help="validate a scene and print a short summary")
    add_scene_arguments(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_check)

    p = sub.add_parser("field", help="draw a scene's potential field and safe zone")
    add_scene_arguments(p)
    p.add_argument("--plot", required=True, metavar="PNG", help="output image")
    p.set_defaults(func=_field)


def scene_summary(scene: Scene, safe_zone: SafeZone) -> dict:
    """A short machine-readable description of a validated scene."""
    ends = np.array([scene.start, scene.goal])
    dist = point_box_distance(ends, scene.lo, scene.hi).min(axis=1) if scene.obstacles else [np.inf, np.inf]
    return {
        "scene": scene.name, "source": scene.source, "dimension": scene.dimension,
        "obstacles": len(scene.obstacles), "clearance_m": scene.clearance,
        "bounds": {"min": scene.bounds_min.tolist(), "max": scene.bounds_max.tolist()},
        "start": scene.start.tolist(), "goal": scene.goal.tolist(),
        "straight_line_m": float(np.linalg.norm(scene.goal - scene.start)),
        "start_clearance_m": float(dist[0]), "goal_clearance_m": float(dist[1]),
        "u_safe": safe_zone.u_safe,
        "face_excess_m": float(safe_zone.face_excess().max()) if scene.obstacles else 0.0,
    }


def _check(args: argparse.Namespace) -> int:
    scene = scene_from_args(args)
    summary = scene_summary(scene, SafeZone.from_scene(scene))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{scene.source}: ok: scene '{scene.name}', {scene.dimension}-D, "
              f"{count_noun(summary['obstacles'], 'obstacle')}, "
              f"clearance {scene.clearance} m, start→goal {summary['straight_line_m']:.2f} m, "
              f"u_safe {summary['u_safe']:.4f} (safe zone begins up to {summary['face_excess_m']:.2f} m beyond "
              f"the clearance at faces)")
    return 0


def _field(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from apf import plot_scene

    scene = scene_from_args(args)
    ax = plot_scene(scene)
    out = Path(args.plot)
    out.parent.mkdir(parents=True, exist_ok=True)
    ax.figure.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(ax.figure)
    print(f"wrote {out}")
    return 0
