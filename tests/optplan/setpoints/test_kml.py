"""KML/KMZ for Google Earth (``optplan export DIR --format kml|kmz``, ``mission.kmz`` of every survey folder), read
back with ElementTree and zipfile and checked against the folder's own files: the track's vertices are its
setpoints, the photos are photos.csv's (position, time, heading, tilt), home is mission.plan's planned home, the
target's outline is closed and on the target; altitudes absolute, above mean sea level with the origin's geoid
height and in the scene's datum (with a warning) without it. Scenes: the sea cliff (UTM 33N DEM at 78 N, geoid
32.19 m), the box wall near Lausanne (geoid 49.83 m), the rolling hills (EPSG:4326 DEM at 32.7 N, no geoid) and a
box scene of our own south of the equator and west of Greenwich."""

from __future__ import annotations

import csv
import json
import logging
import shutil
import zipfile
from datetime import datetime
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
import shapely

import apf
from optplan.cli import main
from optplan.setpoints import read_setpoints_csv
from optplan.setpoints.kml import EPOCH, KmlSettings, write_kml
from optplan.setpoints.mission import Home
from tests.common import SCENES, plan_folder

K = "{http://www.opengis.net/kml/2.2}"
CLIFF = SCENES / "sea-cliff-survey.yaml"
WALL = SCENES / "wall-survey.yaml"
HILLS = SCENES / "hills-3arcsec.yaml"
BOXES = """name: cape-boxes
dimension: 3
origin: {lat: -34.3568, lon: -18.4740, alt: 35.0}
bounds: {min: [0, 0, 0], max: [30, 20, 12]}
start: [2, 2, 3]
goal: [27, 17, 4]
clearance: 1.0
obstacles:
  - {type: box, min: [10, 4, 0], max: [14, 16, 8]}
"""
"""A box scene of our own (south of the equator, west of Greenwich), its origin without a geoid height."""


# -- reading a KML back ------------------------------------------------------------------------------------------------

def read_kml(path: Path) -> ElementTree.Element:
    if path.suffix == ".kmz":
        with zipfile.ZipFile(path) as z:
            assert z.namelist() == ["doc.kml"]
            return ElementTree.fromstring(z.read("doc.kml"))
    return ElementTree.fromstring(path.read_bytes())


def folders(root: ElementTree.Element) -> dict[str, ElementTree.Element]:
    doc = root.find(f"{K}Document")
    return {f.findtext(f"{K}name"): f for f in doc.findall(f"{K}Folder")}


def extended(root: ElementTree.Element) -> dict[str, str]:
    doc = root.find(f"{K}Document")
    return {d.get("name"): d.findtext(f"{K}value") for d in doc.find(f"{K}ExtendedData").findall(f"{K}Data")}


def coords(element: ElementTree.Element) -> np.ndarray:
    """``(n, 3)`` lon, lat, alt of the ``coordinates`` under ``element``."""
    text = element.find(f".//{K}coordinates").text
    return np.array([[float(v) for v in c.split(",")] for c in text.split()])


def placemarks(folder: ElementTree.Element) -> dict[str, ElementTree.Element]:
    return {p.findtext(f"{K}name"): p for p in folder.iter(f"{K}Placemark")}


def photos_csv(folder: Path) -> dict[str, np.ndarray]:
    with open(folder / "photos.csv") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def seconds(when: str) -> float:
    return (datetime.fromisoformat(when.replace("Z", "+00:00")) - EPOCH).total_seconds()


def check_track(line: ElementTree.Element, sp, home: Home, offset_m: float, tolerance_m: float = 0.05) -> None:
    """The track's vertices are setpoints, in order, first to last (lat/lon to 1e-7 degrees, altitude to 1 cm in
    the datum), and every setpoint lies within the tolerance of the line."""
    assert line.findtext(f".//{K}altitudeMode") == "absolute"
    c = coords(line)
    enu = home.enu(c[:, 1], c[:, 0], c[:, 2] + offset_m)
    # each vertex is a setpoint after the one before (the first the first setpoint, the last the last)
    index = [0]
    for v in enu[1:-1]:
        later = np.flatnonzero(np.linalg.norm(sp.position[index[-1] + 1:] - v, axis=1) < 0.003)
        assert len(later), v
        index.append(index[-1] + 1 + int(later[0]))
    index = np.array([*index, len(sp) - 1])
    assert np.linalg.norm(enu - sp.position[index], axis=1).max() < 0.01 and np.all(np.diff(index) > 0)
    lat, lon, h = home.geodetic(sp.position[index])
    np.testing.assert_allclose(c[:, 0], lon, atol=1e-7)
    np.testing.assert_allclose(c[:, 1], lat, atol=1e-7)
    np.testing.assert_allclose(c[:, 2], h - offset_m, atol=0.01)
    assert len(c) < len(sp) / 10                                    # decimated
    seg = np.clip(np.searchsorted(index, np.arange(len(sp)), side="right") - 1, 0, len(index) - 2)
    a, b = sp.position[index[seg]], sp.position[index[seg + 1]]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", sp.position - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0, 1)
    assert np.linalg.norm(a + u[:, None] * ab - sp.position, axis=1).max() <= tolerance_m + 1e-3


