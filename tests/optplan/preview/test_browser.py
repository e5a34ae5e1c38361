"""preview.html opened in headless Chromium as a geologist opens it: it loads offline with no console error and no
network request, its 3-D view and map are drawn, and the time slider moves the vehicle and its readout (the time
it takes to open is measured by ``comparisons/bench_preview.py``: a benchmark, not a timed test)."""

from __future__ import annotations

import pytest

from optplan.cli import main
from tests.browser import changed_share, pixel_stats
from tests.common import SCENES


@pytest.fixture(scope="module")
def plan_folders(tmp_path_factory):
    """A plan over boxes, one over a DEM in another CRS about a geodetic origin, and a failed one."""
    root = tmp_path_factory.mktemp("plans")
    runs = {"paper-3d": (["plan", str(SCENES / "paper-3d.yaml")], 0),
            "hills": (["plan", str(SCENES / "hills-3arcsec.yaml")], 0),
            "trap-failed": (["plan", str(SCENES / "trap-3d.yaml"), "--planner", "sz"], 1)}
    for name, (argv, code) in runs.items():
        assert main([*argv, "--out", str(root / name), "--no-plot"]) == code
    return {name: root / name for name in runs}


def open_page(browser, file):
    """The page at ``file``, loaded; every console message, page error and request it made."""
    page = browser.new_page(viewport={"width": 1500, "height": 1000})
    seen = {"console": [], "errors": [], "requests": []}
    page.on("console", lambda m: seen["console"].append((m.type, m.text)))
    page.on("pageerror", lambda e: seen["errors"].append(str(e)))
    page.on("request", lambda r: seen["requests"].append(r.url))
    page.goto(file.resolve().as_uri())
    page.wait_for_function("window.previewReady === true", timeout=60_000)
    return page, seen


def assert_drawn(page, selector):
    """The element's screenshot is a picture, not a blank: 4 % of its pixels off the backgrounds at least (the 3-D
    view without WebGL is 1 %: its title and legend), and for the 3-D view, 4 % of them drawn by WebGL (they change
    when its canvases are hidden)."""
    shot = page.locator(selector).screenshot()
    drawn, colours = pixel_stats(shot)
    assert drawn > 0.04 and colours > 200, (selector, drawn, colours)
    if selector == "#view3d":
        hide = "v => document.querySelectorAll('#view3d canvas').forEach(c => c.style.visibility = v)"
        page.evaluate(f"({hide})('hidden')")
        blank = page.locator(selector).screenshot()
        page.evaluate(f"({hide})('visible')")
        assert changed_share(shot, blank) > 0.04, "the 3-D view's WebGL canvas is blank"


def assert_clean(seen, file):
    assert not seen["errors"], seen["errors"]
    assert not [m for m in seen["console"] if m[0] == "error"], seen["console"]
    assert seen["requests"] == [file.resolve().as_uri()], seen["requests"]     # the page itself, nothing else


def move_slider(page, fraction):
    """Move the slider to ``fraction`` of its range as a user does (an input event); the index it shows."""
    top = int(page.get_attribute("#slider", "max"))
    k = round(fraction * top)
    page.eval_on_selector("#slider", f"e => {{ e.value = {k}; e.dispatchEvent(new Event('input')); }}")
    return k


def vehicle(page, view):
    return page.evaluate(f"(() => {{ const d = document.getElementById('{view}').data; const t = d[d.length - 1];"
                         " return [t.name, t.x[0], t.y[0]]; })()")


def check_slider(page):
    """Moving the slider moves the vehicle marker in both views and updates the readout, to the stop's data."""
    before = (vehicle(page, "view3d"), vehicle(page, "map"), page.inner_text("#readout"))
    shot = page.locator("#map").screenshot()
    k = move_slider(page, 0.6)
    data = page.evaluate("D")
    name3, x3, y3 = vehicle(page, "view3d")
    name_m, xm, ym = vehicle(page, "map")
    assert name3 == name_m == "vehicle (slider)"
    assert (x3, y3) == (data["x"][k], data["y"][k])
    assert (xm, ym) == ((data["lon"][k], data["lat"][k]) if data["geodetic"] else (data["x"][k], data["y"][k]))
    text = page.inner_text("#readout")
    assert text != before[2] and f"t {data['t'][k]:.2f} s" in text and f"speed {data['speed'][k]:.2f} m/s" in text
    assert f"{data['dist'][k]:.3f} m" in text
    if data["geodetic"]:
        assert f"lat {data['lat'][k]:.7f}" in text
    assert (x3, y3) != tuple(before[0][1:])
    assert page.locator("#map").screenshot() != shot                 # the marker is drawn where it moved


@pytest.mark.parametrize("name", ["paper-3d", "hills"])
def test_a_plan_opens_offline_drawn_and_the_slider_moves_the_vehicle(browser, plan_folders, name):
    file = plan_folders[name] / "preview.html"
    page, seen = open_page(browser, file)
    assert_clean(seen, file)
    assert_drawn(page, "#view3d")
    assert_drawn(page, "#map")
    check_slider(page)
    page.close()


def test_a_failed_plan_opens_and_says_what_failed(browser, plan_folders):
    file = plan_folders["trap-failed"] / "preview.html"
    page, seen = open_page(browser, file)
    assert_clean(seen, file)
    assert_drawn(page, "#view3d")
    assert page.locator(".status.failed").count() == 1
    assert "stuck in a local minimum" in page.inner_text("#facts")
    assert page.locator("#slider").count() == 0 and "nothing is flyable" in page.inner_text("#readout")
    names = page.evaluate("document.getElementById('view3d').data.map(t => t.name)")
    assert "planner (sz) ends short of the goal" in names
    page.close()


def test_the_sea_cliff_survey_opens_with_its_photos_on_the_map(browser, cliff):
    file = cliff / "preview.html"
    assert file.stat().st_size < 15e6
    page, seen = open_page(browser, file)
    assert_clean(seen, file)
    assert_drawn(page, "#view3d")
    assert_drawn(page, "#map")
    names = page.evaluate("document.getElementById('view3d').data.map(t => t.name)")
    assert "photos (84)" in names and any(n.startswith("target, coloured by views") for n in names)
    assert page.evaluate("document.getElementById('map').layout.xaxis.title.text") == "longitude (°E)"
    check_slider(page)
    page.close()
