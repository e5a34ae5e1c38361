"""A headless Chromium shared by the module's tests (skipped, saying why, where it cannot be started)."""

from __future__ import annotations

import pytest

from optplan.cli import main
from tests.browser import CHROMIUM_FLAGS, chromium
from tests.common import SCENES


@pytest.fixture(scope="package")
def cliff(tmp_path_factory):
    """The shipped sea-cliff survey's folder, written by ``optplan survey`` as the README runs it."""
    out = tmp_path_factory.mktemp("cliff") / "out"
    assert main(["survey", str(SCENES / "sea-cliff-survey.yaml"), "--out", str(out), "--no-plot"]) == 0
    return out


@pytest.fixture(scope="module")
def browser():
    playwright = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed: pip install -e "
                                     "'.[dev]'")
    exe = chromium()
    if exe is None:
        pytest.skip("Chromium is not installed (apt install chromium; .ci/run installs it)")
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=list(CHROMIUM_FLAGS))
        yield b
        b.close()