def check_places(places: ElementTree.Element, sp, home: Home, offset_m: float, planned_home) -> None:
    marks = placemarks(places)
    assert set(marks) == {"Home", "Take-off", "Goal"}
    for name, i in (("Take-off", 0), ("Goal", len(sp) - 1)):
        c = coords(marks[name])[0]
        lat, lon, h = home.geodetic(sp.position[i])
        np.testing.assert_allclose(c[:2], [lon[0], lat[0]], atol=1e-7)
        assert abs(c[2] - (h[0] - offset_m)) < 0.01
        assert seconds(marks[name].findtext(f".//{K}when")) == pytest.approx(sp.t[i], abs=1e-3)
    c = coords(marks["Home"])[0]
    np.testing.assert_allclose(c[:2], [planned_home[1], planned_home[0]], atol=1e-7)
    assert abs(c[2] - planned_home[2]) < 0.01
    assert all(p.findtext(f".//{K}altitudeMode") == "absolute" for p in marks.values())


def check_photos(root: ElementTree.Element, photos_folder: ElementTree.Element, ph: dict[str, np.ndarray],
                 first: int = 1) -> None:
    """Every photo of photos.csv, in order: its name, position (lat/lon 1e-7, alt_msl_m 1 cm), time, heading on its
    icon and camera, tilt."""
    styles = {s.get("id"): s for s in root.iter(f"{K}Style")}
    marks = list(photos_folder.iter(f"{K}Placemark"))
    assert len(marks) == len(ph["t"])
    for i, p in enumerate(marks):
        assert p.findtext(f"{K}name") == f"photo_{first + i:04d}.jpg"
        c = coords(p)[0]
        np.testing.assert_allclose(c[:2], [ph["lon"][i], ph["lat"][i]], atol=1e-7)
        assert abs(c[2] - ph["alt_msl_m"][i]) < 0.01
        assert p.findtext(f".//{K}Point/{K}altitudeMode") == "absolute"
        assert seconds(p.findtext(f"{K}TimeStamp/{K}when")) == pytest.approx(ph["t"][i], abs=1e-3)
        icon = styles[p.findtext(f"{K}styleUrl").lstrip("#")].find(f"{K}IconStyle")
        camera = p.find(f"{K}Camera")
        for heading in (float(icon.findtext(f"{K}heading")), float(camera.findtext(f"{K}heading"))):
            assert abs((heading - ph["yaw_deg"][i] + 180) % 360 - 180) < 1e-3
        assert float(camera.findtext(f"{K}tilt")) == pytest.approx(ph["pitch_deg"][i], abs=1e-3)
        assert camera.findtext(f"{K}altitudeMode") == "absolute"
        np.testing.assert_allclose([float(camera.findtext(f"{K}{k}")) for k in ("longitude", "latitude", "altitude")],
                                   c, atol=1e-9)


def outline_enu(root: ElementTree.Element, home: Home, offset_m: float) -> np.ndarray:
    target = folders(root)["Target"]
    polygon = target.find(f".//{K}Polygon")
    assert polygon.findtext(f"{K}altitudeMode") == "absolute"
    c = coords(polygon.find(f"{K}outerBoundaryIs"))
    assert len(c) >= 4 and np.array_equal(c[0], c[-1])             # closed
    return home.enu(c[:, 1], c[:, 0], c[:, 2] + offset_m)


# -- fixtures: one survey or plan each, for the module -----------------------------------------------------------------

@pytest.fixture(scope="module")
def cliff(tmp_path_factory):
    """The sea cliff surveyed as a user runs it."""
    out = tmp_path_factory.mktemp("cliff") / "out"
    assert main(["survey", str(CLIFF), "--out", str(out), "--no-plot"]) == 0
    return out


