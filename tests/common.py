"""Shared test scenes and paths (import as ``from tests.common import ...``)."""

from __future__ import annotations

from pathlib import Path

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
