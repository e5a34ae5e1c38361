"""The comparison report: the committed reports are what ``--report-only`` rebuilds, its figures are large enough
to read, and the scaling figure is drawn only from sizes that can show a trend (a note says why otherwise)."""

from __future__ import annotations

import csv
import shutil

import pytest
from PIL import Image

from comparisons.report import MIN_SIZES, write_report
from tests.common import REPO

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