@pytest.fixture(scope="module")
def wall(tmp_path_factory):
    out = tmp_path_factory.mktemp("wall") / "out"
    assert main(["survey", str(WALL), "--out", str(out), "--no-plot"]) == 0
    return out


@pytest.fixture(scope="module")
def hills(tmp_path_factory):
    out = tmp_path_factory.mktemp("hills") / "out"
    assert main(["plan", str(HILLS), "--out", str(out), "--no-plot"]) == 0
    return out


@pytest.fixture(scope="module")
def boxes(tmp_path_factory):
    return plan_folder(tmp_path_factory.mktemp("boxes"), "cape-boxes", BOXES)


# -- a survey folder ---------------------------------------------------------------------------------------------------

def test_every_survey_folder_has_its_mission_kmz(cliff):
    """The sea cliff: mission.kmz in the folder and its outputs; the track, places, photos and target checked
    against setpoints.csv, mission.plan and photos.csv, altitudes above mean sea level (geoid 32.19 m)."""
    summary = json.loads((cliff / "summary.json").read_text())
    assert "mission.kmz" in summary["outputs"]
    scene = apf.load_scene(CLIFF)
    home, n = Home.of_scene(scene), 32.19
    root = read_kml(cliff / "mission.kmz")
    assert extended(root) == {"generator": "optplan", "altitude_datum": "msl"}
    description = root.find(f"{K}Document").findtext(f"{K}description")
    assert "above mean sea level" in description and "32.19 m" in description and "WARNING" not in description
    assert "not a flight" in description
    kinds = folders(root)
    assert set(kinds) == {"Track", "Places", "Photos", "Target"}
    assert all(m.text == "absolute" for m in root.iter(f"{K}altitudeMode"))
    sp = read_setpoints_csv(cliff / "setpoints.csv")
    (line,) = kinds["Track"].iter(f"{K}Placemark")
    check_track(line, sp, home, n)
    planned = json.loads((cliff / "mission.plan").read_text())["mission"]["plannedHomePosition"]
    check_places(kinds["Places"], sp, home, n, planned)
    ph = photos_csv(cliff)
    check_photos(root, kinds["Photos"], ph)
    # the outline: on the target, inside its plan-view region and its height band, enclosing most photos' view
    ring = outline_enu(root, home, n)
    spec = scene.survey["target"]
    region = shapely.Polygon(spec["region"]).buffer(0.5)
    assert all(region.contains(shapely.Point(p[:2])) for p in ring)
    assert spec["z"][0] - 0.5 <= ring[:, 2].min() and ring[:, 2].max() <= spec["z"][1] + 0.5
    assert np.ptp(ring[:, 2]) > 20 and len(ring) >= 8               # the 8..38 m face, not a sliver


def test_export_kml_of_a_survey_folder_is_its_mission_kmz(cliff, tmp_path, capsys):
    """`optplan export DIR --format kml` (and a .kmz by its suffix) draws the folder's own setpoints and photos:
    the same document as mission.kmz."""
    kml = tmp_path / "cliff.kml"
    assert main(["export", str(cliff), "--format", "kml", "--out", str(kml)]) == 0
    printed = capsys.readouterr().out
    count = len(photos_csv(cliff)["t"])
    assert f"wrote {kml} (kml:" in printed and f"its {count} photos (photos.csv) on them" in printed
    kmz = tmp_path / "cliff.kmz"
    assert main(["export", str(cliff), "--out", str(kmz)]) == 0
    assert zipfile.is_zipfile(kmz) and not zipfile.is_zipfile(kml)
    own = read_kml(cliff / "mission.kmz")
    for path in (kml, kmz):
        root = read_kml(path)
        assert extended(root)["altitude_datum"] == "msl"
        for kind in ("Track", "Places", "Photos", "Target"):
            mine, theirs = list(folders(root)[kind].iter(f"{K}coordinates")), list(folders(own)[kind].iter(
                f"{K}coordinates"))
            assert [c.text for c in mine] == [c.text for c in theirs], kind


def test_a_box_wall_survey_near_lausanne(wall):
    """A polygon target: the outline is the scene's polygon, closed, above mean sea level (geoid 49.83 m)."""
    scene = apf.load_scene(WALL)
    home, n = Home.of_scene(scene), 49.83
    root = read_kml(wall / "mission.kmz")
    ring = outline_enu(root, home, n)
    polygon = np.array(scene.survey["target"]["polygon"], dtype=float)
    np.testing.assert_allclose(ring, np.vstack([polygon, polygon[:1]]), atol=0.01)
    sp = read_setpoints_csv(wall / "setpoints.csv")
    kinds = folders(root)
    check_track(next(kinds["Track"].iter(f"{K}Placemark")), sp, home, n)
    check_photos(root, kinds["Photos"], photos_csv(wall))
    planned = json.loads((wall / "mission.plan").read_text())["mission"]["plannedHomePosition"]
    check_places(kinds["Places"], sp, home, n, planned)
    assert abs(planned[2] - 400.0) < 0.01          # the quarry floor, 400 m above mean sea level


