"""Issue 18, the classes of the pipeline and the command line: nothing unsafe gets out, every folder whole, no
traceback, names never paths, Ctrl-C stops the run."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apf import load_scene, point_box_distance, scene_from_dict
from optplan import plan
from optplan.cli import main
from optplan.errors import InputError
from optplan.folder import folder_lock, open_plan_folder
from optplan.outputs import write_outputs
from optplan.pipeline import PlanSettings
from optplan.setpoints import read_setpoints_csv
from optplan.setpoints.limits import check_setpoints
from tests.common import REPO, SCENES

SCENE = str(SCENES / "paper-3d.yaml")


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("planned") / "paper-3d"
    assert main(["plan", SCENE, "--out", str(out), "--no-plot"]) == 0
    return out


def _edited(planned, tmp_path, edit):
    """A copy of the plan folder whose setpoints.csv went through ``edit(table) -> table``."""
    copy = tmp_path / "edited"
    shutil.copytree(planned, copy)
    lines = (copy / "setpoints.csv").read_text().splitlines()
    table = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    table = edit(table)
    (copy / "setpoints.csv").write_text("\n".join([lines[0]] + [",".join(f"{v:.12g}" for v in row)
                                                                for row in table]) + "\n")
    return copy


def _jump(table):
    table[200:, 1] += 50.0          # x jumps 50 m between two samples
    return table


def _fast(table):
    table[100, 4] = 100.0           # vx = 100 m/s at one sample
    return table


def _underground(table):
    table[:, 3] -= 10.0             # the whole flight 10 m lower: below the floor, no jump
    return table


def _into_the_box(table):
    """A straight line at constant speed through the boxes: continuous, within every limit."""
    t = table[:, 0]
    table[:, 1:4] = np.linspace([1.0, 1.0, 1.0], [9.0, 9.0, 1.0], len(table))
    table[:, 4:7] = (table[-1, 1:4] - table[0, 1:4]) / (t[-1] - t[0])
    table[:, 1:4] = table[0, 1:4] + np.outer(t - t[0], table[0, 4:7])
    table[:, 7:13] = 0.0
    return table


@pytest.mark.parametrize(("edit", "message"), [(_jump, "jumps by 50"), (_fast, "horizontal speed 100"),
                                               (_underground, "outside the scene"),
                                               (_into_the_box, "inside an obstacle")])
@pytest.mark.parametrize("command", ["export", "stream", "fly"])
def test_an_edited_setpoints_file_is_judged_like_a_plan(planned, tmp_path, capsys, edit, message, command):
    folder = _edited(planned, tmp_path, edit)
    args = {"export": ["--out", str(tmp_path / "x.tlog")], "stream": ["--dry-run"], "fly": []}[command]
    assert main([command, str(folder), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "x.tlog").exists()


def test_plan_refuses_wrong_argument_types():
    with pytest.raises(InputError, match="scene"):
        plan(None)
    with pytest.raises(InputError, match="settings"):
        plan(SCENE, settings={"planner": "sz"})
    for bad in ({"planner": "SZZ"}, {"rate_hz": 1.0}, {"rate_hz": 1e7}, {"smoother": "yes"}, {"minsnap": True},
                {"flight": True}, {"yaw": "velocity"}):
        with pytest.raises(InputError, match=next(iter(bad))):
            PlanSettings(**bad)


@pytest.mark.parametrize("rate", ["1", "1e7", "0.5"])
def test_rates_that_no_autopilot_takes_are_refused_at_the_door(tmp_path, capsys, rate):
    assert main(["plan", SCENE, "--out", str(tmp_path / "o"), "--rate", rate]) == 2
    assert "--rate" in capsys.readouterr().err and not (tmp_path / "o" / "summary.json").exists()


def test_out_that_is_a_file_is_refused_before_planning(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("mine")
    assert main(["plan", SCENE, "--out", str(target)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err and target.read_text() == "mine"


def test_a_scene_name_never_becomes_a_path(tmp_path, monkeypatch):
    data = load_scene(SCENE).to_dict()
    data["name"] = "../.."
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "s.yaml").write_text(json.dumps(data))
    monkeypatch.chdir(tmp_path / "work")
    assert main(["plan", "s.yaml", "--no-plot"]) == 0
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("summary.json"))
    assert len(written) == 1 and written[0].parts[:2] == ("work", "out")


def test_a_second_writer_is_refused(tmp_path, capsys):
    out = tmp_path / "busy"
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from optplan.folder import folder_lock
        with folder_lock({str(out)!r}):
            print("held", flush=True)
            time.sleep(30)
        """)], stdout=subprocess.PIPE, text=True, cwd=REPO)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert not list(out.iterdir())                  # the lock is the folder's own, not a file in it
        assert main(["plan", SCENE, "--out", str(out), "--no-plot"]) == 2
        assert "another optplan run is writing this folder" in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()
    assert main(["plan", SCENE, "--out", str(out), "--no-plot"]) == 0     # the lock went with the process


