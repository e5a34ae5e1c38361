"""Hand-made collision-free polylines through the shipped scenes (checked by exact geometry in the tests)."""

from __future__ import annotations

import numpy as np

SCENE_PATHS = {
    "paper-2d": [[1, 5], [2.5, 3.6], [5.25, 3.6], [5.25, 6.4], [8, 6.4], [9, 5]],
    "paper-3d": [[1, 2, 1], [2, 2, 1], [2, 5, 1.5], [4, 5.5, 4.2], [7.5, 7, 4.2], [9, 8, 3]],
    "paper-3d-blocked": [[1, 1, 1.5], [1.5, 1.5, 3.8], [4, 4, 3.8], [6.5, 6.5, 3.8], [9, 9, 1.5]],
    "rotorpy-double-pillar": [[-1.125, -4, 1], [-0.4, -1, 1], [-0.4, 1, 1], [-1.125, 4, 1]],
    "rotorpy-grid-forest": [[1.25, 0.25, 1], [1.25, 1.25, 1], [3.25, 1.25, 1.2], [3.25, 3.25, 1.3],
                            [3.25, 6.25, 1.5]],
    "trap-2d": [[6, 5], [0.4, 5], [0.4, 0.9], [9.0, 0.9], [14, 5]],
    "trap-3d": [[6.5, 5, 1.5], [-3.6, 5, 1.5], [-3.6, 1.5, 1.5], [8.6, 1.5, 1.5], [12, 5, 1.5]],
    "pylons": [[1, 15, 2], [5, 17.2, 2], [14, 17.6, 2.3], [26, 17.8, 2.6], [34, 16.5, 2.8], [39, 15, 3]],
    "sea-cliff": [[-30, -90, 7.9], [-30, -90, 60], [35, 80, 60], [35, 80, 54.8]],
    "hills-3arcsec": [[-950, -250, 443], [-950, -250, 900], [830, 230, 900], [830, 230, 460]],
}


def scene_path(name: str, per_segment: int = 5) -> np.ndarray:
    """The hand-made polyline of a shipped scene, densified (like a smoother's output)."""
    p = np.asarray(SCENE_PATHS[name], dtype=float)
    s = np.linspace(0, 1, per_segment, endpoint=False)
    dense = [a + si * (b - a) for a, b in zip(p[:-1], p[1:], strict=True) for si in s]
    return np.vstack(dense + [p[-1]])