@pytest.fixture(scope="module")
def split(tmp_path_factory):
    """The sea cliff on a 12-minute battery: two flights."""
    out = tmp_path_factory.mktemp("split") / "out"
    assert main(["survey", str(CLIFF), "--out", str(out), "--no-plot", "--max-flight-min", "12"]) == 0
    return out


def test_a_split_survey_has_a_kmz_per_flight_and_one_of_them_all(split):
    summary = json.loads((split / "summary.json").read_text())
    flights = summary["survey"]["flights"]
    assert len(flights) >= 2 and "mission.kmz" in summary["outputs"]
    home, n = Home.of_scene(apf.load_scene(CLIFF)), 32.19
    top = read_kml(split / "mission.kmz")
    kinds = folders(top)
    tracks = list(kinds["Track"].iter(f"{K}Placemark"))
    assert [t.findtext(f"{K}name") for t in tracks] == [f"Flight {k}: track" for k in range(1, len(flights) + 1)]
    photo_folders = kinds["Photos"].findall(f"{K}Folder")
    assert len(photo_folders) == len(flights)
    for k, row in enumerate(flights):
        folder = split / row["folder"]
        sp = read_setpoints_csv(folder / "setpoints.csv")
        check_track(tracks[k], sp, home, n)
        ph = photos_csv(folder)
        check_photos(top, photo_folders[k], ph, row["first_photo"])
        own = read_kml(folder / "mission.kmz")
        check_photos(own, folders(own)["Photos"], ph, row["first_photo"])
        assert "mission.kmz" in json.loads((folder / "summary.json").read_text())["outputs"]
    assert len(list(kinds["Target"].iter(f"{K}Polygon"))) == 1


# -- a plan folder -----------------------------------------------------------------------------------------------------

def test_a_plan_folder_without_a_geoid_in_rolling_hills(hills, tmp_path, caplog, capsys):
    """No survey: the track, home, take-off and goal; no geoid height: absolute altitudes in the scene's datum (its
    ellipsoidal heights), a warning in the document and the log."""
    out = tmp_path / "hills.kml"
    with caplog.at_level(logging.WARNING, logger="optplan.setpoints.kml"):
        assert main(["export", str(hills), "--format", "kml", "--out", str(out)]) == 0
    assert "no geoid height" in caplog.text
    root = read_kml(out)
    assert extended(root) == {"generator": "optplan", "altitude_datum": "scene"}
    description = root.find(f"{K}Document").findtext(f"{K}description")
    assert "WARNING" in description and "origin.geoid_height_m" in description
    kinds = folders(root)
    assert set(kinds) == {"Track", "Places"}
    scene = apf.load_scene(HILLS)
    home = Home.of_scene(scene)
    sp = read_setpoints_csv(hills / "setpoints.csv")
    check_track(next(kinds["Track"].iter(f"{K}Placemark")), sp, home, 0.0)
    # home: on the DEM under the start (the terrain's height there)
    start = sp.position[0]
    ground = max(float(o.height(start[None, :2])[0]) for o in scene.obstacles if type(o).ground)
    lat, lon, h = home.geodetic(np.array([[start[0], start[1], ground]]))
    check_places(kinds["Places"], sp, home, 0.0, (lat[0], lon[0], h[0]))


def test_export_kmz_of_a_box_plan_south_and_west(boxes, tmp_path):
    out = tmp_path / "boxes.kmz"
    assert main(["export", str(boxes), "--format", "kmz", "--out", str(out)]) == 0
    root = read_kml(out)
    scene = apf.load_scene(boxes.parent / "cape-boxes.yaml")
    home = Home.of_scene(scene)
    sp = read_setpoints_csv(boxes / "setpoints.csv")
    kinds = folders(root)
    check_track(next(kinds["Track"].iter(f"{K}Placemark")), sp, home, 0.0)
    c = coords(next(kinds["Track"].iter(f"{K}Placemark")))
    assert (c[:, 0] < -18).all() and (c[:, 1] < -34).all()         # west and south
    lat, lon, h = home.geodetic(np.array([[sp.position[0, 0], sp.position[0, 1], 0.0]]))   # the floor under the start
    check_places(kinds["Places"], sp, home, 0.0, (lat[0], lon[0], h[0]))


