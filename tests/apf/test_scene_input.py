"""Nothing unsafe gets in: bounded, clean scene files, and scenes that cannot change after they were checked."""

import dataclasses
import json
import os
import time

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apf import Box, SceneError, load_scene, scene_from_dict
from apf.errors import short_repr
from apf.scene import MAX_DEPTH, MAX_OBSTACLES, load_document

SCENE = {
    "name": "t", "dimension": 2, "bounds": {"min": [0, 0], "max": [10, 10]}, "start": [1, 1], "goal": [9, 9],
    "clearance": 0.5, "obstacles": [{"type": "box", "min": [4, 4], "max": [6, 6]}],
}


def write(tmp_path, text: str, name: str = "s.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def refused(path, *words):
    """load_scene(path) raises a one-line SceneError naming the file and holding every word; returns it."""
    with pytest.raises(SceneError) as e:
        load_scene(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg and len(msg) < 600, msg
    for word in words:
        assert word in msg, msg
    return e.value


# ---------------------------------------------------------------- size, file kind, encoding

BILLION_LAUGHS = """a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]
"""


def test_billion_laughs_is_refused_at_once(tmp_path):
    t0 = time.perf_counter()
    refused(write(tmp_path, BILLION_LAUGHS), "aliases are not accepted", "*a")
    assert time.perf_counter() - t0 < 1.0


def test_an_alias_anywhere_is_refused(tmp_path):
    text = yaml.safe_dump(SCENE) + "altitude: &h 1.5\nvehicle: {name: *h}\n"
    refused(write(tmp_path, text), f"line {text.count(chr(10))} = '*h'", "aliases")


def test_fifo_is_refused_without_opening_it(tmp_path):
    fifo = tmp_path / "scene.yaml"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    refused(fifo, "not a regular file")
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_dev_zero_and_a_folder_are_refused(tmp_path):
    refused(__import__("pathlib").Path("/dev/zero"), "not a regular file")
    refused(tmp_path, "not a regular file")


def test_file_larger_than_the_cap_is_refused(tmp_path, monkeypatch):
    import apf.scene

    monkeypatch.setattr(apf.scene, "MAX_YAML_BYTES", 1000)
    refused(write(tmp_path, yaml.safe_dump(SCENE) + "#" * 1000), "bytes, more than the 1000 accepted: YAML this")
    monkeypatch.setattr(apf.scene, "MAX_FILE_BYTES", 1000)
    big = tmp_path / "big.json"
    big.write_text(json.dumps(SCENE) + " " * 1000)
    refused(big, "bytes, more than the 1000 accepted")


def test_too_many_obstacles_are_refused(monkeypatch):
    import apf.scene

    monkeypatch.setattr(apf.scene, "MAX_OBSTACLES", 3)
    data = dict(SCENE, obstacles=[{"min": [2 * i, 5], "max": [2 * i + 1, 6]} for i in range(4)])
    with pytest.raises(SceneError, match="obstacles = '4 obstacles': at most 3 accepted"):
        scene_from_dict(data)
    assert MAX_OBSTACLES == 20_000


@pytest.mark.parametrize("encoding, words", [("utf-16", "byte 0 is 0xff"), ("utf-16-le", "NUL character at byte 1"),
                                             ("latin-1", "byte 9 is 0xe9")])
def test_utf16_and_latin1_files_are_refused_with_the_byte(tmp_path, encoding, words):
    path = tmp_path / "s.yaml"
    path.write_bytes(yaml.safe_dump(dict(SCENE, name="caf\u00e9")).replace("name: t", "").encode(encoding)
                     if encoding != "latin-1" else "name: caf\u00e9\n".encode("latin-1") + b"bounds: 1\n")
    refused(path, words, "UTF")


def test_utf8_with_bom_loads(tmp_path):
    path = tmp_path / "s.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(SCENE).encode())
    assert load_scene(path).name == "t"


def test_binary_file_is_refused(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_bytes(bytes(range(256)) * 4)
    refused(path, "not UTF-8")


# ---------------------------------------------------------------- numbers, nesting, keys, strings

def test_5000_digit_integer_is_refused(tmp_path):
    for name in ("s.yaml", "s.json"):
        text = json.dumps(SCENE).replace('"clearance": 0.5', '"clearance": ' + "7" * 5000)
        refused(write(tmp_path, text, name), "too many digits")


def test_integer_beyond_the_float_range_is_refused(tmp_path):
    text = yaml.safe_dump(SCENE).replace("clearance: 0.5", "clearance: 0x" + "f" * 300)
    refused(write(tmp_path, text), "clearance", "too large a number")
    with pytest.raises(SceneError, match="finite"):
        scene_from_dict(dict(SCENE, clearance=10**400))


@pytest.mark.parametrize("name", ["s.yaml", "s.json"])
def test_5000_deep_nesting_is_refused(tmp_path, name):
    text = json.dumps(SCENE)[:-1] + ', "vehicle": ' + "[" * 5000 + "]" * 5000 + "}"
    refused(write(tmp_path, text, name), f"nests deeper than {MAX_DEPTH} levels")


def test_nesting_within_the_cap_but_deeper_than_a_scene_is_still_refused_as_a_scene(tmp_path):
    text = json.dumps(dict(SCENE, vehicle=[[[[1]]]]))
    refused(write(tmp_path, text, "s.json"), "vehicle", "profile name or a mapping")


@pytest.mark.parametrize("text, words", [
    ("1: one\n", "keys must be strings"),
    ("? [1, 2]\n: x\n", "keys must be strings"),
    ("null: x\n", "keys must be strings"),
])
def test_non_string_keys_are_refused(tmp_path, text, words):
    refused(write(tmp_path, yaml.safe_dump(SCENE) + text), words)


def test_nul_in_a_name_is_refused(tmp_path):
    text = yaml.safe_dump(SCENE).replace("name: t", 'name: "a\\0b"')
    refused(write(tmp_path, text), "name", "NUL")
    with pytest.raises(SceneError, match="name.*NUL"):
        scene_from_dict(dict(SCENE, name="a\0b"))


def test_long_strings_are_refused_and_echoed_short(tmp_path):
    e = refused(write(tmp_path, yaml.safe_dump(dict(SCENE, name="x" * 200_000))), "characters, more than")
    assert "… (200002 chars)" in str(e)


def test_1e308_clearance_is_a_number_and_1e999_is_not_finite(tmp_path):
    assert yaml.safe_load("c: 1e308")["c"] == "1e308"  # why: YAML 1.1 wants a dot in a float
    free = yaml.safe_dump(dict(SCENE, obstacles=[]))
    assert load_scene(write(tmp_path, free.replace("clearance: 0.5", "clearance: 1e308"))).clearance == 1e308
    refused(write(tmp_path, yaml.safe_dump(SCENE).replace("clearance: 0.5", "clearance: 1e308")),
            "closer than the clearance 1e+308 m")
    refused(write(tmp_path, free.replace("clearance: 0.5", "clearance: 1e999")), "clearance = inf: must be finite")
    assert load_document(write(tmp_path, "a: 1e308\nb: -2.5E+3\nc: .5e1\nd: 1_000e2\ne: 1e3x\n")) == \
        {"a": 1e308, "b": -2500.0, "c": 5.0, "d": 100000.0, "e": "1e3x"}


def test_error_messages_echo_at_most_200_characters_of_a_value():
    with pytest.raises(SceneError) as e:
        scene_from_dict(dict(SCENE, start=list(range(100_000))))
    assert len(str(e.value)) < 400
    assert short_repr("y" * 1000).endswith("… (1002 chars)") and short_repr(10**5000).startswith("<an integer")
    nested = [1]
    for _ in range(100):   # 2**100 leaves through shared references: bounded work
        nested = [nested, nested]
    assert len(short_repr(nested)) < 300


# ---------------------------------------------------------------- random input never escapes as anything else

def _load(tmp_path, data: bytes, name: str) -> None:
    path = tmp_path / name
    path.write_bytes(data)
    t0 = time.perf_counter()
    try:
        load_scene(path)
    except SceneError as e:
        assert "\n" not in str(e)
    assert time.perf_counter() - t0 < 5.0


@settings(max_examples=200, deadline=5000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=2000), name=st.sampled_from(["s.yaml", "s.json"]))
def test_random_bytes_give_a_scene_error(tmp_path, data, name):
    _load(tmp_path, data, name)


_LEAF = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20) | st.binary(max_size=10)
_TREE = st.recursive(_LEAF, lambda kids: st.lists(kids, max_size=5)
                     | st.dictionaries(st.text(max_size=8) | st.integers() | st.sampled_from(sorted(SCENE)), kids,
                                       max_size=5), max_leaves=30)
_SCENEISH = st.fixed_dictionaries({}, optional={k: _TREE for k in SCENE}) | _TREE


@settings(max_examples=200, deadline=5000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=_SCENEISH, edit=st.sampled_from(["", "&x ", "*x", "!!float ", "!!timestamp ", "\x00", "{", "? "]))
def test_random_yaml_documents_give_a_scene_error(tmp_path, doc, edit):
    text = yaml.safe_dump(doc, default_flow_style=None)
    if edit:
        text = text.replace(": ", ": " + edit, 1)
    _load(tmp_path, text.encode("utf-8", "surrogatepass"), "s.yaml")


@settings(max_examples=100, deadline=5000)
@given(doc=_SCENEISH)
def test_random_mappings_give_a_scene_error(doc):
    try:
        scene_from_dict(doc)
    except SceneError:
        pass


# ---------------------------------------------------------------- scenes cannot be edited into something unchecked

@pytest.fixture
def scene():
    return scene_from_dict(SCENE)


@pytest.mark.parametrize("change, words", [
    (dict(clearance=-5.0), "clearance = -5.0: must be >= 0"),
    (dict(clearance=float("nan")), "finite"),
    (dict(gamma=0.0), "field.gamma"),
    (dict(beta=-1.0), "field.beta"),
    (dict(dimension=3), "list of 3 numbers"),
    (dict(start=[5.0, 5.0]), "closer than the clearance"),
    (dict(goal=[11.0, 5.0]), "outside the bounds"),
    (dict(goal=[1.0, 1.0]), "is the start"),
    (dict(bounds_max=np.array([10.0, -1.0])), "greater than"),
    (dict(start=np.array([1.0, np.inf])), "finite"),
    (dict(name="a\0b"), "NUL"),
    (dict(obstacles=("box",)), "apf.Box"),
    (dict(vehicle=3), "profile name"),
])
def test_replace_with_a_bad_value_raises(scene, change, words):
    with pytest.raises(SceneError, match=words.replace("[", r"\[").replace("(", r"\(")):
        dataclasses.replace(scene, **change)


def test_replace_with_a_good_value_rebuilds_the_corners(scene):
    moved = dataclasses.replace(scene, obstacles=(Box(np.array([2.0, 6.0]), np.array([3.0, 8.0])),))
    np.testing.assert_array_equal(moved.geometry.lo, [[2.0, 6.0]])
    np.testing.assert_array_equal(scene.geometry.lo, [[4.0, 4.0]])


def test_arrays_cannot_be_edited_in_place(scene):
    for array in (scene.obstacles[0].lo, scene.obstacles[0].hi, scene.geometry.lo, scene.geometry.hi, scene.start,
                  scene.goal,
                  scene.bounds_min, scene.bounds_max):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 5.0
    assert isinstance(scene.obstacles, tuple)
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.clearance = 0.0   # type: ignore[misc]


def test_a_box_copies_what_it_is_given():
    lo = np.zeros(2)
    box = Box(lo, np.ones(2))
    lo[0] = 5.0
    assert box.lo[0] == 0.0


@pytest.mark.parametrize("lo, hi, beta, words", [
    ([0, 0], [1, 0], 1.0, "max = [1.0, 0.0]: must be greater than min"),
    ([0, 0], [1, 1, 1], 1.0, "max"),
    ([0, np.nan], [1, 1], 1.0, "finite"),
    ([0, 0], [1, 1], 0.0, "beta"),
    ("ab", [1, 1], 1.0, "array of numbers"),
])
def test_bad_box_raises(lo, hi, beta, words):
    with pytest.raises(SceneError, match=words.replace("[", r"\[")):
        Box(lo, hi, beta)


# ---------------------------------------------------------------- the command line

def test_cli_check_on_a_binary_file_exits_2_with_one_line(tmp_path, capsys):
    from optplan.cli import main

    path = tmp_path / "scene.yaml"
    path.write_bytes(bytes(range(256)) * 16)
    assert main(["check", str(path)]) == 2
    captured = capsys.readouterr()
    lines = [line for line in (captured.out + captured.err).splitlines() if line.strip()]
    assert len(lines) == 1 and "not UTF-8" in lines[0] and "Traceback" not in lines[0], lines


@pytest.mark.parametrize("text", ["name: !!float ''\n", "name: !!int ''\n", "name: !!binary '='\n",
                                  "name: !!timestamp ''\n"])
def test_a_tag_on_a_value_it_cannot_build_is_a_scene_error(tmp_path, text):
    """Found by hypothesis: PyYAML's own constructors raise IndexError and others on such values."""
    path = tmp_path / "tag.yaml"
    path.write_text(text)
    with pytest.raises(SceneError):
        load_scene(path)


@pytest.mark.parametrize("altitude", [-50, 0])
def test_a_2d_scene_flies_above_the_ground(tmp_path, altitude):
    """Issue 18: a 2-D scene with altitude -50 planned setpoints underground."""
    data = load_scene("scenes/paper-2d.yaml").to_dict() | {"altitude": altitude}
    path = tmp_path / "low.json"
    path.write_text(json.dumps(data))
    refused(path, "altitude", "above the ground")
