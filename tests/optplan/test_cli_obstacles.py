"""Obstacles beyond boxes through the command line, as a user runs it: bad input is exit 2 with the file, the key
and the value, never a traceback; ``optplan check`` describes each obstacle."""

import json

import numpy as np
import pytest
import rasterio
import yaml

from comparisons.terrain_scenes import write_dem, write_sea_cliff_scene
from optplan.cli import main


@pytest.fixture(scope="module")
def cliff(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cliff")
    tif, scene = write_sea_cliff_scene(folder)
    return tif, scene, yaml.safe_load(scene.read_text())


def _write(tmp_path, data, name="scene.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _refused(capsys, path, key, *words):
    assert main(["plan", str(path), "--out", str(path.parent / "out")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and str(path) in err and key in err, err
    for w in words:
        assert w in err, err
    assert not (path.parent / "out" / "setpoints.csv").exists()
    return err


def test_a_missing_dem_file(tmp_path, capsys, cliff):
    data = dict(cliff[2], obstacles=[{"type": "terrain", "file": "nowhere.tif"}])
    _refused(capsys, _write(tmp_path, data), "obstacles[0].file", "nowhere.tif")


def test_a_nodata_hole_inside_the_bounds(tmp_path, capsys, cliff):
    tif, _, data = cliff
    with rasterio.open(tif) as src:
        z, transform, crs = src.read(1), src.transform, src.crs.to_string()
    z = z.copy()
    z[120, 100] = -9999.0
    write_dem(tmp_path / "holed.tif", z, transform, crs, nodata=-9999.0)
    data = dict(data, obstacles=[{"type": "terrain", "file": "holed.tif"}])
    _refused(capsys, _write(tmp_path, data), "obstacles[0].file", "holed.tif", "nodata")


def test_bounds_outside_the_dem(tmp_path, capsys, cliff):
    tif, _, data = cliff
    (tmp_path / "dem.tif").write_bytes(tif.read_bytes())
    data = dict(data, bounds={"min": [-95, -115, 0], "max": [950, 115, 75]},
                obstacles=[{"type": "terrain", "file": "dem.tif"}])
    _refused(capsys, _write(tmp_path, data), "bounds", "dem.tif", "inside the DEM")


def test_terrain_without_an_origin(tmp_path, capsys, cliff):
    tif, _, data = cliff
    (tmp_path / "dem.tif").write_bytes(tif.read_bytes())
    data = {k: v for k, v in data.items() if k != "origin"}
    data["obstacles"] = [{"type": "terrain", "file": "dem.tif"}]
    _refused(capsys, _write(tmp_path, data), "origin")


def test_a_negative_radius(tmp_path, capsys):
    data = {"bounds": {"min": [0, 0, 0], "max": [10, 10, 5]}, "start": [1, 1, 1], "goal": [9, 9, 1],
            "clearance": 0.3, "obstacles": [{"type": "cylinder", "center": [5, 5], "radius": -1, "z": [0, 4]}]}
    _refused(capsys, _write(tmp_path, data), "obstacles[0].radius", "-1")


def test_check_describes_each_obstacle(capsys, cliff):
    _, scene, _ = cliff
    assert main(["check", str(scene), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["obstacle_types"] == {"terrain": 1}
    (terrain,) = summary["obstacle_details"]
    assert terrain["crs"] == "EPSG:32633" and terrain["cells"] == [260, 220]
    assert terrain["resolution_m"] == pytest.approx([1, 1], abs=0.01)
    lo, hi = terrain["height_range_m"]
    assert 0 < lo < 5 and 45 < hi < 55
    assert main(["check", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "obstacles[0]: terrain" in out and "EPSG:32633" in out


def test_pylons_plan_keeps_the_clearance_to_every_cylinder(tmp_path, capsys):
    from apf import Cylinder, load_scene

    out = tmp_path / "pylons"
    assert main(["plan", "scenes/pylons.yaml", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    scene = load_scene("scenes/pylons.yaml")
    table = np.loadtxt(out / "setpoints.csv", delimiter=",", skiprows=1)
    cylinders = tuple(o for o in scene.obstacles if isinstance(o, Cylinder))
    pts = table[:, 1:4]
    # independently of the judge: the closed-form distance to each cylinder at every setpoint
    radial = np.array([np.hypot(pts[:, 0] - c.center[0], pts[:, 1] - c.center[1]) - c.radius for c in cylinders])
    assert radial.min() >= scene.clearance - 1e-6 or np.all(pts[:, 2] > 10.0)
    assert summary["success"] and summary["trajectory"]["min_clearance_m"] >= scene.clearance


def test_a_mesh_outcrop_and_a_box_plan_end_to_end(tmp_path, capsys):
    """A closed mesh (an icosphere boulder) beside a box: `optplan plan` keeps the clearance, judged here again
    by trimesh's own closest points, independently of apf's triangle geometry."""
    import trimesh

    boulder = trimesh.creation.icosphere(subdivisions=3, radius=3.0)
    boulder.apply_translation([10.0, 10.0, 3.0])
    boulder.export(tmp_path / "boulder.ply")
    data = {"name": "boulder", "bounds": {"min": [0, 0, 0], "max": [20, 20, 10]}, "start": [1, 10, 3],
            "goal": [19, 10, 3], "clearance": 0.5,
            "obstacles": [{"type": "mesh", "file": "boulder.ply"},
                          {"type": "box", "min": [9, 15, 0], "max": [11, 18, 8]}]}
    scene = _write(tmp_path, data)
    out = tmp_path / "out"
    assert main(["plan", str(scene), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["success"] and summary["trajectory"]["min_clearance_m"] >= 0.5
    table = np.loadtxt(out / "setpoints.csv", delimiter=",", skiprows=1)
    mesh = trimesh.load(tmp_path / "boulder.ply", force="mesh")
    _, dist, _ = trimesh.proximity.closest_point(mesh, table[:, 1:4])
    assert dist.min() >= 0.5 - 1e-6 and not mesh.contains(table[:, 1:4]).any()
    assert (out / "plot.png").stat().st_size > 0
