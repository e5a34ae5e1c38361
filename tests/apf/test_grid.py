"""apf/grid.py: the clearance on a grid for obstacles beyond boxes, measured coarse to fine."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from apf import scene_from_dict
from apf.grid import grid_clearance


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.1, 1.0), st.floats(1.0, 3.0))
def test_grid_clearance_is_exact_between_floor_and_cap(seed, floor, cap):
    rng = np.random.default_rng(seed)
    obstacles = [{"type": "cylinder", "center": rng.uniform(1, 9, 2).tolist(), "radius": float(rng.uniform(0.2, 1)),
                  "z": [0.0, float(rng.uniform(1, 4))]} for _ in range(3)]
    obstacles.append({"type": "box", "min": [4, 4, 0], "max": [5, 6, 2]})
    scene = scene_from_dict({"bounds": {"min": [0, 0, 0], "max": [10, 10, 5]}, "start": [0, 0, 4.9],
                             "goal": [10, 10, 4.9], "clearance": 0.0, "obstacles": obstacles})
    axes = [np.linspace(0, 10, 23), np.linspace(0, 10, 19), np.linspace(0, 5, 11)]
    got = grid_clearance(scene.geometry, axes, cap, floor=floor).reshape(-1)
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    exact = scene.geometry.distance(nodes)
    band = (exact >= floor) & (exact < cap)
    assert np.allclose(got[band], exact[band], atol=1e-12)
    assert np.all(got[exact >= cap] >= cap)
    assert np.all(got[exact < floor] < floor)
