"""The comparison report: the committed reports are what ``--report-only`` rebuilds, its figures are large enough
to read, and the scaling figure is drawn only from sizes that can show a trend (a note says why otherwise)."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest
from PIL import Image

from comparisons.report import MIN_SIZES, write_report
from tests.common import REPO
from tests.figures import assert_nothing_cut, obstacle_outlines

RESULTS = REPO / "comparisons" / "results"
SUITES = sorted(p.parent.name for p in RESULTS.glob("*/results.csv"))


@pytest.mark.parametrize("suite", SUITES)
def test_committed_report_is_its_rebuild(suite, tmp_path):
    rebuilt = write_report(RESULTS / suite / "results.csv", tmp_path, figures=False)
    assert rebuilt.read_text() == (RESULTS / suite / "report.md").read_text()
    for name in (RESULTS / suite / "report.md").read_text().split("](figures/")[1:]:
        assert (RESULTS / suite / "figures" / name.split(")")[0]).is_file()


def test_report_says_how_it_was_made(tmp_path):
    text = write_report(RESULTS / "paper" / "results.csv", tmp_path, figures=False).read_text()
    assert "Generated from `results.csv` alone (by `optplan compare`, or `optplan compare --report-only`" in text


@pytest.mark.parametrize("suite", ["paper", "scaling"])
def test_figures_are_large_enough_to_read(suite, tmp_path):
    shutil.copy(RESULTS / suite / "results.csv", tmp_path / "results.csv")
    write_report(tmp_path / "results.csv")
    pngs = sorted((tmp_path / "figures").glob("*.png"))
    assert {"scenes-1.png", "times.png"} <= {p.name for p in pngs}
    for png in pngs:
        width, height = Image.open(png).size
        assert width >= 1200 and height >= 300, (png.name, width, height)


def test_scaling_figure_only_from_enough_sizes(tmp_path):
    """The paper suite's cells cut down to fewer segment counts than a trend needs: a note, no scaling figure."""
    with open(RESULTS / "paper" / "results.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        fields, rows = reader.fieldnames, list(reader)
    counts = sorted({int(r["segments"]) for r in rows if r["success"] == "true" and r["segments"]})
    keep = counts[:MIN_SIZES - 1]
    rows = [r for r in rows if not r["segments"] or int(r["segments"]) in keep]
    few = tmp_path / "few.csv"
    with open(few, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    paper = write_report(few, tmp_path / "paper", figures=False).read_text()
    assert "![scaling]" not in paper                           # 2 obstacle counts, too few segment counts, one N
    assert (f"minimum-snap segments: not drawn, the successful cells have {len(keep)} distinct values "
            f"({', '.join(map(str, keep))}); a trend needs at least {MIN_SIZES}.") in paper
    scaling = write_report(RESULTS / "scaling" / "results.csv", tmp_path / "scaling", figures=False).read_text()
    assert "![scaling](figures/scaling.png)" in scaling and "not a controlled sweep" in scaling
    assert "smoothed points N: not drawn" not in scaling and "boxes in the scene: not drawn" not in scaling


def test_scene_sheets_show_every_method_and_no_path_through_a_box_it_passes_over(tmp_path, saved_figures):
    """Issue 34: on paper-3d-blocked mip's path goes over the middle box; its part over the box is drawn in fine dots,
    the box heights are labelled, and every method has its own line style, the suite's first (sz) drawn on top."""
    from matplotlib.path import Path as MplPath

    shutil.copy(RESULTS / "paper" / "results.csv", tmp_path / "results.csv")
    write_report(tmp_path / "results.csv")
    fig = next(f for f in saved_figures if any("top view" in a.get_title() for a in f.axes))
    ax = next(a for a in fig.axes if a.get_title().startswith("paper-3d-blocked"))
    boxes = obstacle_outlines(ax)
    plain = [line for line in ax.get_lines() if line.get_gid() == "path"]
    for line in plain:
        xy = np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float)
        xy = xy[np.isfinite(xy).all(axis=1)]
        assert not any(MplPath(b).contains_points(xy).any() for b in boxes), line.get_label()
    assert any(line.get_gid() == "path-passing" for line in ax.get_lines())
    assert any(t.get_text().strip().startswith("z 0") for t in ax.texts)
    styles = {line.get_label(): (line.get_linestyle(), line.get_zorder()) for line in plain}
    assert len({s for s, _ in styles.values()}) > 1
    sz = next(k for k in styles if " sz+" in k)
    assert styles[sz][1] == max(z for _, z in styles.values())           # drawn on top of the others
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("over or under a box" in t for t in texts)
    assert_nothing_cut(fig)
