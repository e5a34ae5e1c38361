"""preview.html as ``optplan plan``, ``optplan survey`` and ``optplan view`` write it: self-contained, drawn from the
folder's own data, the exact distances, failed plans and refusals shown, bad input refused (the page opened in a
browser: ``test_browser.py``)."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest
import yaml

from apf import load_scene, scene_from_dict
from optplan import plan
from optplan.cli import main
from optplan.outputs import write_outputs
from tests.common import SCENES

MAX_BYTES = 15e6


def page_parts(html: str) -> tuple[dict, dict, dict | None]:
    """The 3-D figure, the plan view and the slider's data embedded in a page."""
    f3 = re.search(r"^<script>const F3 = (.*);$", html, re.M)
    fm = re.search(r"^const FM = (.*);$", html, re.M)
    d = re.search(r"^const D = (.*);$", html, re.M)
    assert f3 and fm and d, "the page's figures and data are not where the page puts them"
    return json.loads(f3.group(1)), json.loads(fm.group(1)), json.loads(d.group(1))


def values(a) -> np.ndarray:
    """A trace's array, as Plotly's JSON carries it (a list, or base64 typed-array data)."""
    if isinstance(a, dict) and "bdata" in a:
        out = np.frombuffer(base64.b64decode(a["bdata"]), dtype=np.dtype(a["dtype"]))
        return out.reshape(a["shape"]) if "shape" in a and isinstance(a["shape"], list) else out
    return np.asarray([np.nan if v is None else v for v in a], dtype=float)


def assert_same_stops(d: dict, e: dict) -> None:
    """Two pages' slider data agree: the same stops, to the rounding the page carries (a folder's CSV holds 9
    decimals, a result in memory all of them: a value at a rounding boundary may land either side)."""
    assert d.keys() == e.keys() and d["geodetic"] == e["geodetic"] and len(d["t"]) == len(e["t"])
    for key, tol in (("t", 0.011), ("x", 0.011), ("y", 0.011), ("z", 0.011), ("speed", 0.011), ("dist", 0.0011),
                     ("lat", 2e-7), ("lon", 2e-7)):
        np.testing.assert_allclose(values(d[key]), values(e[key]), atol=tol, err_msg=key)


def trace(fig: dict, start: str) -> dict:
    found = [t for t in fig["data"] if str(t.get("name", "")).startswith(start)]
    assert found, f"no trace named {start!r}: {[t.get('name') for t in fig['data']]}"
    return found[0]


def assert_self_contained(html: str) -> None:
    """No script, style or image loaded from elsewhere: everything the page needs is in it."""
    assert not re.search(r"<script[^>]+src=", html) and "<link" not in html and "<iframe" not in html
    assert not re.search(r"<img[^>]+src=[\"']?(https?:)?//", html)
    assert html.count("<script>") == 2              # Plotly's, inlined, and the page's own


def test_the_survey_writes_a_preview_of_its_photos_and_coverage(cliff):
    html = (cliff / "preview.html").read_text()
    assert (cliff / "preview.html").stat().st_size < MAX_BYTES
    assert "preview.html" in json.loads((cliff / "summary.json").read_text())["outputs"]
    assert_self_contained(html)
    f3, fm, d = page_parts(html)
    photos = np.loadtxt(cliff / "photos.csv", delimiter=",", skiprows=1)
    header = (cliff / "photos.csv").read_text().splitlines()[0].split(",")
    shown = trace(f3, "photos (")
    np.testing.assert_allclose(values(shown["x"]), photos[:, 1], atol=1e-9)
    np.testing.assert_allclose(values(shown["z"]), photos[:, 3], atol=1e-9)
    # the plan view's photos at the latitude and longitude the georeferencing wrote
    on_map = trace(fm, "photos")
    np.testing.assert_allclose(values(on_map["y"]), photos[:, header.index("lat")], atol=1e-8)
    np.testing.assert_allclose(values(on_map["x"]), photos[:, header.index("lon")], atol=1e-8)
    views = trace(f3, "target, coloured by views")
    summary = json.loads((cliff / "summary.json").read_text())["survey"]
    assert len(values(views["x"])) == summary["target"]["points"]
    assert views["marker"]["cmin"] == 0 and views["marker"]["cmax"] == 6
    # the slider: the setpoints' own positions, and the exact distance to the rock at each
    sp = np.loadtxt(cliff / "setpoints.csv", delimiter=",", skiprows=1)
    k = np.searchsorted(sp[:, 0], d["t"])
    np.testing.assert_allclose(np.column_stack([d["x"], d["y"], d["z"]]), sp[k, 1:4], atol=0.006)
    scene = load_scene(SCENES / "sea-cliff-survey.yaml")
    exact = scene.geometry.distance(np.column_stack([d["x"], d["y"], d["z"]]))
    np.testing.assert_allclose(d["dist"], exact, atol=0.015)      # the page's positions are rounded to 1 cm
    assert min(d["dist"]) >= scene.clearance - 0.01 and d["geodetic"] is True
    assert 2 <= len(d["t"]) <= 3000


