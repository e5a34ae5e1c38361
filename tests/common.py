"""Shared test scenes and paths (import as ``from tests.common import ...``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import apf

REPO = Path(__file__).resolve().parents[1]
SCENES = REPO / "scenes"
SURVEY_SCENES = sorted(SCENES.glob("*-survey.yaml"))
"""The shipped survey scenes (``optplan survey``; they have no goal)."""
SHIPPED_SCENES = sorted(set(SCENES.glob("*.yaml")) - set(SURVEY_SCENES))
"""The shipped point-to-point scenes (``optplan plan``)."""
ROTORPY_WORLDS = sorted((SCENES / "rotorpy").glob("*.json"))

# start and goal for each RotorPy world: free, and not in line of sight where the world allows it
ROTORPY_ENDPOINTS = {
    "pillar": ([-3.0, 0.0, 1.0], [2.0, 0.0, 1.5]),
    "double_pillar": ([-1.125, -4.0, 1.0], [-1.125, 4.0, 1.0]),
    "custom_pillars": ([0.0, -5.0, 1.0], [0.0, 5.0, 1.0]),
    "grid_forest": ([1.25, 0.25, 1.0], [3.25, 6.25, 1.5]),
    "2d_vortex_shedding": ([22.0, 30.0, 3.0], [45.0, 20.0, 3.0]),
}


def rotorpy_scene(path: Path, clearance: float = 0.3):
    from apf import load_scene

    start, goal = ROTORPY_ENDPOINTS[path.stem]
    return load_scene(path, start=start, goal=goal, clearance=clearance)


def plan_folder(root: Path, name: str, scene_text: str) -> Path:
    """``optplan plan`` of the scene ``scene_text`` written to ``root/NAME.yaml``: the folder ``root/plan``."""
    from optplan.cli import main

    (root / f"{name}.yaml").write_text(scene_text)
    assert main(["plan", str(root / f"{name}.yaml"), "--out", str(root / "plan"), "--no-plot"]) == 0
    return root / "plan"


def seeded_boxes(seed: int, dimension: int = 2) -> apf.Scene:
    """Four boxes of random size and place between a start and a goal 10 m apart."""
    rng = np.random.default_rng(seed)
    boxes = []
    for _ in range(4):
        lo = rng.uniform([2.5, 1.0], [8.5, 9.0])
        hi = lo + rng.uniform(0.4, 1.5, 2)
        box = {"type": "box", "min": lo.tolist(), "max": hi.tolist()}
        if dimension == 3:
            box = {"type": "box", "min": [*lo.tolist(), 0.0], "max": [*hi.tolist(), float(rng.uniform(1.0, 4.0))]}
        boxes.append(box)
    ends = ([1.0, 5.0], [11.0, 5.0]) if dimension == 2 else ([1.0, 5.0, 1.5], [11.0, 5.0, 2.5])
    bounds = {"min": [0, 0], "max": [12, 10]} if dimension == 2 else {"min": [0, 0, 0], "max": [12, 10, 5]}
    data = {"name": f"boxes-{seed}", "dimension": dimension, "bounds": bounds, "start": ends[0], "goal": ends[1],
            "clearance": 0.3, "obstacles": boxes}
    return apf.scene_from_dict(data | ({"altitude": 1.5} if dimension == 2 else {}))
