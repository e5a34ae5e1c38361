"""Names that become paths: one safe component, whatever the name; names chosen from a table read in any case, in
Python as on the command line (issue 31)."""

from __future__ import annotations

from pathlib import Path

import pytest

from apf.plugins import canonical
from optplan._names import MAX_COMPONENT, safe_component
from optplan.errors import InputError


@pytest.mark.parametrize("name, expected", [
    ("forest-3d-s1", "forest-3d-s1"),
    ("paper_2d.v2", "paper_2d.v2"),
    ("../..", "-.."),
    ("/dir", "-dir"),
    ("a/b\\c", "a-b-c"),
    (".hidden", "hidden"),
    ("my scene: é", "my-scene---"),
    ("a\x00b\nc", "a-b-c"),
    ("", "unnamed"),
    (".", "unnamed"),
    ("..", "unnamed"),
    ("....", "unnamed"),
])
def test_safe_component(name, expected):
    assert safe_component(name) == expected


def test_long_names_are_capped():
    assert safe_component("x" * 1000) == "x" * MAX_COMPONENT
    assert safe_component("." * 150 + "y" * 150) == "y" * MAX_COMPONENT


@pytest.mark.parametrize("name", ["../..", "..", "/etc", "../../x", "a/../../b", "~", "\\..\\..", "." * 101 + "/"])
def test_a_name_never_leaves_its_folder(tmp_path, name):
    part = safe_component(name)
    assert part not in ("", ".", "..") and "/" not in part and "\\" not in part
    assert (tmp_path / part).resolve().parent == tmp_path.resolve()
    assert Path(part).name == part


def test_canonical_reads_a_tables_name_in_any_case():
    assert canonical("SZ", ("sz", "mip")) == "sz" and canonical("active-set", ("ACTIVE-SET",)) == "ACTIVE-SET"
    assert canonical("nope", ("sz",)) == "nope" and canonical(3, ("sz",)) == 3
    assert canonical("a", ("A", "a")) == "a" and canonical("b", ("A", "a")) == "b"    # exact first; never ambiguous


def test_python_names_in_any_case():
    from optplan import MinsnapSettings, PlanSettings, SmootherSettings, SZSettings, YawSettings
    from optplan.photogrammetry.camera import CAMERAS, load_camera
    from optplan.vehicle import BUILTIN_VEHICLES, load_vehicle

    assert isinstance(PlanSettings(planner="SZ").planner, SZSettings)
    assert YawSettings(mode="Look-At", target=(1.0, 2.0, 3.0)).mode == "look-at"
    assert MinsnapSettings(qp_solver="active-set").qp_solver == "ACTIVE-SET"
    assert SmootherSettings(solver="IPOPT").solver == "ipopt"
    assert load_vehicle("Intel-Aero") is BUILTIN_VEHICLES["intel-aero"]
    assert load_camera("DJI-P4P") is CAMERAS["dji-p4p"]
    with pytest.raises(InputError, match="planner"):
        PlanSettings(planner="fastest")


def test_a_plan_with_names_in_capitals(tmp_path, capsys):
    """``optplan plan`` with ``--vehicle Intel-Aero --qp-solver active-set --planner SZ``: the same plan as in lower
    case, the summary recording the names as the tables spell them."""
    import json

    from optplan.cli import main
    from tests.common import SCENES

    cases = {"upper": ["--vehicle", "Intel-Aero", "--qp-solver", "active-set", "--planner", "SZ"],
             "lower": ["--vehicle", "intel-aero", "--qp-solver", "ACTIVE-SET", "--planner", "sz"]}
    for out, names in cases.items():
        assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(tmp_path / out), "--no-plot", *names]) == 0
    upper, lower = (json.loads((tmp_path / k / "summary.json").read_text()) for k in ("upper", "lower"))
    assert upper["vehicle"] == lower["vehicle"] == "intel-aero"
    assert (tmp_path / "upper" / "setpoints.csv").read_bytes() == (tmp_path / "lower" / "setpoints.csv").read_bytes()
