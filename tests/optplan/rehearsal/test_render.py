"""The renders a rehearsal reconstructs: the scene's surface as the camera sees it, the textures, the orthophoto."""

from __future__ import annotations

import math

import numpy as np
import pytest

import apf
from optplan.cli import main
from optplan.errors import InputError
from optplan.photogrammetry.camera import load_camera
from optplan.rehearsal import RockTexture, load_orthophoto
from optplan.rehearsal.render import Intrinsics, OrthoTexture, SceneSurface, render, scene_triangles
from tests.common import REPO

pytest.importorskip("embreex", reason="the rehearsal extra (pip install -e '.[rehearsal]') is not installed")

WALL = REPO / "scenes" / "wall-survey.yaml"


def _wall():
    return apf.load_scene(WALL)


def test_a_photo_of_the_wall_sees_the_wall_where_the_pinhole_puts_it():
    """The wall's face (y = 10, x in -10..10, z in 0..10) from 10 m in front, level, facing north: its top edge
    falls on the pixel row a pinhole of the camera's focal length gives, the sky above it black."""
    scene = _wall()
    surface = SceneSurface(scene)
    K = Intrinsics.of(load_camera("sony-a6000-16mm"), 600)
    img = render(surface, RockTexture(0, 0.02), K, np.array([0.0, 0.0, 7.0]), math.pi / 2, 0.0)
    assert img.shape == (K.height, K.width)
    top_edge = K.centre[1] - 3.0 / 10.0 * K.f           # the wall's top, 3 m above the camera at 10 m
    rows = np.flatnonzero(img[:, K.width // 2] == 0)     # the sky: nothing hit
    assert rows.max() == pytest.approx(top_edge, abs=1.5)
    assert (img[int(top_edge) + 3:, :] > 0).all()        # wall then floor: everything below is surface


def test_the_rock_texture_is_one_rock_seen_from_anywhere_and_seeded():
    P = np.random.default_rng(1).uniform(-20, 20, (5000, 3))
    a, b = RockTexture(3, 0.05)(P), RockTexture(3, 0.05)(P)
    assert np.array_equal(a, b) and 0.0 < a.min() and a.max() < 1.0
    assert np.abs(a - RockTexture(4, 0.05)(P)).mean() > 0.05
    near = RockTexture(3, 0.05)(P + 1e-6)              # a solid texture: continuous in space
    assert np.abs(near - a).max() < 1e-3


def test_every_obstacle_is_triangles():
    scene = apf.scene_from_dict({
        "name": "mixed", "dimension": 3, "bounds": {"min": [-10, -10, 0], "max": [10, 10, 10]},
        "start": [-8, -8, 1], "goal": [8, 8, 1], "clearance": 0.5,
        "obstacles": [{"type": "box", "min": [0, 0, 0], "max": [1, 1, 1]},
                      {"type": "cylinder", "center": [5, 5], "radius": 1.0, "z": [0, 4]}]})
    tri = scene_triangles(scene)
    assert len(tri) == 12 + 4 * 256 - 4 + 2              # box, the prism (sides and fans), the floor
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.linalg.norm(n, axis=1) > 0).all()


def _ortho(tmp_path, scene):
    """A UTM 32N orthophoto over the wall scene: dark west of the origin, bright east of it, 0.1 m pixels."""
    import pyproj
    import rasterio
    from rasterio.transform import from_origin

    o = scene.origin
    to = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32632", always_xy=True)
    e0, n0 = to.transform(o.lon, o.lat)
    res, size = 0.1, 600
    img = np.where(np.arange(size)[None, :] < size // 2, 40, 200).astype(np.uint8).repeat(size, axis=0)
    path = tmp_path / "ortho.tif"
    with rasterio.open(path, "w", driver="GTiff", width=size, height=size, count=3, dtype="uint8",
                       crs="EPSG:32632", transform=from_origin(e0 - 30, n0 + 30, res, res)) as dst:
        for band in (1, 2, 3):
            dst.write(img, band)
    return path


def test_an_orthophoto_is_draped_where_its_crs_puts_it(tmp_path):
    scene = _wall()
    tex = load_orthophoto(_ortho(tmp_path, scene), scene)
    assert isinstance(tex, OrthoTexture)
    west = tex(np.array([[-5.0, 2.0, 0.0], [-20.0, -10.0, 3.0]]))
    east = tex(np.array([[5.0, 2.0, 0.0], [20.0, -10.0, 3.0]]))
    assert (west < 0.45).all() and (east > 0.6).all()
    far = tex(np.array([[0.0, 38.0, 0.0]]))               # beyond the orthophoto (30 m north): grey
    assert abs(float(far[0]) - 0.5) < 0.3


def test_an_orthophoto_that_cannot_be_placed_is_refused(tmp_path, capsys):
    no_origin = apf.scene_from_dict({"name": "x", "dimension": 3, "bounds": {"min": [-5, -5, 0], "max": [5, 5, 5]},
                                     "start": [0, 0, 1], "goal": [1, 1, 1], "clearance": 0.5, "obstacles": []})
    with pytest.raises(InputError, match="no origin"):
        load_orthophoto(_ortho(tmp_path, _wall()), no_origin)
    bad = tmp_path / "not.tif"
    bad.write_text("not a raster")
    with pytest.raises(InputError, match="does not read"):
        load_orthophoto(bad, _wall())
    out = tmp_path / "out"
    assert main(["survey", str(WALL), "--out", str(out), "--no-plot"]) == 0
    assert main(["rehearse", str(out), "--texture", str(bad), "--no-cache"]) == 2
    assert "--texture" in capsys.readouterr().err
