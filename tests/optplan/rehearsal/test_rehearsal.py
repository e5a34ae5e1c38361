"""The rehearsal through the command line, as the README runs it: a survey's photos rendered, reconstructed by
COLMAP, and the model judged against the exact surface (``optplan rehearse DIR``, ``optplan survey --rehearse``).

COLMAP's results vary a little from run to run (threads): counts are compared within a tolerance."""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest
import yaml

import apf
from optplan.cli import main
from optplan.rehearsal import RehearsalSettings, rehearse_photos
from optplan.rehearsal.render import Intrinsics
from optplan.rehearsal.run import open_survey_folder
from tests.common import REPO

pytest.importorskip("pycolmap", reason="the rehearsal extra (pip install -e '.[rehearsal]') is not installed")

WALL = REPO / "scenes" / "wall-survey.yaml"


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """The module's render cache, where ``XDG_CACHE_HOME`` puts it too (``optplan survey --rehearse``)."""
    return tmp_path_factory.mktemp("xdg") / "optplan" / "renders"


@pytest.fixture(autouse=True)
def _renders_in_the_module_cache(cache, monkeypatch):
    """No test renders into the user's own cache."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache.parent.parent))


@pytest.fixture(scope="module")
def wall(tmp_path_factory, cache):
    """The shipped wall survey, rehearsed quickly through the command line."""
    out = tmp_path_factory.mktemp("wall") / "out"
    assert main(["survey", str(WALL), "--out", str(out), "--no-plot"]) == 0
    assert main(["rehearse", str(out), "--quick", "--cache", str(cache)]) == 0
    return out


def _report(folder):
    return json.loads((folder / "rehearsal.json").read_text())


def _render_gsd(folder, width):
    """The rendered photos' GSD at the lanes' standoff, m/px."""
    K = Intrinsics.of(open_survey_folder(folder).site.camera, width)
    return json.loads((folder / "summary.json").read_text())["survey"]["lanes"]["standoff_m"] / K.f


def test_the_wall_reconstructs_close_to_its_true_surface(wall):
    r = _report(wall)
    photos = json.loads((wall / "summary.json").read_text())["survey"]["photos"]
    assert r["status"] == "ok" and r["photos"] == photos
    assert r["registered"] >= 0.9 * photos and r["points"] >= 500
    assert r["reprojection_error_px"] < 1.0
    gsd = _render_gsd(wall, 480)
    # within a rendered pixel or so: parallel views and a self-calibrated lens bend the model (doming)
    assert r["distance_to_surface_m"]["median"] < 1.5 * gsd
    assert r["doming"]["bend_m"] > 0
    assert r["camera_residual_m"]["median"] < gsd
    assert r["completeness"]["1_per_m2"] > 0.8
    assert set(r["completeness"]) == {"1_per_m2", "3_per_m2", "10_per_m2", "30_per_m2"}
    assert "upper bound" in r["note"]
    for name in ("cameras.bin", "images.bin", "points3D.bin"):
        assert (wall / "rehearsal" / "sparse" / name).is_file()
    assert len(list((wall / "rehearsal" / "images").glob("*.png"))) == photos
    assert (wall / "rehearsal.png").stat().st_size > 10_000


def test_the_distances_are_the_exact_ones(wall):
    """points.csv's distances against the judge's (the box; the floor, z = 0, is the ground of a scene without
    terrain) and against the wall's plane (the box face y = 10)."""
    rows = np.loadtxt(wall / "rehearsal" / "points.csv", delimiter=",", skiprows=1, ndmin=2)
    P, d, on = rows[:, :3], rows[:, 3], rows[:, 4] == 1
    scene = apf.load_scene(WALL)
    assert np.abs(d - np.minimum(scene.geometry.distance(P), P[:, 2])).max() < 1e-9
    # in front of the face, or inside the box nearer to it than to any other face: 10 - y
    face = on & (P[:, 1] < 10.5) & (np.abs(P[:, 0]) < 9) & (P[:, 2] > 1) & (P[:, 2] < 9)
    assert face.sum() > 300
    assert np.abs(d[face] - (10.0 - P[face, 1])).max() < 1e-9
    r = _report(wall)
    assert r["distance_to_surface_m"]["points_on_target"] == int(on.sum())
    assert r["distance_to_surface_m"]["median"] == pytest.approx(float(np.median(np.abs(d[on]))), rel=1e-12)


