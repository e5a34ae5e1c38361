"""Suites as data: the shipped suites load, generated families are deterministic and valid, bad files say why."""

from __future__ import annotations

from pathlib import Path

import pytest

from apf import scene_from_dict
from comparisons.generators import FAMILIES, generate
from comparisons.suite import load_suite
from optplan.errors import InputError
from tests.common import REPO, ROTORPY_ENDPOINTS

SUITES = REPO / "comparisons" / "suites"


@pytest.mark.parametrize("name", ["paper", "standard", "scaling"])
def test_shipped_suites_load(name):
    suite = load_suite(SUITES / f"{name}.yaml")
    assert suite.name == name
    assert suite.scenes and suite.methods
    for scene_name, data, _ in suite.scenes:
        assert scene_from_dict(data).name == scene_name


def test_standard_suite_is_varied_and_has_the_rotorpy_worlds_with_their_endpoints():
    suite = load_suite(SUITES / "standard.yaml")
    assert len(suite.scenes) >= 24
    dims = {data["dimension"] for _, data, _ in suite.scenes}
    assert dims == {2, 3}
    families = {prov["family"] for _, _, prov in suite.scenes}
    assert {"forest", "maze", "u_trap", "window", "rotorpy", "file"} <= families
    worlds = {name.removeprefix("rotorpy-"): data for name, data, prov in suite.scenes if prov["family"] == "rotorpy"}
    assert set(worlds) == set(ROTORPY_ENDPOINTS)
    for stem, (start, goal) in ROTORPY_ENDPOINTS.items():
        assert worlds[stem]["start"] == start and worlds[stem]["goal"] == goal


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.parametrize("dimension", [2, 3])
def test_generated_families_are_deterministic_and_valid(family, dimension):
    a, b = generate(family, dimension, 5), generate(family, dimension, 5)
    assert a == b
    assert generate(family, dimension, 6) != a
    scene = scene_from_dict(a)
    assert scene.dimension == dimension and scene.obstacles


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    return p


BASE = "name: t\nscenes:\n  - {family: window, dimension: 2, seeds: [0]}\n"


@pytest.mark.parametrize("text, key, value", [
    (BASE + "matrix: {planners: [sz, dijkstra]}\n", "matrix.planners", "dijkstra"),
    (BASE + "matrix: {planners: [sz]}\ncolour: red\n", "colour", "red"),
    (BASE + "matrix: {points: [2]}\n", "matrix.points", "2"),
    ("name: t\nscenes:\n  - {family: volcano, seeds: [0]}\nmatrix: {}\n", "scenes[0].family", "volcano"),
    ("name: t\nscenes:\n  - {rotorpy: ../x.json, start: [0, 0, 1]}\nmatrix: {}\n", "scenes[0].goal", "None"),
    (BASE + "time_budget_s: -1\nmatrix: {}\n", "time_budget_s", "-1"),
    (BASE + "peers: {planners: [PRM]}\n", "peers.planners", "PRM"),
    ("name: t\nscenes: []\nmatrix: {}\n", "scenes", "[]"),
    (BASE + "matrix: {planners: [sz]}\nmethods:\n  - {label: x, callable: nocolon}\n", "methods[0].callable",
     "nocolon"),
])
def test_bad_suite_names_file_key_and_value(tmp_path, text, key, value):
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as e:
        load_suite(path)
    assert e.value.key == key
    assert value in str(e.value.value)
    assert str(path) in str(e.value)


def test_a_scene_that_does_not_validate_is_a_suite_error(tmp_path):
    text = ("name: t\nmatrix: {}\nscenes:\n  - scene: {name: s, dimension: 2, bounds: {min: [0, 0], max: [4, 4]},"
            " start: [0.5, 0.5], goal: [9, 9], clearance: 0.2}\n")
    with pytest.raises(InputError, match="goal"):
        load_suite(_write(tmp_path, text))


def test_unreadable_and_non_yaml_files(tmp_path):
    with pytest.raises(InputError, match="cannot be read"):
        load_suite(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="not valid YAML"):
        load_suite(_write(tmp_path, "name: [unclosed\n"))
