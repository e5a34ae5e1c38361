"""User methods for the runner tests (suite ``methods:`` entries): a real straight-line planner, a crash, a hang."""

from __future__ import annotations

import os
import time

import numpy as np


def straight(scene, options):
    """The straight segment start -> goal, sampled at ``options['points']`` points (fails when it hits a box)."""
    t0 = time.perf_counter()
    path = np.linspace(scene.start, scene.goal, int(options.get("points", 10)))
    return {"path": path, "solve_time_s": time.perf_counter() - t0, "build_time_s": 0.0}


def crash(scene, options):
    raise RuntimeError(f"deliberate failure on {scene.name}")


def die(scene, options):
    os._exit(3)


def hang(scene, options):
    while True:
        time.sleep(0.05)