def test_the_folder_lists_the_rehearsal_and_a_new_survey_replaces_it(wall, tmp_path):
    summary = json.loads((wall / "summary.json").read_text())
    assert {"rehearsal.json", "rehearsal.png", "rehearsal"} <= set(summary["outputs"])
    assert summary["survey"]["rehearsal"]["status"] == "ok"
    out = tmp_path / "copy"
    shutil.copytree(wall, out)
    assert main(["survey", str(WALL), "--out", str(out), "--no-plot"]) == 0
    assert not (out / "rehearsal.json").exists() and not (out / "rehearsal").exists()


def test_a_second_rehearsal_takes_the_cached_renders_and_agrees(wall, cache, tmp_path):
    before = sorted(p.name for p in cache.glob("*.png"))
    assert len(before) >= _report(wall)["photos"]
    first = _report(wall)
    assert main(["rehearse", str(wall), "--quick", "--cache", str(cache)]) == 0
    assert sorted(p.name for p in cache.glob("*.png")) == before          # nothing rendered again
    again = _report(wall)
    assert again["registered"] == pytest.approx(first["registered"], abs=1)
    assert again["points"] == pytest.approx(first["points"], rel=0.05)


def test_thinned_photos_make_a_weaker_model(wall):
    """Every third photo of the wall: fewer points, less of the target complete (the rehearsal tells them apart
    where the coverage rule's views would not)."""
    sf = open_survey_folder(wall)
    full = _report(wall)
    thin = rehearse_photos(sf.site, sf.photos[::3], RehearsalSettings.quick(cache=None), wall / "thin")
    assert thin.points < 0.7 * full["points"]
    assert thin.completeness[3.0] < full["completeness"]["3_per_m2"]


def _rough_face(tmp_path, pitches):
    from comparisons.survey_faces import rough_toe, survey_scene

    scene = survey_scene(tmp_path, "rough-9", rough_toe(9), z=(3.0, 20.0))
    data = yaml.safe_load(scene.read_text())
    data["survey"]["pitches_deg"] = pitches
    scene.write_text(yaml.safe_dump(data))
    return scene


def test_another_face_on_a_dem(tmp_path):
    """A rough-toed cliff on a DEM (UTM 33N) of ``comparisons/survey_faces.py`` in two passes: registered, and the
    points on the terrain's exact surface within a rendered pixel."""
    scene = _rough_face(tmp_path, [0, -25])
    out = tmp_path / "out"
    assert main(["survey", str(scene), "--out", str(out), "--no-plot", "--rehearse", "quick"]) == 0
    r = _report(out)
    assert r["registered"] >= 0.9 * r["photos"]
    assert r["distance_to_surface_m"]["median"] < _render_gsd(out, 480)
    assert r["completeness"]["1_per_m2"] > 0.5
    assert json.loads((out / "summary.json").read_text())["survey"]["rehearsal"]["registered"] == r["registered"]


def test_a_single_pass_of_parallel_photos_is_a_degenerate_model(tmp_path):
    """One horizontal pass facing a nearly planar face: the focal length is not fixed by parallel views of a plane,
    and the self-calibrated model is not the scene; the rehearsal says so (the survey itself is not refused: it
    asked for no rehearsal result). On one thread COLMAP gives the same model on every run (on every core its
    threads change the refined focal length in the last digits, and once, under load, a model within 10 % of the
    camera's): the verdict is the same on every run, and so is the model when rehearsed again."""
    scene = _rough_face(tmp_path, [0])
    out = tmp_path / "out"
    assert main(["survey", str(scene), "--out", str(out), "--no-plot", "--no-preview", "--rehearse", "quick",
                 "--rehearse-threads", "1", "--convergence", "0"]) == 0
    r = _report(out)
    assert r["status"].startswith("failed") and "not the scene" in r["reason"]
    assert main(["rehearse", str(out), "--quick", "--threads", "1"]) == 1
    again = _report(out)
    assert again["camera"] == r["camera"] and again["points"] == r["points"] and again["reason"] == r["reason"]


