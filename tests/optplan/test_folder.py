"""The output folder is the truth downstream (README.md): export sends the folder's own setpoints, yaw included,
and a folder with nothing flyable is refused with what happened and what to run."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import random
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from optplan.cli import main
from optplan.errors import InputError
from optplan.folder import open_plan_folder
from optplan.setpoints import read_setpoints_csv, read_tlog, yaw_enu_to_ned
from optplan.setpoints.mission import MAV_CMD_NAV_TAKEOFF
from tests.common import SCENES

SCENE = str(SCENES / "paper-3d.yaml")


@pytest.fixture(scope="module")
def look_at_plan(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "look-at"
    assert main(["plan", SCENE, "--out", str(out), "--no-plot", "--yaw", "look-at", "--look-at", "6,5.5,2.5"]) == 0
    return out


def test_summary_records_the_yaw(look_at_plan):
    summary = json.loads((look_at_plan / "summary.json").read_text())
    yaw = summary["setpoints"]["yaw"]
    assert yaw["mode"] == "look-at" and yaw["look_at"] == [6.0, 5.5, 2.5]
    assert yaw["max_yaw_rate_rad_s"] == pytest.approx(math.radians(45.0))
    assert open_plan_folder(look_at_plan).yaw == yaw


def test_export_sends_the_folders_setpoints_yaw_included(look_at_plan, tmp_path, capsys):
    sp = read_setpoints_csv(look_at_plan / "setpoints.csv")
    assert main(["export", str(look_at_plan), "--out", str(tmp_path / "x.tlog")]) == 0
    assert "yaw look-at" in capsys.readouterr().out
    msgs = [m for _, m in read_tlog(tmp_path / "x.tlog")]
    assert len(msgs) == len(sp)
    np.testing.assert_allclose([m.yaw for m in msgs], yaw_enu_to_ned(sp.yaw), atol=1e-6)
    np.testing.assert_allclose([m.yaw_rate for m in msgs], -sp.yaw_rate, atol=1e-6)

    assert main(["export", str(look_at_plan), "--out", str(tmp_path / "x.plan"),
                 "--home", "47.3977,8.5456,488", "--end", "land"]) == 0
    items = json.loads((tmp_path / "x.plan").read_text())["mission"]["items"]
    assert items[0]["command"] == MAV_CMD_NAV_TAKEOFF
    waypoints = [it for it in items if it["command"] == 16]
    # each waypoint's heading is one of the setpoints' yaws (PX4: degrees from north, clockwise)
    headings = np.array([wp["params"][3] for wp in waypoints])
    expected = np.degrees(yaw_enu_to_ned(sp.yaw)) % 360.0
    assert all(np.min(np.abs((expected - h + 180.0) % 360.0 - 180.0)) < 1e-3 for h in headings)

    assert main(["export", str(look_at_plan), "--out", str(tmp_path / "v.csv"), "--yaw", "velocity"]) == 0
    assert "re-sampled" in capsys.readouterr().out
    assert not np.allclose(read_setpoints_csv(tmp_path / "v.csv").yaw, sp.yaw)


def _folder(tmp_path, summary, files=()):
    folder = tmp_path / "f"
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps(summary))
    for name in files:
        (folder / name).write_text("")
    return folder


@pytest.mark.parametrize(("summary", "files", "message"), [
    ({"success": False, "status": "no path: the planner found no route", "reason": "stuck"}, (),
     "the plan failed"),
    ({"success": False, "status": "rejected: the simulated flight", "reason": "poor tracking", "flight": {}}, (),
     "the plan was rejected"),
    ({"success": True, "status": "ok: path only"}, (), "--no-minsnap"),
    ({"success": True, "status": "ok", "trajectory": {}}, ("trajectory.json",), "setpoints.csv"),
])
def test_a_folder_with_nothing_to_fly_is_refused_with_why(tmp_path, summary, files, message):
    folder = _folder(tmp_path, summary, files)
    with pytest.raises(InputError, match=message):
        open_plan_folder(folder)


def test_a_folder_whose_setpoints_do_not_match_its_summary_is_refused(look_at_plan, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(look_at_plan, copy)
    lines = (copy / "setpoints.csv").read_text().splitlines()
    (copy / "setpoints.csv").write_text("\n".join(lines[:-5]) + "\n")
    with pytest.raises(InputError, match="not one plan"):
        open_plan_folder(copy).setpoints()


def test_json_stdout_stays_clean_whatever_the_qp_backend_prints(tmp_path, capfd):
    """HiGHS prints a banner on the process's stdout (file descriptor 1): under --json it goes to stderr."""
    from optplan.minsnap import available_qp_solvers

    if "HIGHS" not in available_qp_solvers():
        pytest.skip("HiGHS is not available through cvxpy here")
    capfd.readouterr()
    assert main(["plan", SCENE, "--out", str(tmp_path / "h"), "--no-plot", "--qp-solver", "HIGHS", "--json"]) == 0
    out, err = capfd.readouterr()
    assert json.loads(out)["success"] is True
    assert "optplan plan: ok" in err


