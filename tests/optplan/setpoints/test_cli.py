import json

import numpy as np
import pytest

from optplan.cli import main
from optplan.setpoints import read_tlog
from tests.optplan.setpoints.helpers import dogleg, free_udp_port, line, rest_to_rest
from tests.optplan.setpoints.test_stream import Receiver, pymavlink_defaults  # noqa: F401 (fixture)


@pytest.fixture
def plan_dir(tmp_path):
    """An `optplan plan`-like output folder holding a trajectory.json."""
    folder = tmp_path / "run"
    folder.mkdir()
    dogleg().save(folder / "trajectory.json")
    return folder


@pytest.mark.parametrize("fmt", ["csv", "json", "tlog", "plan", "wpl"])
def test_export_every_format(plan_dir, tmp_path, fmt, capsys):
    out = tmp_path / "out" / f"sp.{fmt}"
    rc = main(["export", str(plan_dir), "--format", fmt, "--out", str(out), "--rate", "20",
               "--home", "47.3977,8.5456,488", "--yaw", "look-at", "--look-at", "10,-5,2"])
    assert rc == 0 and out.is_file() and "wrote" in capsys.readouterr().out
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
    assert main(["export", str(plan_dir / "trajectory.json"), "--out", str(out), "--vehicle", "intel-aero"]) == 0
    assert json.loads(out.read_text())["rate_hz"] == 50.0


@pytest.mark.parametrize(("extra", "message"), [
    (["--format", "plan"], "--home"),
    (["--format", "csv", "--rate", "-1"], "--rate"),
    (["--format", "csv", "--look-at", "1,2"], "--look-at"),
    (["--format", "csv", "--yaw", "look-at"], "target"),
    (["--format", "csv", "--vehicle", "no-such-drone"], "vehicle"),
    (["--format", "plan", "--home", "47,8"], "three numbers"),
])
def test_export_errors(plan_dir, tmp_path, extra, message, capsys):
    out = tmp_path / "x.out"
    assert main(["export", str(plan_dir), "--out", str(out), *extra]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_export_missing_trajectory_and_limits(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--out", str(tmp_path / "a.csv")]) == 2
    assert "no trajectory.json" in capsys.readouterr().err
    line(0.8).save(tmp_path / "fast.json")
    assert main(["export", str(tmp_path / "fast.json"), "--out", str(tmp_path / "a.csv")]) == 2
    assert "exceeds the vehicle limit" in capsys.readouterr().err
    assert not (tmp_path / "a.csv").exists()


def test_stream_dry_run(plan_dir, capsys):
    assert main(["stream", str(plan_dir), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "set_mode" in out and "command : 176" in out and "command : 400" not in out and "nothing sent" in out
    assert main(["stream", str(plan_dir), "--dry-run", "--arm"]) == 0
    out = capsys.readouterr().out
    assert out.index("command : 176") < out.index("command : 400")


def test_stream_command_on_loopback(tmp_path, capsys, pymavlink_defaults):  # noqa: F811
    rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]).save(tmp_path / "t.json")
    port = free_udp_port()
    rx = Receiver(port)
    rx.start()
    try:
        rc = main(["stream", str(tmp_path / "t.json"), "--connect", f"udpout:127.0.0.1:{port}", "--preroll", "1.1",
                   "--start-delay", "0", "--hold", "0.2"])
    finally:
        rx.close()
    assert rc == 0 and "done:" in capsys.readouterr().out
    kinds = [m.get_type() for _, m in rx.received]
    assert kinds.count("SET_POSITION_TARGET_LOCAL_NED") == 55 + 76 + 10 and kinds.count("COMMAND_LONG") == 1


def test_export_takes_the_plans_vehicle(tmp_path):
    """An output folder planned for intel-aero is checked against intel-aero's limits, not px4-default's."""
    import json

    from optplan.cli import main
    from tests.common import SCENES

    out = tmp_path / "plan"
    assert main(["plan", str(SCENES / "paper-2d.yaml"), "--out", str(out), "--vehicle", "intel-aero",
                 "--no-plot"]) == 0
    assert json.loads((out / "summary.json").read_text())["vehicle"] == "intel-aero"
    assert main(["export", str(out), "--out", str(tmp_path / "sp.csv")]) == 0
    summary = json.loads((out / "summary.json").read_text())
    summary["vehicle"] = "my-drone"
    (out / "summary.json").write_text(json.dumps(summary))
    assert main(["export", str(out), "--out", str(tmp_path / "sp2.csv")]) == 2
    assert main(["export", str(out), "--out", str(tmp_path / "sp3.csv"), "--vehicle", "intel-aero"]) == 0