def test_view_writes_the_same_survey_from_its_folder(cliff, tmp_path):
    out = tmp_path / "again.html"
    assert main(["view", str(cliff), "--out", str(out)]) == 0
    f3, _, d = page_parts(out.read_text())
    first, _, d0 = page_parts((cliff / "preview.html").read_text())
    assert trace(f3, "photos (")["name"] == trace(first, "photos (")["name"]
    assert_same_stops(d, d0)
    # coverage computed again from the folder's photos: the same points covered
    np.testing.assert_array_equal(values(trace(f3, "target, coloured by views")["marker"]["color"]),
                                  values(trace(first, "target, coloured by views")["marker"]["color"]))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_every_obstacle_and_path_of_a_random_scene_is_drawn(seed, tmp_path):
    """Seeded scenes of boxes and pylons, some 2-D: every obstacle is in the 3-D view and on the map, every path
    inside the view's box, and the least clearance the judge's."""
    rng = np.random.default_rng(seed)
    dim = 2 if seed == 2 else 3
    boxes = []
    for _ in range(4):
        lo = rng.uniform([2, 2, 0], [12, 12, 0])
        boxes.append({"min": lo[:dim].round(2).tolist(), "max": (lo + rng.uniform([0.5, 0.5, 2], [2, 2, 6]))[:dim]
                      .round(2).tolist()})
    obstacles = [*boxes, *([{"type": "cylinder", "center": [8.0, 3.0], "radius": 0.4, "z": [0, 7]}] if dim == 3
                           else [])]
    raw = {"name": f"random-{seed}", "dimension": dim, "bounds": {"min": [0, 0, 0][:dim], "max": [16, 16, 8][:dim]},
           "start": [0.5, 0.5, 1.0][:dim], "goal": [15.5, 15.5, 2.0][:dim], "clearance": 0.3, "obstacles": obstacles}
    scene = scene_from_dict(raw)
    result = plan(scene)
    out = tmp_path / "out"
    write_outputs(result, out, plot=False)
    f3, fm, d = page_parts((out / "preview.html").read_text())
    mesh = trace(f3, "obstacles (boxes")
    assert len(values(mesh["i"])) == 12 * len(boxes) + (4 * 32 if dim == 3 else 0)
    assert len(trace(fm, "obstacles (height")["x"]) == 6 * len(boxes) + (34 if dim == 3 else 0)
    lo = [f3["layout"]["scene"][f"{a}axis"]["range"][0] for a in "xyz"]
    hi = [f3["layout"]["scene"][f"{a}axis"]["range"][1] for a in "xyz"]
    for t in f3["data"]:
        if t["type"] == "scatter3d" and t.get("mode") == "lines" and t.get("x") is not None:
            P = np.column_stack([values(t[a]) for a in "xyz"])
            P = P[np.isfinite(P).all(axis=1)]
            assert (P >= np.array(lo) - 1e-6).all() and (P <= np.array(hi) + 1e-6).all(), t["name"]
    if result.success:
        least = trace(f3, "least clearance, trajectory")["name"]
        from apf.judge import judge_path

        judged = judge_path(scene, result.setpoints.position[:, :dim]).min_clearance_m
        shown = float(re.search(r": ([0-9.]+) m", least).group(1))
        assert abs(shown - judged) < 0.02          # the page's samples of the same trajectory
        assert min(d["dist"]) >= scene.clearance - 1e-6