# -- issue 28, item 4: summary.json's reference is bound to the plan -------------------------------------------------

@pytest.fixture(scope="module")
def own_plan(tmp_path_factory):
    """A plan of a scene file of its own (a copy of paper-3d), which the tests leave as it is."""
    root = tmp_path_factory.mktemp("own")
    shutil.copy(SCENE, root / "scene.yaml")
    out = root / "plan"
    assert main(["plan", str(root / "scene.yaml"), "--out", str(out), "--no-plot"]) == 0
    return out


def _copy(own_plan, tmp_path, edit=None, name="copy"):
    """A copy of ``own_plan`` whose summary went through ``edit(summary)`` (in place)."""
    folder = tmp_path / name
    shutil.copytree(own_plan, folder)
    if edit is not None:
        summary = json.loads((folder / "summary.json").read_text())
        edit(summary)
        (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def _args(command, folder, tmp_path):
    return {"export": ["export", str(folder), "--out", str(tmp_path / "x.csv")],
            "stream": ["stream", str(folder), "--dry-run"], "fly": ["fly", str(folder)]}[command]


COMMANDS = ["export", "stream"] + (["fly"] if importlib.util.find_spec("rotorpy") else [])


def _refused(command, folder, tmp_path, capsys, *words):
    rc = main(_args(command, folder, tmp_path))
    captured = capsys.readouterr()
    err = captured.err
    assert rc == 2, captured.out + err
    assert "Traceback" not in err and not (tmp_path / "x.csv").exists()
    for word in words:
        assert word in err
    return err


def _sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_the_summary_records_the_scenes_content_and_the_vehicle(own_plan):
    summary = json.loads((own_plan / "summary.json").read_text())
    ref = summary["reference"]
    assert ref["scene_files"] == [{"file": summary["scene_file"], "sha256": _sha256(summary["scene_file"])}]
    assert len(ref["scene_sha256"]) == 64 and len(ref["vehicle_sha256"]) == 64
    assert summary["ground_clearance_m"] == summary["clearance_m"] == 0.4


def _obstacle_free(summary, tmp_path):
    data = yaml.safe_load(Path(summary["scene_file"]).read_text())
    data["obstacles"] = []
    free = tmp_path / "free.yaml"
    free.write_text(yaml.safe_dump(data))
    summary["scene_file"] = str(free)


def _set(key, value):
    def edit(summary, _tmp):
        node = summary
        for k in key[:-1]:
            node = node[k]
        node[key[-1]] = value
    return edit


EDITS = {
    "clearance 0": (_set(("clearance_m",), 0), ["clearance_m", "0"]),
    "clearance smaller": (_set(("clearance_m",), 0.2), ["clearance_m", "0.2"]),
    "ground clearance 0": (_set(("ground_clearance_m",), 0.0), ["ground_clearance_m"]),
    "start moved": (_set(("start",), [1.0, 2.0, 1.5]), ["start"]),
    "goal moved": (_set(("goal",), [9.0, 8.0, 2.0]), ["goal"]),
    "obstacle-free scene": (_obstacle_free, ["scene_file", "free.yaml", "changed"]),
    "success no": (_set(("success",), "no"), ["success", "'no'"]),
    "success 1": (_set(("success",), 1), ["success"]),
    "another vehicle": (_set(("vehicle",), "intel-aero"), ["vehicle", "intel-aero"]),
    "no reference (older optplan)": (lambda s, _t: s.pop("reference"), ["reference", "re-run `optplan plan"]),
    "scene hash edited": (_set(("reference", "scene_sha256"), "0" * 64), ["reference.scene_sha256"]),
    "file hash edited": (_set(("reference", "scene_files"), [{"file": "x.yaml", "sha256": "0" * 64}]),
                         ["reference"]),
}


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("what", list(EDITS))
def test_an_edited_reference_is_refused_with_file_key_and_value(own_plan, tmp_path, capsys, command, what):
    edit, words = EDITS[what]
    folder = _copy(own_plan, tmp_path, lambda s: edit(s, tmp_path))
    _refused(command, folder, tmp_path, capsys, "summary.json", *words)


def test_the_unedited_folder_goes_out(own_plan, tmp_path, capsys):
    folder = _copy(own_plan, tmp_path)
    assert main(_args("export", folder, tmp_path)) == 0
    assert main(_args("stream", folder, tmp_path)) == 0


@pytest.mark.parametrize("change", ["an obstacle removed", "a comment", "clearance in the file"])
def test_a_scene_file_changed_after_the_plan_is_refused(own_plan, tmp_path, capsys, change):
    scene = tmp_path / "mine.yaml"
    shutil.copy(SCENE, scene)
    folder = _copy(own_plan, tmp_path, lambda s: s.update(scene_file=str(scene)))
    assert main(_args("export", folder, tmp_path)) == 0        # the same content, elsewhere: the same scene
    (tmp_path / "x.csv").unlink()
    text = scene.read_text()
    text = {"an obstacle removed": text[:text.rindex("  - {type: box")],
            "a comment": text + "# edited\n", "clearance in the file": text.replace("clearance: 0.4", "clearance: 0.1")
            }[change]
    scene.write_text(text)
    _refused("export", folder, tmp_path, capsys, "summary.json", "scene_file", "mine.yaml", "changed since the plan")


def _reference_folder(tmp_path, scene_file):
    """A folder whose summary records ``scene_file``'s reference as ``optplan plan`` would."""
    from apf import load_scene
    from optplan.folder import PlanFolder, plan_reference
    from optplan.vehicle import load_vehicle

    scene = load_scene(scene_file)
    summary = {"scene_file": str(scene_file), "start": scene.start.tolist(), "goal": scene.goal.tolist(),
               "clearance_m": scene.clearance, "ground_clearance_m": scene.ground_clearance, "vehicle": "px4-default",
               "reference": plan_reference(scene, load_vehicle("px4-default"))}
    (tmp_path / "folder").mkdir()
    return PlanFolder(tmp_path / "folder", summary)


def test_a_changed_dem_is_refused_naming_it(tmp_path):
    for name in ("sea-cliff.yaml", "sea-cliff.tif"):
        shutil.copy(SCENES / name, tmp_path / name)
    folder = _reference_folder(tmp_path, tmp_path / "sea-cliff.yaml")
    assert [f["file"] for f in folder.summary["reference"]["scene_files"]] == [str(tmp_path / "sea-cliff.yaml"),
                                                                               "sea-cliff.tif"]
    assert folder.summary["reference"]["scene_files"][1]["sha256"] == _sha256(SCENES / "sea-cliff.tif")
    assert folder.scene().name == "sea-cliff"
    dem = tmp_path / "sea-cliff.tif"
    dem.write_bytes(dem.read_bytes()[:-1] + b"\0")
    with pytest.raises(InputError, match=r"sea-cliff.tif.*changed since the plan"):
        folder.scene()
    dem.unlink()
    with pytest.raises(InputError, match=r"sea-cliff.tif.*cannot be read"):
        folder.scene()


def test_a_changed_mesh_is_refused_naming_it(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    box.apply_translation([5.0, 5.0, 1.0])
    box.export(str(tmp_path / "rock.ply"))
    (tmp_path / "s.yaml").write_text("dimension: 3\nbounds: {min: [0, 0, 0], max: [10, 10, 4]}\nstart: [1, 1, 1]\n"
                                     "goal: [9, 9, 1]\nclearance: 0.3\nobstacles:\n  - {type: mesh, file: rock.ply}\n")
    folder = _reference_folder(tmp_path, tmp_path / "s.yaml")
    assert folder.scene().obstacles
    box.apply_translation([0.0, 0.0, 10.0])                      # the rock moved away: the plan's check is void
    box.export(str(tmp_path / "rock.ply"))
    with pytest.raises(InputError, match=r"rock.ply.*changed since the plan"):
        folder.scene()


def test_a_scene_changed_in_python_after_loading_is_not_taken_for_the_file(own_plan, tmp_path, capsys):
    """A plan made in a scene edited after loading (``dataclasses.replace``) records the edit: the file is not
    that scene, and the re-check refuses rather than check against the file."""
    import dataclasses

    from apf import load_scene
    from optplan import plan
    from optplan.outputs import write_outputs

    scene = load_scene(json.loads((own_plan / "summary.json").read_text())["scene_file"])
    edited = dataclasses.replace(scene, obstacles=scene.obstacles[:1])
    result = plan(edited)
    assert result.success
    write_outputs(result, tmp_path / "py", plot=False)
    _refused("export", tmp_path / "py", tmp_path, capsys, "obstacles", "not the scene the plan was made in")


# -- issue 28, items 7 and 8: every field read from a folder is checked ------------------------------------------

HOSTILE = ["abc", "", [], [1, 2], [[1.0, 2.0, 3.0]], {"a": 1}, None, True, False, 0, -1, 3.0, 1e9, -1e308, math.nan,
           math.inf, 10 ** 30, [math.nan, 1.0, 1.0], [1e308, 1e308, 1e308]]
"""Values of every kind for a field: strings, lists, mappings, null, booleans, numbers small, negative, huge and
not finite."""

FIELDS = [("success",), ("status",), ("reason",), ("vehicle",), ("scene_file",), ("start",), ("goal",),
          ("clearance_m",), ("ground_clearance_m",), ("trajectory",), ("setpoints",), ("setpoints", "count"),
          ("setpoints", "rate_hz"), ("setpoints", "duration_s"), ("setpoints", "yaw"), ("setpoints", "yaw", "mode"),
          ("setpoints", "yaw", "look_at"), ("setpoints", "yaw", "max_yaw_rate_rad_s"), ("reference",),
          ("reference", "scene_sha256"), ("reference", "scene_files"), ("reference", "scene_keys"),
          ("reference", "vehicle_sha256")]


def _harmless(key, value):
    """Values that are no lie in that field (the plan still goes out, or fails for what it says)."""
    if key == ("success",):
        return value is True or value is False
    if key in (("status",), ("reason",)):
        return isinstance(value, str)
    if key == ("trajectory",):                      # its content is a record of the plan, not read downstream
        return isinstance(value, dict)
    if key == ("setpoints", "yaw", "look_at"):      # a record of the yaw, not read downstream
        return value is None or isinstance(value, list) and len(value) in (2, 3) and all(
            isinstance(v, float) and math.isfinite(v) or type(v) is int for v in value)
    if key == ("setpoints", "yaw", "max_yaw_rate_rad_s"):
        return value is None or type(value) in (int, float) and math.isfinite(value)
    return False


def _hostile_cases():
    cases = [(key, value) for key in FIELDS for value in HOSTILE if not _harmless(key, value)]
    rng = random.Random(28)
    for _ in range(20):                       # nested hostile values: a value of one field put in another
        key = rng.choice(FIELDS)
        value = rng.choice(HOSTILE)
        nested = {"inner": value, "more": [value, rng.choice(HOSTILE)]}
        if not _harmless(key, nested):
            cases.append((key, nested))
    return cases


@pytest.mark.parametrize(("key", "value"), _hostile_cases(), ids=lambda x: repr(x)[:40])
def test_a_hostile_summary_field_is_refused_with_its_key(own_plan, tmp_path, capsys, key, value):
    folder = _copy(own_plan, tmp_path, lambda s: _set(key, value)(s, tmp_path))
    for command in ("export", "stream"):
        err = _refused(command, folder, tmp_path, capsys, "summary.json")
        assert key[-1] in err, err


@pytest.mark.skipif("fly" not in COMMANDS, reason="RotorPy (the `sim` extra) is not installed")
@pytest.mark.parametrize(("key", "value"), [(("setpoints", "rate_hz"), 1e9), (("setpoints", "rate_hz"), "abc"),
                                            (("setpoints",), [1, 2]), (("vehicle",), ["px4-default"]),
                                            (("scene_file",), 7), (("start",), "1,2,1"),
                                            (("setpoints", "count"), 219.0), (("setpoints", "yaw"), [0.0])])
def test_fly_refuses_a_hostile_summary_field_with_its_key(own_plan, tmp_path, capsys, key, value):
    folder = _copy(own_plan, tmp_path, lambda s: _set(key, value)(s, tmp_path))
    assert key[-1] in _refused("fly", folder, tmp_path, capsys, "summary.json")


@pytest.mark.parametrize("rate", [1e9, 1001.0, 100.0, 25.0, 2.0])
def test_a_rate_that_is_not_the_setpoints_own_is_refused(own_plan, tmp_path, capsys, rate):
    """``rate_hz: 1e9`` would stream for ever; 100 or 25 Hz would play the setpoints twice or half as fast as
    they were checked."""
    folder = _copy(own_plan, tmp_path, lambda s: s["setpoints"].update(rate_hz=rate))
    for command in ("export", "stream"):
        _refused(command, folder, tmp_path, capsys, "setpoints.", "rate_hz")


def test_a_setpoints_file_larger_than_its_count_is_refused_before_it_is_read(own_plan, tmp_path, capsys):
    folder = _copy(own_plan, tmp_path)
    with (folder / "setpoints.csv").open("a") as f:
        f.write("0," * 10_000_000 + "\n")
    _refused("export", folder, tmp_path, capsys, "setpoints.csv", "setpoints.count")
