"""Benchmark: ``preview.html`` (issue 34): its size, the time ``optplan view`` takes to write it, and the time it
takes to open in headless Chromium, beside a bare page of the same Plotly script (an empty figure) opened in the
same run, the floor any Plotly page pays, and a bare 3-D page (one point in a WebGL scene), the floor of any Plotly
page with a 3-D view.

Opening is timed from the navigation to the page's ``previewReady`` (both views drawn, the slider wired), in a fresh
page each time, median of the repetitions; Chromium draws WebGL on the CPU (SwiftShader) here, as on a laptop
without a GPU driver. Targets: under 15 MB for the shipped sea-cliff survey, open in under 3 s. The screenshots
``docs/preview-plan.png`` and ``docs/preview-survey.png`` are taken in the same run.

Run: ``python -m comparisons.bench_preview [--repeats N]``; writes ``comparisons/results/preview.csv`` and
``preview.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import tempfile
import time
from pathlib import Path

from comparisons._report import write_table

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"
DOCS = ROOT / "docs"
CASES = {
    "paper-3d-blocked (plan)": ["plan", str(SCENES / "paper-3d-blocked.yaml")],
    "hills-3arcsec (plan over a DEM)": ["plan", str(SCENES / "hills-3arcsec.yaml")],
    "trap-3d, sz (failed plan)": ["plan", str(SCENES / "trap-3d.yaml"), "--planner", "sz"],
    "sea-cliff-survey (survey)": ["survey", str(SCENES / "sea-cliff-survey.yaml")],
}
SHOTS = {"paper-3d-blocked (plan)": "preview-plan.png", "sea-cliff-survey (survey)": "preview-survey.png"}
MAX_MB, MAX_OPEN_S = 15.0, 3.0


def _quiet(argv: list[str]) -> int:
    from optplan.cli import main

    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        return main(argv)


def _open_s(browser, file: Path, repeats: int) -> float:
    """Median seconds from navigation to ``previewReady`` (``ready``: a page of ours) in fresh pages."""
    samples = []
    for _ in range(repeats):
        page = browser.new_page(viewport={"width": 1500, "height": 1000})
        t0 = time.perf_counter()
        page.goto(file.as_uri())
        page.wait_for_function("window.previewReady === true", timeout=120_000)
        samples.append(time.perf_counter() - t0)
        page.close()
    return statistics.median(samples)


def _bare_page(folder: Path, gl3d: bool) -> Path:
    """An empty Plotly figure with the same inlined script (``gl3d``: one point in a 3-D scene, which sets up
    WebGL), marked ready once drawn."""
    from plotly.offline import get_plotlyjs

    file = folder / f"bare{'-3d' if gl3d else ''}.html"
    data = "[{type: 'scatter3d', x: [0], y: [0], z: [0], mode: 'markers'}]" if gl3d else "[]"
    file.write_text(f"<!DOCTYPE html><html><head><meta charset='utf-8'><script>{get_plotlyjs()}</script></head><body>"
                    f"<div id='g' style='height:600px'></div><script>Plotly.newPlot('g', {data}, {{}}).then(() => "
                    "{ window.previewReady = true; });</script></body></html>")
    return file


def _screenshot(browser, file: Path, out: Path) -> None:
    page = browser.new_page(viewport={"width": 1500, "height": 1000})
    page.goto(file.as_uri())
    page.wait_for_function("window.previewReady === true", timeout=120_000)
    if page.locator("#slider").count():
        page.eval_on_selector("#slider", "e => { e.value = Math.round(0.4 * e.max); "
                              "e.dispatchEvent(new Event('input')); }")
    page.screenshot(path=str(out), full_page=True)
    page.close()


def main() -> None:
    from playwright.sync_api import sync_playwright

    from tests.browser import CHROMIUM_FLAGS, chromium

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    exe = chromium()
    if exe is None:
        raise SystemExit("Chromium is not installed: apt install chromium")
    rows = []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=list(CHROMIUM_FLAGS))
        bare, bare3 = _bare_page(Path(tmp), False), _bare_page(Path(tmp), True)
        _open_s(browser, bare, 1)                                       # warm Chromium's caches once
        for name, argv in CASES.items():
            out = Path(tmp) / name.split()[0]
            _quiet([*argv, "--out", str(out), "--no-plot", "--no-preview"])
            views = []
            for _ in range(3):
                t0 = time.perf_counter()
                assert _quiet(["view", str(out)]) == 0
                views.append(time.perf_counter() - t0)
            file = out / "preview.html"
            page_s, bare_s = _open_s(browser, file, args.repeats), _open_s(browser, bare, args.repeats)
            bare3_s = _open_s(browser, bare3, args.repeats)
            rows.append({"case": name, "size_MB": round(file.stat().st_size / 1e6, 2),
                         "view_s": round(statistics.median(views), 3), "open_s": round(page_s, 3),
                         "bare_plotly_open_s": round(bare_s, 3), "bare_plotly_3d_open_s": round(bare3_s, 3),
                         "open_ratio": round(page_s / bare_s, 2),
                         "within_targets": file.stat().st_size / 1e6 < MAX_MB and page_s < MAX_OPEN_S})
            print(rows[-1], flush=True)
            if name in SHOTS:
                _screenshot(browser, file, DOCS / SHOTS[name])
        browser.close()
    notes = (f"`optplan view DIR` on each folder (median of 3, in this process, Plotly imported once); the page "
             f"opened in headless Chromium {args.repeats} times (median), each beside the bare Plotly page and the "
             f"bare 3-D one in the same run. Targets: under {MAX_MB:g} MB for the sea-cliff survey, open in under "
             f"{MAX_OPEN_S:g} s. Run: `python -m comparisons.bench_preview`.")
    print(write_table("preview", rows, "preview.html: size, writing and opening", notes,
                      packages=("plotly", "playwright", "numpy")))


if __name__ == "__main__":
    main()