def test_a_failed_plan_shows_what_failed_and_where(tmp_path):
    out = tmp_path / "trap"
    assert main(["plan", str(SCENES / "trap-3d.yaml"), "--planner", "sz", "--out", str(out)]) == 1
    html = (out / "preview.html").read_text()
    assert 'class="status failed"' in html and "what failed" in html and "nothing is flyable" in html
    assert 'id="slider"' not in html
    f3, fm, d = page_parts(html)
    assert d is None
    stop = trace(f3, "planner (sz) ends short of the goal")
    path = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose([stop["x"][0], stop["y"][0], stop["z"][0]], path[-1])
    trace(fm, "planner (sz) ends short of the goal")
    assert not any("vehicle" in str(t.get("name")) for t in f3["data"])
    # optplan view reads the failed folder the same way
    assert main(["view", str(out)]) == 0
    again = page_parts((out / "preview.html").read_text())[0]
    assert [t.get("name") for t in again["data"]] == [t.get("name") for t in f3["data"]]
    np.testing.assert_allclose(trace(again, "planner (sz) ends")["x"], stop["x"], atol=1e-9)


def test_a_refused_survey_marks_where_it_was_blocked(tmp_path):
    data = yaml.safe_load((SCENES / "wall-survey.yaml").read_text())
    data["obstacles"].append({"type": "box", "min": [3.0, -38, 0], "max": [3.2, 9, 25]})
    scene = tmp_path / "fence.yaml"
    scene.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert main(["survey", str(scene), "--out", str(out), "--no-plot"]) == 1
    at = json.loads((out / "summary.json").read_text())["survey"]["refused_at"]
    for html in ((out / "preview.html").read_text(), None):
        if html is None:
            assert main(["view", str(out)]) == 0
            html = (out / "preview.html").read_text()
        f3, fm, _ = page_parts(html)
        blocked = trace(f3, "where the survey was refused")
        np.testing.assert_allclose([blocked["x"][0], blocked["y"][0], blocked["z"][0]], at["enu_m"], atol=0.01)
        np.testing.assert_allclose(values(trace(fm, "refused at")["y"]), [at["lat"]], atol=1e-6)
        trace(f3, "target, coloured by views")


def test_the_next_plan_replaces_the_preview_view_wrote(tmp_path):
    out = tmp_path / "p"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), "--no-preview", "--no-plot"]) == 0
    assert not (out / "preview.html").exists()
    assert main(["view", str(out)]) == 0
    assert "preview.html" in json.loads((out / "summary.json").read_text())["outputs"]
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), "--no-plot"]) == 0
    f3, fm, d = page_parts((out / "preview.html").read_text())
    assert d is not None and fm["layout"]["xaxis"]["title"]["text"].startswith("east x (m)")


def test_view_never_replaces_a_file_that_is_not_its_own(tmp_path, capsys):
    folder = tmp_path / "p"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(folder), "--no-plot"]) == 0
    mine = tmp_path / "notes.html"
    mine.write_text("<html>my notes</html>")
    assert main(["view", str(folder), "--out", str(mine)]) == 2
    assert mine.read_text() == "<html>my notes</html>" and "is not an optplan preview" in capsys.readouterr().err
    ours = tmp_path / "ours.html"
    assert main(["view", str(folder), "--out", str(ours)]) == 0
    assert main(["view", str(folder), "--out", str(ours)]) == 0          # its own page is replaced
    assert main(["view", str(folder), "--out", str(tmp_path / "x.png")]) == 2


@pytest.mark.parametrize("break_it, where", [
    (lambda f: (f / "summary.json").unlink(), "no summary.json"),
    (lambda f: (f / "summary.json").write_text("{not json"), "summary.json"),
    (lambda f: (f / "summary.json").write_text('{"success": true, "outputs": ["summary.json"]}'), "status"),
    (lambda f: (f / "path.csv").write_text("x,y,z\n1,2,nan\n"), "path.csv"),
])
def test_a_folder_that_does_not_read_is_refused_saying_where(break_it, where, tmp_path, capsys):
    folder = tmp_path / "p"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(folder), "--no-plot", "--no-preview"]) == 0
    break_it(folder)
    assert main(["view", str(folder)]) == 2
    err = capsys.readouterr().err
    assert where in err and "Traceback" not in err
    assert not (folder / "preview.html").exists()


def test_view_of_what_is_not_a_folder_is_refused(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nowhere")]) == 2
    assert "is not a folder" in capsys.readouterr().err