def test_a_long_flight_is_decimated_to_the_cap(boxes, tmp_path):
    from optplan.setpoints.formats import Export

    sp = read_setpoints_csv(boxes / "setpoints.csv")
    scene = apf.load_scene(boxes.parent / "cape-boxes.yaml")
    out = write_kml([Export(sp, scene, Home.of_scene(scene))], tmp_path / "x.kml",
                    settings=KmlSettings(tolerance_m=1e-6, max_points=20))
    (line,) = folders(read_kml(out))["Track"].iter(f"{K}Placemark")
    assert 2 <= len(coords(line)) <= 20


# -- bad input ---------------------------------------------------------------------------------------------------------

@pytest.fixture
def cliff_copy(cliff, tmp_path):
    copy = tmp_path / "cliff"
    shutil.copytree(cliff, copy)
    return copy


def _edit_photos(folder: Path, column: str, change) -> str:
    path = folder / "photos.csv"
    with open(path) as fh:
        rows = list(csv.reader(fh))
    k = rows[0].index(column)
    rows[3][k] = change(rows[3][k])
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return rows[3][k]


@pytest.mark.parametrize(("column", "change", "key"), [
    ("yaw", lambda v: "abc", "row 3, yaw"),
    ("t", lambda v: "1e9", "row 3, t"),
    ("x", lambda v: str(float(v) + 5.0), "row 3, x,y,z"),
    ("yaw_deg", lambda v: str(float(v) + 5.0), "row 3, yaw_deg"),
    ("lat", lambda v: str(float(v) + 1e-4), "row 3, lat,lon,alt_ellipsoid_m"),
    ("alt_msl_m", lambda v: str(float(v) + 32.19), "row 3, alt_msl_m"),
])
def test_a_bad_photos_csv_exits_2_naming_the_file_key_and_value(cliff_copy, tmp_path, capsys, column, change, key):
    value = _edit_photos(cliff_copy, column, change)
    out = tmp_path / "x.kml"
    assert main(["export", str(cliff_copy), "--format", "kml", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    shown = f"'{value}'" if value == "abc" else repr(float(value))
    if key.endswith(("x,y,z", "alt_ellipsoid_m")):
        shown = "[" + shown                                         # the row's position, its first value changed
    assert f"{cliff_copy / 'photos.csv'}: {key} = {shown}" in err, err
    assert not out.exists()


def test_a_survey_folder_without_photos_csv(cliff_copy, tmp_path, capsys):
    (cliff_copy / "photos.csv").unlink()
    assert main(["export", str(cliff_copy), "--out", str(tmp_path / "x.kmz")]) == 2
    assert "photos.csv = None: missing in a survey folder" in capsys.readouterr().err


def test_a_file_of_the_users_at_out_is_not_replaced(boxes, tmp_path, capsys):
    for name, mine in (("notes.kml", b"my own notes"), ("site.kmz", b"PK\x03\x04 not ours"),
                       ("other.kml", b'<kml xmlns="http://www.opengis.net/kml/2.2"><Document/></kml>')):
        out = tmp_path / name
        out.write_bytes(mine)
        assert main(["export", str(boxes), "--out", str(out)]) == 2
        assert "exists and is not a KML or KMZ that optplan wrote: it is not replaced" in capsys.readouterr().err
        assert out.read_bytes() == mine
    ours = tmp_path / "ours.kmz"
    assert main(["export", str(boxes), "--out", str(ours)]) == 0
    assert main(["export", str(boxes), "--out", str(ours)]) == 0            # optplan's own: replaced
    assert "wrote" in capsys.readouterr().out


def test_a_kml_needs_a_geodetic_origin(tmp_path, capsys):
    folder = plan_folder(tmp_path, "no-origin", BOXES.replace("origin: {lat: -34.3568, lon: -18.4740, alt: 35.0}\n",
                                                               ""))
    capsys.readouterr()
    out = tmp_path / "x.kml"
    assert main(["export", str(folder), "--out", str(out)]) == 2
    assert "--home = None: --format kml needs the home position" in capsys.readouterr().err
    assert not out.exists()
    assert main(["export", str(folder), "--out", str(out), "--home", "47.3977,8.5456,488,47.4"]) == 0
    assert extended(read_kml(out))["altitude_datum"] == "msl"
