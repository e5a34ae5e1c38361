"""Names that become paths: one safe component, whatever the name."""

from __future__ import annotations

from pathlib import Path

import pytest

from optplan._names import MAX_COMPONENT, safe_component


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
