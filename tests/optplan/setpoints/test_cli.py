import json
import math
import re

import numpy as np
import pytest

from optplan.cli import main
from optplan.setpoints import read_tlog
from tests.optplan.setpoints.helpers import dogleg, free_udp_port, line, rest_to_rest
from tests.optplan.setpoints.test_stream import Peer, Receiver, pymavlink_defaults  # noqa: F401 (fixture)

SCENE = """name: dogleg-field
dimension: 3
bounds: {min: [-1, -1, 0], max: [10, 10, 4]}
start: [0, 0, 1.5]
goal: [4, 8, 2]
clearance: 0.3
obstacles:
  - {type: box, min: [%s], max: [%s]}
"""
CLEAR_BOX = ("6, 0, 0", "8, 2, 3")
"""Far from the dogleg (0,0,1.5) -> (4,3,2) -> (4,8,2)."""
GRAZING_BOX = ("4.1, 4.0, 0", "5, 6, 3")
"""0.1 m east of the dogleg's second leg (x = 4 from y = 3 to 8): inside the 0.3 m clearance."""


def write_scene(path, box=CLEAR_BOX):
    path.write_text(SCENE % box)
    return path


def record_scene(folder):
    """Bind the folder's summary.json to its scene.yaml as `optplan plan` does (optplan.folder.plan_reference)."""
    from apf import load_scene
    from optplan.folder import plan_reference
    from optplan.vehicle import load_vehicle

    scene = load_scene(folder / "scene.yaml")
    summary = json.loads((folder / "summary.json").read_text())
    summary.update(start=scene.start.tolist(), goal=scene.goal.tolist(), clearance_m=scene.clearance,
                   ground_clearance_m=scene.ground_clearance,
                   reference=plan_reference(scene, load_vehicle(summary["vehicle"])))
    (folder / "summary.json").write_text(json.dumps(summary))


@pytest.fixture
def plan_dir(tmp_path):
    """An `optplan plan`-like output folder: trajectory.json and a summary.json whose scene_file is relative."""
    from optplan.setpoints import YawSettings, sample_setpoints, write_setpoints_csv

    folder = tmp_path / "run"
    folder.mkdir()
    dogleg().save(folder / "trajectory.json")
    sp = sample_setpoints(dogleg(), 50.0)
    write_setpoints_csv(sp, folder / "setpoints.csv")
    write_scene(folder / "scene.yaml")
    (folder / "summary.json").write_text(json.dumps({
        "scene": "dogleg-field", "scene_file": "scene.yaml", "success": True, "status": "ok",
        "vehicle": "px4-default", "trajectory": {"duration_s": sp.duration}, "setpoints": {
            "count": len(sp), "rate_hz": 50.0, "duration_s": sp.duration,
            "yaw": YawSettings().summary(sp.vehicle)}}))
    record_scene(folder)
    return folder


@pytest.mark.parametrize("fmt", ["csv", "json", "tlog", "plan", "wpl"])
def test_export_every_format(plan_dir, tmp_path, fmt, capsys):
    out = tmp_path / "out" / f"sp.{fmt}"
    rc = main(["export", str(plan_dir), "--format", fmt, "--out", str(out), "--rate", "20",
               "--home", "47.3977,8.5456,488", "--yaw", "look-at", "--look-at", "10,-5,2", "--end", "land"])
    printed = capsys.readouterr().out
    assert rc == 0 and out.is_file() and "wrote" in printed
    assert "checked against the scene 'dogleg-field'" in printed               # every format: what is sent
    assert ("straight legs too" in printed) == (fmt in ("plan", "wpl"))
    n = int(np.floor(dogleg().duration * 20)) + 1
    if fmt == "csv":
        assert len(out.read_text().splitlines()) == n + 1
    elif fmt == "tlog":
        assert len(read_tlog(out)) == n
    elif fmt == "plan":
        assert json.loads(out.read_text())["fileType"] == "Plan"
    elif fmt == "wpl":
        assert out.read_text().startswith("QGC WPL 110\n")


