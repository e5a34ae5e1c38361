import numpy as np

from apf import SafeZone, load_scene, path_min_clearance


def test_shipped_scene_loads(shipped_scene_path):
    scene = load_scene(shipped_scene_path)
    sz = SafeZone.from_scene(scene)
    assert sz.contains(scene.goal[None])[0] or scene.obstacles
    assert path_min_clearance(np.array([scene.start]), scene.lo, scene.hi) >= scene.clearance
