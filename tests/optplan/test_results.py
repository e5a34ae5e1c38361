"""Stage results read through typed names (issue 31, item 4): what callers read of a planner's, smoother's or
minimum snap's result is a property, and no ``extras`` key is read outside the package that writes it."""

from __future__ import annotations

import re

from optplan import plan
from tests.common import REPO, SCENES

_OWN_EXTRAS = ("optplan/planners/", "optplan/smoother/", "optplan/minsnap/", "optplan/photogrammetry/")
"""The packages that write an ``extras`` (the survey's own in photogrammetry)."""


def test_no_extras_key_is_read_outside_the_package_that_writes_it():
    read = re.compile(r"\.extras\s*(\.get\(|\[)")
    found = []
    for path in sorted([*(REPO / "optplan").rglob("*.py"), *(REPO / "comparisons").rglob("*.py")]):
        rel = path.relative_to(REPO).as_posix()
        if not rel.startswith(_OWN_EXTRAS):
            found += [f"{rel}:{k}" for k, line in enumerate(path.read_text().splitlines(), 1) if read.search(line)]
    assert found == []


def test_the_typed_names_of_a_plan():
    result = plan(SCENES / "trap-3d.yaml")        # auto: the safe zone gets stuck, the search takes over
    planner, smoother, snapped = result.planner, result.smoother, result.minsnap
    assert [a["method"] for a in planner.attempts] == ["sz", "search"] and planner.method == "search"
    assert "local minimum" in planner.attempts[0]["status"] and isinstance(planner.detail, str)
    assert planner.points_length_m is None
    assert smoother.return_status == "Solve_Succeeded" and snapped.segments == len(snapped.waypoints) - 1
    assert isinstance(snapped.reasons, tuple) and all(isinstance(r, str) for r in snapped.reasons)
    summary = result.summary()
    assert summary["smoothed"]["return_status"] == smoother.return_status
    assert result.minsnap_attempts[-1].reasons == snapped.reasons and "attempts" in summary["trajectory"]