def test_a_write_cut_short_leaves_no_plan_to_fly(planned, tmp_path, monkeypatch):
    """A run killed while it renames the new files in leaves a summary.json that says the folder was cut short:
    nothing there is taken for a plan; the next write takes the folder back and cleans the staging folder up."""
    folder = tmp_path / "folder"
    shutil.copytree(planned, folder)
    result = plan(SCENE)
    real = os.replace

    def crash(src, dst):       # killed while renaming the new files into the folder, after the summary went
        if os.path.dirname(dst) == str(folder) and str(dst).endswith("setpoints.csv"):
            raise KeyboardInterrupt
        real(src, dst)

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(result, folder, plot=False)
    monkeypatch.setattr(os, "replace", real)
    assert json.loads((folder / "summary.json").read_text())["success"] is False
    with pytest.raises(InputError, match="cut short"):
        open_plan_folder(folder)
    write_outputs(result, folder, plot=False)
    assert open_plan_folder(folder).setpoints() is not None
    assert not list(folder.glob(".optplan-staging-*"))


def test_ctrl_c_during_the_smoother_stops_the_run_and_keeps_the_folder(planned, tmp_path):
    """CasADi turns Ctrl-C inside IPOPT into a failed solve; the plan must stop (exit 130), not go on with the
    planner's path, and the earlier plan in the folder stays as it was."""
    folder = tmp_path / "folder"
    shutil.copytree(planned, folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    run = subprocess.Popen([sys.executable, "-m", "optplan.cli", "plan", str(SCENES / "trap-3d.yaml"), "--out",
                            str(folder), "--points", "1000", "--no-plot", "-v"], cwd=REPO, stderr=subprocess.PIPE,
                           text=True)
    seen = []
    for line in run.stderr:         # the smoother's 1000-point NLP takes about 4 s once it says so
        seen.append(line)
        if "smoothing" in line:
            break
    time.sleep(0.5)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=60)
    err = "".join(seen) + err
    assert run.returncode == 130, err
    after = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    assert after == before


def _independent_recheck(scene, folder):
    """Re-check setpoints.csv with nothing of the pipeline's judge: dense linear interpolation between samples,
    point distances to the boxes, the bounds and the vehicle limits."""
    sp = read_setpoints_csv(folder / "setpoints.csv")
    check_setpoints(sp, json.loads((folder / "summary.json").read_text())["vehicle"])
    p = sp.position[:, :scene.dimension]
    fine = np.concatenate([p[:-1] + (p[1:] - p[:-1]) * f for f in np.linspace(0, 1, 5, endpoint=False)] + [p[-1:]])
    assert np.all(fine >= scene.bounds_min - 1e-9) and np.all(fine <= scene.bounds_max + 1e-9)
    if scene.obstacles:
        assert point_box_distance(fine, scene.geometry.lo, scene.geometry.hi).min() >= scene.clearance - 1e-6


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), boxes=st.integers(0, 4), clearance=st.sampled_from([0.2, 0.4]))
def test_every_successful_plan_survives_an_independent_recheck(tmp_path, seed, boxes, clearance):
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(boxes):
        lo = rng.uniform([2, 2, 0], [7, 7, 0])
        hi = lo + rng.uniform(0.5, 2.0, 3) * [1, 1, 2]
        obstacles.append({"type": "box", "min": lo.tolist(), "max": hi.tolist()})
    data = {"name": "random", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 10, 4]},
            "start": [0.5, 0.5, 1.0], "goal": [9.5, 9.5, 2.0], "clearance": clearance, "obstacles": obstacles}
    scene = scene_from_dict(data)
    result = plan(scene)
    if not result.success:
        return
    folder = tmp_path / f"plan-{seed}-{boxes}"
    write_outputs(result, folder, plot=False)
    _independent_recheck(scene, folder)


def test_a_plan_whose_scene_was_changed_into_an_invalid_one_is_refused():
    scene = load_scene(SCENE)
    with pytest.raises(Exception, match="clearance"):
        plan(dataclasses.replace(scene, clearance=-5.0))


# -- issue 28, item 6: --out never deletes a file it did not write --------------------------------------------------

OUR_NAMES = ["summary.json", "path.csv", "smoothed.csv", "trajectory.json", "setpoints.csv", "plot.png",
             "flight.png", "photos.csv", "mission.plan", "survey.png"]
