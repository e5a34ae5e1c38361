"""Vehicle profiles: built-ins, YAML files, mappings and every error path."""

from __future__ import annotations

import math

import pytest

from optplan.errors import InputError
from optplan.vehicle import BUILTIN_VEHICLES, VehicleProfile, load_vehicle


def test_default_is_px4_defaults():
    v = load_vehicle(None)
    assert v.name == "px4-default"
    assert (v.max_speed_xy, v.max_speed_up, v.max_speed_down) == (12, 3, 1.5)
    assert (v.max_accel_xy, v.max_accel_up, v.max_accel_down, v.max_jerk) == (5, 4, 3, 8)
    assert (v.max_tilt_deg, v.max_yaw_rate_deg, v.hover_thrust) == (45, 200, 0.5)


def test_intel_aero_is_gentler():
    a, p = load_vehicle("intel-aero"), BUILTIN_VEHICLES["px4-default"]
    assert math.isclose(a.mass, 1.4, abs_tol=0.2) and a.hover_thrust == 0.5
    for key in ("max_speed_xy", "max_speed_up", "max_accel_xy", "max_jerk", "max_tilt_deg"):
        assert getattr(a, key) < getattr(p, key)


def test_yaml_file_and_mapping(tmp_path):
    data = BUILTIN_VEHICLES["intel-aero"].to_dict()
    data.pop("name")
    data["max_speed_xy"] = 2.0
    path = tmp_path / "slow.yaml"
    import yaml
    path.write_text(yaml.safe_dump(data))
    v = load_vehicle(path)
    assert v.name == "slow" and v.max_speed_xy == 2.0
    assert load_vehicle(str(path)) == v
    assert load_vehicle(dict(data, name="m")).max_speed_xy == 2.0


@pytest.mark.parametrize("key, value, match", [
    ("max_speed_xy", -1.0, "max_speed_xy"), ("max_jerk", float("nan"), "max_jerk"), ("mass", 0, "mass"),
    ("max_accel_up", "fast", "max_accel_up"), ("wheels", 4, "wheels"), ("hover_thrust", 1.5, "hover_thrust"),
    ("max_tilt_deg", 95.0, "max_tilt_deg"),
])
def test_bad_mapping_names_source_key_value(key, value, match):
    data = BUILTIN_VEHICLES["px4-default"].to_dict()
    data[key] = value
    with pytest.raises(InputError) as e:
        load_vehicle(data, source="scene.yaml")
    assert e.value.source == "scene.yaml" and e.value.key == match


def test_missing_key_unknown_name_and_bad_file(tmp_path):
    data = BUILTIN_VEHICLES["px4-default"].to_dict()
    del data["max_jerk"]
    with pytest.raises(InputError, match="max_jerk.*required"):
        load_vehicle(data)
    with pytest.raises(InputError, match="unknown vehicle"):
        load_vehicle("px5-default")
    with pytest.raises(InputError, match="cannot be read"):
        load_vehicle(tmp_path / "none.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match="mapping"):
        load_vehicle(tmp_path / "list.yaml")
    with pytest.raises(InputError):
        load_vehicle(3.0)


def test_profile_is_frozen():
    v = load_vehicle("px4-default")
    with pytest.raises(AttributeError):
        v.mass = 2.0   # type: ignore[misc]
    assert isinstance(v, VehicleProfile)


def _vehicle_yaml(**changes) -> str:
    import yaml

    data = BUILTIN_VEHICLES["intel-aero"].to_dict()
    data.pop("name")
    data.update(changes)
    return yaml.safe_dump(data)


def _refused(path, *words):
    with pytest.raises(InputError) as e:
        load_vehicle(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg and len(msg) < 600, msg
    assert all(w in msg for w in words), msg
    return e.value


def test_unsafe_vehicle_files_are_refused(tmp_path):
    import os

    path = tmp_path / "v.yaml"
    os.mkfifo(path)
    _refused(path, "not a regular file")
    path.unlink()
    text = _vehicle_yaml()
    for data, words in [(text.encode("utf-16"), ("not UTF-8", "byte 0")),
                        ((text + "name: Ch\u00e2teau\n").encode("latin-1"), ("not UTF-8",)),
                        (bytes(range(256)), ("not UTF-8",)),
                        (text.replace("mass: 1.4", "mass: " + "1" * 5000).encode(), ("too many digits",)),
                        ((text + "name: " + "[" * 5000 + "]" * 5000 + "\n").encode(), ("nests deeper than 64",)),
                        ((text + "1: 2\n").encode(), ("keys must be strings",)),
                        ((text + 'name: "a\\0b"\n').encode(), ("name", "NUL")),
                        ((text + "x: &a [1]\ny: *a\n").encode(), ("aliases are not accepted",)),
                        (text.replace("mass: 1.4", "mass: 1e999").encode(), ("mass = inf", "finite"))]:
        path.write_bytes(data)
        _refused(path, *words)


def test_yaml_exponent_without_a_dot_is_a_number(tmp_path):
    path = tmp_path / "v.yaml"
    path.write_text(_vehicle_yaml(mass=1.4).replace("mass: 1.4", "mass: 14e-1"))
    assert load_vehicle(path).mass == 1.4


def test_huge_integers_and_odd_keys_in_a_mapping_are_refused():
    data = BUILTIN_VEHICLES["px4-default"].to_dict()
    with pytest.raises(InputError, match="mass.*finite number"):
        load_vehicle(dict(data, mass=10**400))
    with pytest.raises(InputError, match="unknown key"):
        load_vehicle({**data, 7: 1})


@pytest.mark.parametrize(("key", "value"), [("max_speed_xy", 1e-9), ("max_accel_up", 1e9), ("max_jerk", 1e-6),
                                            ("mass", 1e5), ("max_yaw_rate_deg", 0.01)])
def test_limits_outside_a_multicopters_range_are_refused(key, value):
    """Issue 18: a limit near zero (or absurdly large) is refused before it stretches a trajectory without bound."""
    import dataclasses

    with pytest.raises(InputError, match=f"{key}.*outside the range of a multicopter"):
        dataclasses.replace(load_vehicle("px4-default"), **{key: value})
