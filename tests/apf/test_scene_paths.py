"""Issue 28: ``load_scene`` of what is not a path, of a missing file (with the closest name in its folder), of an
empty file and of a document that is no mapping: the package's own errors, saying what is wrong."""

from __future__ import annotations

import os
import string
from pathlib import Path

import numpy as np
import pytest

from apf import ArgumentError, SceneError, load_scene
from apf.scene import load_document
from tests.common import SCENES

BOX = """bounds: {min: [0, 0, 0], max: [10, 10, 4]}
start: [1, 1, 1.5]
goal: [9, 9, 1.5]
clearance: 0.4
"""


# ids without an object address: every xdist worker collects the same tests
@pytest.mark.parametrize("path", [None, 42, 3.5, b"scenes/paper-3d.yaml", bytearray(b".."), ["x"], {"a": 1},
                                  object(), True, np.float64(1.0)],
                         ids=lambda v: "object()" if type(v) is object else repr(v))
def test_what_is_not_a_path_is_an_argument_error(path):
    with pytest.raises(ArgumentError, match="path must be a file path"):
        load_scene(path)
    with pytest.raises(ArgumentError, match="path must be a file path"):
        load_document(path)


def test_bytes_get_a_hint():
    with pytest.raises(ArgumentError, match="scene_from_dict"):
        load_scene(BOX.encode())


def test_a_nul_in_the_path_is_a_scene_error():
    with pytest.raises(SceneError, match="is not a file name"):
        load_scene("scenes/paper\0-3d.yaml")


def test_a_path_like_object_is_a_path():
    class Where(os.PathLike):
        def __fspath__(self):
            return str(SCENES / "paper-3d.yaml")

    assert load_scene(Where()).name == "paper-3d"


def test_a_missing_scene_suggests_the_closest_name_in_its_folder():
    with pytest.raises(SceneError, match=r"no such file; did you mean .*scenes/paper-3d\.yaml\?"):
        load_scene(SCENES / "paper3d.yaml")
    with pytest.raises(SceneError, match=r"no such file; did you mean .*trap-2d\.yaml\?"):
        load_scene(SCENES / "trap_2d.yaml")


@pytest.mark.parametrize("seed", range(3))
def test_typos_of_existing_names_are_matched(tmp_path, seed):
    """A file name with one character changed, dropped or doubled finds its file among random neighbours."""
    rng = np.random.default_rng(seed)
    letters = list(string.ascii_lowercase)
    names = {"".join(rng.choice(letters, size=int(rng.integers(6, 14)))) + ".yaml" for _ in range(30)}
    for name in names:
        (tmp_path / name).write_text(BOX)
    for name in list(names)[:10]:
        stem, i = name[:-5], int(rng.integers(0, len(name) - 5))
        typo = rng.choice([stem[:i] + stem[i + 1:], stem[:i] + "x" + stem[i + 1:], stem[:i] + stem[i] + stem[i:]])
        if typo + ".yaml" in names:
            continue
        with pytest.raises(SceneError, match=r"no such file; did you mean ") as refused:
            load_scene(tmp_path / f"{typo}.yaml")
        suggested = Path(str(refused.value).rsplit("did you mean ", 1)[1].rstrip("?"))
        assert suggested.parent == tmp_path and suggested.name in names


def test_nothing_close_and_no_folder(tmp_path):
    with pytest.raises(SceneError, match=r"no such file$"):
        load_scene(tmp_path / "zzzzzzzz.yaml")
    with pytest.raises(SceneError, match=r"no such file \(and no folder .*nowhere\)"):
        load_scene(tmp_path / "nowhere" / "x.yaml")


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "   \n# a\n# b\n", "---\n", "null\n",
                                  "~\n", "\ufeff"])
def test_an_empty_file_says_so_and_what_it_should_hold(tmp_path, text):
    f = tmp_path / "empty.yaml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(SceneError, match="the file is empty .*expected a mapping with bounds, start, goal and "
                                         "clearance") as refused:
        load_scene(f)
    assert "NoneType" not in str(refused.value)


@pytest.mark.parametrize(("text", "kind"), [("[1, 2, 3]\n", "list"), ("hello\n", "str"), ("42\n", "int"),
                                            ("1.5\n", "float"), ("true\n", "bool"), ("- a\n- b\n", "list")])
def test_a_document_that_is_no_mapping_says_what_it_is(tmp_path, text, kind):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(SceneError, match=rf"is a {kind}: a scene file holds a mapping with bounds"):
        load_scene(f)


@pytest.mark.parametrize("start", [5, 5.0, "1,1,1", None, {"x": 1}, [1, 1], [1, "a", 1]], ids=repr)
def test_endpoint_overrides_of_any_type_are_scene_errors(start):
    if start is None:
        assert load_scene(SCENES / "paper-3d.yaml", start=start).name == "paper-3d"
        return
    with pytest.raises(SceneError, match="start"):
        load_scene(SCENES / "paper-3d.yaml", start=start)


def test_array_endpoints_are_lists():
    scene = load_scene(SCENES / "paper-3d.yaml", start=np.array([1.0, 1.0, 1.0]), goal=(9, 9, 1.0))
    assert scene.start.tolist() == [1.0, 1.0, 1.0] and scene.goal.tolist() == [9.0, 9.0, 1.0]
