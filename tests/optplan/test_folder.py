"""The output folder is the truth downstream (README.md): export sends the folder's own setpoints, yaw included,
and a folder with nothing flyable is refused with what happened and what to run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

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
                 "--home", "47.3977,8.5456,488"]) == 0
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