USER_NAMES = ["notes.txt", "mission.plan.bak", "README", "data.bin", "Plot.PNG", "setpoints.csv~"]
HIDDEN = [".hidden", ".DS_Store", ".optplan", ".optplan-staging", ".git/config"]
FOREIGN_SUMMARIES = [b"", b"not json", b"[]", b"{}", b'{"outputs": "summary.json"}', b'{"outputs": ["mission.plan"]}',
                     b'{"outputs": ["summary.json", "../../etc/passwd"]}', b'{"outputs": [1, "summary.json"]}',
                     b'{"success": true, "status": "ok"}', b"\xff\xfe\x00binary", b'{"outputs": null}']


def _snapshot(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _user_folders():
    """Folders of a user's own files: optplan's names among them, hidden files, subfolders, and summary.json files
    that optplan did not write (seeded)."""
    rng = np.random.default_rng(6)
    cases = [{"mission.plan": b"my mission", "photos.csv": b"t,x\n1,2\n", "plot.png": b"\x89PNG mine"}]
    for _ in range(24):
        names = list(rng.choice(OUR_NAMES[1:] + USER_NAMES + HIDDEN, size=rng.integers(1, 8), replace=False))
        names += [f"sub{k}/{rng.choice(OUR_NAMES)}" for k in range(rng.integers(0, 3))]
        files = {name: rng.bytes(int(rng.integers(0, 64))) for name in names}
        if rng.random() < 0.5:
            files["summary.json"] = FOREIGN_SUMMARIES[int(rng.integers(len(FOREIGN_SUMMARIES)))]
        cases.append(files)
    cases += [{"summary.json": s, "mission.plan": b"mine"} for s in FOREIGN_SUMMARIES]
    cases += [{".hidden": b"only a hidden file"}, {"empty-subfolder/.keep": b""}]
    return cases


@pytest.mark.parametrize("files", _user_folders(), ids=lambda f: ",".join(sorted(f))[:60])
def test_out_never_deletes_a_users_files(tmp_path, capsys, files):
    folder = tmp_path / "mine"
    for name, data in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)
    before = _snapshot(folder)
    assert main(["plan", SCENE, "--out", str(folder), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "choose an empty folder or a new one" in err and "Traceback" not in err
    assert _snapshot(folder) == before
    with pytest.raises(InputError, match="choose an empty folder"):
        write_outputs(plan(SCENE, minsnap=None), folder, plot=False)
    assert _snapshot(folder) == before


def test_a_plan_replaces_only_its_own_files(planned, tmp_path, capsys):
    """Beside an earlier plan of ours, a user's files stay; the earlier plan's own files are replaced or removed."""
    folder = tmp_path / "plan"
    shutil.copytree(planned, folder)
    mine = {"notes.txt": b"mine", "mission.plan": b"my own mission", "photos.csv": b"my photos", ".hidden": b"h",
            "sub/setpoints.csv": b"not the plan's", "plot.png": b"my figure"}
    for name, data in mine.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)
    assert main(["plan", SCENE, "--out", str(folder), "--no-plot", "--no-smooth"]) == 0
    assert not (folder / "smoothed.csv").exists()                      # the earlier plan's, not this one's
    assert {n: (folder / n).read_bytes() for n in mine} == mine
    assert open_plan_folder(folder).setpoints() is not None
    capsys.readouterr()
    # this plan would write smoothed.csv, and a user put one there since: refused, nothing changed
    (folder / "smoothed.csv").write_bytes(b"my smoothing")
    before = _snapshot(folder)
    assert main(["plan", SCENE, "--out", str(folder), "--no-plot"]) == 2
    assert "holds smoothed.csv, which its earlier plan did not write" in capsys.readouterr().err
    assert _snapshot(folder) == before


def test_a_folder_left_by_an_older_optplan_or_a_killed_run_is_taken_back(tmp_path):
    folder = tmp_path / "old"
    (folder / ".optplan-staging-abc").mkdir(parents=True)
    (folder / ".optplan-staging-abc" / "setpoints.csv").write_text("half")
    (folder / ".optplan.lock").write_text("")
    assert main(["plan", SCENE, "--out", str(folder), "--no-plot", "--no-preview"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["path.csv", "setpoints.csv", "smoothed.csv", "summary.json",
                                                        "trajectory.json"]


# -- issue 28, item 13: no lock file is left in an output folder -----------------------------------------------------

def test_no_lock_file_is_left_in_the_folder(planned, tmp_path):
    assert not [p.name for p in planned.iterdir() if p.name.startswith(".")]
    out = tmp_path / "held"
    with folder_lock(out):
        assert not list(out.iterdir())                  # held without a file in it
    assert not list(out.iterdir())
