"""User methods for the runner tests (suite ``methods:`` entries): a real straight-line planner, a crash, a hang
(and one that tells its process ids first)."""

from __future__ import annotations

import os
import time
from pathlib import Path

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


def hang_and_tell(scene, options):
    """Write ``<worker pid> <cell pid>`` to a file in ``options['dir']``, then hang (for the parent-death test)."""
    path = Path(options["dir"]) / f"{scene.name}.pids"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(f"{os.getppid()} {os.getpid()}")
    os.replace(tmp, path)
    hang(scene, options)
