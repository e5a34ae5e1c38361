"""Arguments and helpers shared by several sub-commands."""

from __future__ import annotations

import argparse

from apf import Scene, load_scene
from optplan.errors import InputError

__all__ = ["add_scene_arguments", "scene_from_args", "parse_vector"]


def parse_vector(text: str, option: str) -> list[float]:
    """``"1,2,3"`` -> ``[1.0, 2.0, 3.0]``; an :class:`InputError` naming the option otherwise."""
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as e:
        raise InputError("command line", option, text, "expected comma-separated numbers, e.g. 1,2,1.5") from e


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene file (YAML/JSON) or RotorPy world (JSON)")
    p.add_argument("--start", metavar="X,Y[,Z]", help="start position (required for RotorPy worlds); "
                   "write --start=-1,2,1 when it begins with a minus sign")
    p.add_argument("--goal", metavar="X,Y[,Z]", help="goal position (required for RotorPy worlds)")
    p.add_argument("--clearance", type=float, help="override the clearance, metres (RotorPy worlds: 0.3)")


def scene_from_args(args: argparse.Namespace) -> Scene:
    start = parse_vector(args.start, "--start") if args.start else None
    goal = parse_vector(args.goal, "--goal") if args.goal else None
    return load_scene(args.scene, start=start, goal=goal, clearance=args.clearance)