def test_a_required_rehearsal_that_falls_short_fails_the_survey(tmp_path):
    data = yaml.safe_load(WALL.read_text())
    data["survey"]["rehearsal"] = {"min_complete": 0.99, "density": 30}
    scene = tmp_path / "wall.yaml"
    scene.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(["survey", str(scene), "--out", str(out), "--no-plot", "--rehearse", "quick"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is False and summary["status"].startswith("rejected: the rehearsal")
    assert not (out / "setpoints.csv").exists() and not (out / "mission.plan").exists()
    assert (out / "rehearsal.json").is_file()
    assert _report(out)["status"].startswith("short")


def test_without_pycolmap_the_message_says_what_to_install(wall, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pycolmap", None)
    assert main(["rehearse", str(wall), "--quick", "--no-cache"]) == 2
    err = capsys.readouterr().err
    assert "pycolmap" in err and "pip install" in err and "Traceback" not in err


@pytest.mark.parametrize("args, key", [(["--width", "10"], "width_px"), (["--features", "5"], "max_features"),
                                       (["--require", "1.5"], "--require"), (["--seed", "-1"], "seed"),
                                       (["--threads", "0"], "threads")])
def test_bad_options_exit_2_naming_them(wall, args, key, capsys):
    assert main(["rehearse", str(wall), *args]) == 2
    assert key in capsys.readouterr().err


def test_a_folder_that_is_not_a_successful_survey_is_refused(tmp_path, capsys):
    assert main(["rehearse", str(tmp_path)]) == 2
    assert "optplan survey" in capsys.readouterr().err
    out = tmp_path / "plan"
    assert main(["plan", str(REPO / "scenes" / "paper-3d.yaml"), "--out", str(out), "--no-plot"]) == 0
    assert main(["rehearse", str(out)]) == 2
    assert "not a survey" in capsys.readouterr().err


def test_rehearse_threads_without_rehearse_is_refused(tmp_path, capsys):
    assert main(["survey", str(WALL), "--out", str(tmp_path / "o"), "--rehearse-threads", "1"]) == 2
    assert "--rehearse-threads" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_a_bad_rehearsal_requirement_names_its_key(tmp_path, capsys):
    data = yaml.safe_load(WALL.read_text())
    for bad, key in (({"min_complete": 0}, "min_complete"), ({"density": 7}, "density"), ("yes", "rehearsal")):
        data["survey"]["rehearsal"] = bad
        scene = tmp_path / "wall.yaml"
        scene.write_text(yaml.safe_dump(data))
        assert main(["survey", str(scene), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert "survey.rehearsal" in err and key in err


def test_a_survey_in_several_flights_is_rehearsed_whole(tmp_path, cache):
    """The folder of a survey split into flights: the photos of them all, in the scene of its flights."""
    from comparisons.survey_faces import long_wall

    data = long_wall()
    data["survey"].update(max_flight_min=2.5, overlap={"front": 0.9, "side": 0.8})
    scene = tmp_path / "long-wall.yaml"
    scene.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(["survey", str(scene), "--out", str(out), "--no-plot"]) == 0
    flights = json.loads((out / "summary.json").read_text())["survey"]["flights"]
    assert len(flights) >= 2
    assert main(["rehearse", str(out), "--quick", "--cache", str(cache)]) in (0, 1)
    r = _report(out)
    assert r["photos"] == sum(f["photos"] for f in flights)
    assert "rehearsal.json" in json.loads((out / "summary.json").read_text())["outputs"]