def test_export_format_from_suffix_and_vehicle(plan_dir, tmp_path):
    out = tmp_path / "s.json"
    assert main(["export", str(plan_dir / "trajectory.json"), "--out", str(out), "--vehicle", "intel-aero",
                 "--scene", str(plan_dir / "scene.yaml")]) == 0
    assert json.loads(out.read_text())["rate_hz"] == 50.0


@pytest.mark.parametrize(("extra", "message"), [
    (["--format", "plan"], "--home"),
    (["--format", "csv", "--rate", "-1"], "--rate"),
    (["--format", "csv", "--look-at", "1,2"], "--look-at"),
    (["--format", "csv", "--yaw", "look-at"], "target"),
    (["--format", "csv", "--vehicle", "no-such-drone"], "vehicle"),
    (["--format", "plan", "--home", "47,8"], "three numbers"),
    (["--format", "csv", "--rate", "nan"], "--rate"),
    (["--format", "csv", "--rate", "inf"], "--rate"),
    (["--format", "plan", "--home", "nan,8,488"], "finite"),
    (["--format", "csv", "--yaw", "fixed", "--fixed-yaw", "inf"], "--fixed-yaw"),
])
def test_export_errors(plan_dir, tmp_path, extra, message, capsys):
    out = tmp_path / "x.out"
    assert main(["export", str(plan_dir), "--out", str(out), *extra]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_export_missing_trajectory_and_limits(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--out", str(tmp_path / "a.csv")]) == 2
    assert "is not an `optplan plan` output folder" in capsys.readouterr().err
    line(0.8).save(tmp_path / "fast.json")
    assert main(["export", str(tmp_path / "fast.json"), "--out", str(tmp_path / "a.csv"), "--scene",
                 str(write_scene(tmp_path / "s.yaml"))]) == 2
    assert "exceeds the vehicle limit" in capsys.readouterr().err
    assert not (tmp_path / "a.csv").exists()


def test_mission_needs_the_scene(plan_dir, tmp_path, capsys):
    """A .plan/.waypoints is checked against the scene: from summary.json's scene_file or --scene, else refused."""
    home = ["--home", "47.3977,8.5456,488"]
    bare = tmp_path / "bare.json"
    dogleg().save(bare)
    for fmt in ("plan", "wpl"):
        out = tmp_path / f"m.{fmt}"
        assert main(["export", str(bare), "--format", fmt, "--out", str(out), *home]) == 2
        assert "give --scene FILE" in capsys.readouterr().err and not out.exists()
        scene = write_scene(tmp_path / "s.yaml")
        assert main(["export", str(bare), "--format", fmt, "--out", str(out), "--scene", str(scene), *home,
                     "--end", "land"]) == 0       # a return to launch would climb above the 4 m bounds
        assert "checked against the scene" in capsys.readouterr().out
    # summary.json without scene_file: --scene is required
    summary = json.loads((plan_dir / "summary.json").read_text())
    del summary["scene_file"]
    (plan_dir / "summary.json").write_text(json.dumps(summary))
    assert main(["export", str(plan_dir), "--out", str(tmp_path / "x.plan"), *home]) == 2
    assert "records no scene file" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["plan", "wpl", "csv", "tlog"])
def test_setpoints_too_close_are_refused_in_every_format(plan_dir, tmp_path, fmt, capsys):
    """Issue 18: what is sent is checked against the scene, whatever the format (the mission's legs as well)."""
    write_scene(plan_dir / "scene.yaml", GRAZING_BOX)
    record_scene(plan_dir)          # planned in that scene (else the changed scene file is refused first)
    out = tmp_path / f"m.{fmt}"
    assert main(["export", str(plan_dir), "--format", fmt, "--out", str(out), "--home", "47.3977,8.5456,488"]) == 2
    err = capsys.readouterr().err
    assert "unsafe setpoints" in err
    assert "0.100 m from an obstacle, below the scene 'dogleg-field''s clearance 0.3" in err
    assert not out.exists()


@pytest.mark.parametrize("command", ["export", "stream"])
@pytest.mark.parametrize(("extra", "message"), [
    (["--look-at", "1,2"], "--look-at = '1,2': only used with --yaw look-at"),
    (["--rate", "nan"], "--rate = nan"),
    (["--rate", "inf"], "--rate = inf"),
    (["--rate=-inf"], "--rate = -inf"),
])
def test_refused_the_same_way_at_the_door(plan_dir, tmp_path, command, extra, message, capsys):
    """The same InputError from export and stream, before TRAJ is even read (it does not exist here)."""
    tail = ["--out", str(tmp_path / "x.csv")] if command == "export" else ["--dry-run"]
    assert main([command, str(tmp_path / "missing.json"), *tail, *extra]) == 2
    err = capsys.readouterr().err
    assert f"optplan {command}: error: command line: {message}" in err and "trajectory" not in err


@pytest.mark.parametrize("option", ["--hold", "--preroll", "--start-delay", "--wait-heartbeat", "--ack-timeout"])
def test_stream_refuses_non_finite_times_at_the_door(tmp_path, option, capsys):
    assert main(["stream", str(tmp_path / "missing.json"), option, "nan"]) == 2
    assert f"command line: {option} = nan: must be a finite number" in capsys.readouterr().err


def test_stream_help_documents_the_px4_sitl_ports(capsys):
    from optplan.cli.stream_cmd import DEFAULT_CONNECT
    from optplan.cli.stream_cmd import __doc__ as doc

    assert DEFAULT_CONNECT == "udpin:0.0.0.0:14540"
    with pytest.raises(SystemExit):
        main(["stream", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "listens on UDP 14580 and sends to UDP 14540" in text and "default udpin:0.0.0.0:14540" in text
    assert "--ack-timeout" in text and "only once OFFBOARD is accepted, and only with --arm" in text
    assert "exit status 1; bad input 2" in text
    assert "14580" in doc and "14540" in doc


def test_stream_dry_run(plan_dir, capsys):
    assert main(["stream", str(plan_dir), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "set_mode" in out and "command : 176" in out and "command : 400" not in out and "nothing sent" in out
    assert "(waits for COMMAND_ACK, up to 3 s" in out and "starts only after the COMMAND_ACKs" in out
    assert main(["stream", str(plan_dir), "--dry-run", "--arm", "--ack-timeout", "1.5"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    mode = next(k for k, line in enumerate(lines) if "command : 176" in line)
    assert "wait_ack" in lines[mode + 1] and "up to 1.5 s" in lines[mode + 1]
    assert "command : 400" in lines[mode + 2] and "+ waits" in lines[mode + 2] and "wait_ack" in lines[mode + 3]
    assert "+ waits" not in lines[mode]


def test_stream_dry_run_is_a_summary_unless_all_messages(plan_dir, capsys):
    assert main(["stream", str(plan_dir), "--dry-run", "--arm"]) == 0
    summary = capsys.readouterr().out.splitlines()
    assert main(["stream", str(plan_dir), "--dry-run", "--arm", "--all-messages"]) == 0
    every = capsys.readouterr().out.splitlines()
    setpoints = [line for line in every if "SET_POSITION_TARGET_LOCAL_NED" in line]
    assert len(setpoints) > 100 and len(summary) < 25
    shown = [line for line in summary if "SET_POSITION_TARGET_LOCAL_NED" in line]
    assert shown[0] == setpoints[0] and shown[-1] == setpoints[-1]     # the first and last setpoints
    counted = sum(int(line.split()[1]) for line in summary if line.lstrip().startswith("...") and "setpoint" in line)
    assert counted + len(shown) == len(setpoints)                       # every setpoint shown or counted
    for kind in ("set_mode", "arm", "wait_ack"):                        # the handshake, all of it
        assert [line for line in summary if f" {kind} " in line] == [line for line in every if f" {kind} " in line]
    assert "--all-messages lists them" in "\n".join(summary) and summary[-1] == every[-1]
    assert main(["stream", str(plan_dir), "--all-messages"]) == 2
    assert "--all-messages = True: only used with --dry-run" in capsys.readouterr().err


def test_stream_command_on_loopback(tmp_path, capsys, pymavlink_defaults):  # noqa: F811
    rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]).save(tmp_path / "t.json")
    port = free_udp_port()
    rx = Receiver(port, Peer(px4=True))
    rx.start()
    try:
        rc = main(["stream", str(tmp_path / "t.json"), "--scene", str(write_scene(tmp_path / "s.yaml")),
                   "--connect", f"udpout:127.0.0.1:{port}", "--preroll", "1.1",
                   "--start-delay", "0", "--hold", "0.2", "--wait-heartbeat", "2"])
    finally:
        rx.close()
    out = capsys.readouterr().out
    assert rc == 0 and "done: autopilot 1/1 after" in out and "acks set_mode accepted after" in out
    assert "OPEN LOOP" not in out
    start = float(re.search(r"trajectory started at ([0-9.]+) s", out).group(1))
    assert start >= 1.1                                     # never before the preroll, however fast PX4 answers
    kinds = [m.get_type() for _, m in rx.received]
    # 55 preroll + 76 trajectory + 10 hold, and the first setpoint held at 50 Hz while the OFFBOARD ACK was awaited
    # (none when it came before the next setpoint was due; on a busy machine, as long as the ACK took)
    waited = math.ceil((start - 1.1) * 50 + 1e-6) + 1
    assert 55 + 76 + 10 <= kinds.count("SET_POSITION_TARGET_LOCAL_NED") <= 55 + 76 + 10 + waited
    assert kinds.count("COMMAND_LONG") == 1


def test_stream_command_refused_offboard_exits_1(tmp_path, capsys, pymavlink_defaults):  # noqa: F811
    from pymavlink.dialects.v20 import common as m

    rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]).save(tmp_path / "t.json")
    port = free_udp_port()
    rx = Receiver(port, Peer(px4=True, results={176: m.MAV_RESULT_DENIED}))
    rx.start()
    try:
        rc = main(["stream", str(tmp_path / "t.json"), "--scene", str(write_scene(tmp_path / "s.yaml")),
                   "--connect", f"udpout:127.0.0.1:{port}", "--preroll", "1.1",
                   "--hold", "0.1", "--wait-heartbeat", "2", "--arm"])
    finally:
        rx.close()
    assert rc == 1 and "PX4 refused the OFFBOARD mode switch" in capsys.readouterr().err
    assert [msg.command for _, msg in rx.received if msg.get_type() == "COMMAND_LONG"] == [176]  # never armed


def test_stream_command_without_autopilot(tmp_path, capsys):
    rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]).save(tmp_path / "t.json")
    port = free_udp_port()
    assert main(["stream", str(tmp_path / "t.json"), "--scene", str(write_scene(tmp_path / "s.yaml")),
                 "--connect", f"udpout:127.0.0.1:{port}",
                 "--wait-heartbeat", "0.3"]) == 1   # a stream that ran and failed: 1 (bad input: 2)
    assert f"no HEARTBEAT from the autopilot (system 1) on 'udpout:127.0.0.1:{port}' within 0.3 s" in \
        capsys.readouterr().err


def test_export_takes_the_plans_vehicle(tmp_path, capsys):
    """An output folder planned for intel-aero is checked against intel-aero's limits, not px4-default's."""
    import json

    from optplan.cli import main
    from tests.common import SCENES

    out = tmp_path / "plan"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), "--vehicle", "intel-aero",
                 "--no-plot"]) == 0
    assert json.loads((out / "summary.json").read_text())["vehicle"] == "intel-aero"
    assert main(["export", str(out), "--out", str(tmp_path / "sp.csv")]) == 0
    # a real output folder names its scene (summary.json "scene_file"): the mission's legs are checked against it
    assert main(["export", str(out), "--out", str(tmp_path / "m.plan"), "--home", "47.3977,8.5456,488",
                 "--end", "land"]) == 0
    assert "checked against the scene 'paper-2d'" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    summary["vehicle"] = "my-drone"
    (out / "summary.json").write_text(json.dumps(summary))
    assert main(["export", str(out), "--out", str(tmp_path / "sp2.csv")]) == 2
    assert main(["export", str(out), "--out", str(tmp_path / "sp3.csv"), "--vehicle", "intel-aero"]) == 0
