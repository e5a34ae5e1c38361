"""What ``optplan stream`` refuses before it sends anything (issue 28, items 7-9): every numeric option and stream
setting bounded, every malformed connection string, a survey folder's ``photos.csv`` checked row by row and a
survey folder without it. Each refusal is an exit status 2 naming the option (or file, row and column) and the
value, before the setpoints are even loaded where the option alone decides."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import random

import numpy as np
import pytest

from optplan.cli import build_parser, main
from optplan.errors import InputError
from optplan.setpoints import CameraPlan, StreamSettings, plan_stream, sample_setpoints
from optplan.setpoints.stream_settings import MAX_HELD_SETPOINTS, SETTING_BOUNDS
from tests.optplan.setpoints.helpers import open_scene, rest_to_rest

RATE = 50.0


def _stream_options() -> dict[str, argparse.Action]:
    """Every option of ``optplan stream --help`` that takes a number, by name."""
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices["stream"]
    return {a.option_strings[-1]: a for a in sub._actions if a.type in (int, float)}


# option: (lowest accepted, highest accepted, whether the lowest is itself refused)
BOUNDS = {
    "--preroll": (1.0, 60.0, True), "--start-delay": (0.0, 60.0, False), "--hold": (0.0, 600.0, False),
    "--wait-heartbeat": (0.0, 600.0, False), "--ack-timeout": (0.0, 60.0, True),
    "--max-start-distance": (0.0, 100.0, True), "--position-timeout": (0.0, 60.0, True),
    "--takeoff-speed": (0.0, 5.0, True), "--target-system": (0, 255, False), "--target-component": (0, 255, False),
    "--rate": (2.0, 1000.0, True),
}
HOSTILE = ["nan", "inf", "-inf", "1e9", "-1e9", "1e308", "-1", "1e400", "abc", "", "1,2", "0x10", "--", "1e-400j"]


@pytest.fixture
def traj(tmp_path):
    rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]).save(tmp_path / "t.json")
    return ["stream", str(tmp_path / "t.json"), "--scene", open_scene(tmp_path), "--dry-run"]


@pytest.fixture
def loads(monkeypatch):
    """The calls that load and check the setpoints: a refusal "at once" comes before any of them."""
    import optplan.cli.stream_cmd as stream_cmd

    calls = []
    real = stream_cmd.checked_setpoints
    monkeypatch.setattr(stream_cmd, "checked_setpoints", lambda args: calls.append(args) or real(args))
    return calls


def test_every_numeric_option_is_bounded():
    """The table of this file covers every number ``optplan stream --help`` takes (a new one must be added)."""
    assert set(_stream_options()) - {"--fixed-yaw", "--baud"} == set(BOUNDS)


def _run(argv: list[str]) -> int:
    """``optplan ARGV``'s exit status (argparse's own refusals exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as e:
        return e.code


def _names(value: str, err: str) -> bool:
    """The message names the value: argparse's "invalid" for what is not a number, else the number."""
    if "invalid" in err:
        return True
    try:
        number = float(value)
    except ValueError:    # "--": argparse hands [] on, refused as a missing value
        return "expected one argument, got '--'" in err
    return f"= {number!r}" in err or (number.is_integer() and f"= {int(number)}:" in err)


@pytest.mark.parametrize("option", sorted(BOUNDS))
def test_hostile_values_exit_2_naming_the_option(traj, loads, capsys, option):
    """Zero, negative, NaN, inf, 1e9, strings and just outside each bound: exit 2 at once, the option and the value
    named (argparse's own message for what is not a number)."""
    low, high, low_refused = BOUNDS[option]
    values = [*HOSTILE, repr(high * 1.000001 + 1e-9), repr(high + 1)]
    if low_refused:
        values += [repr(low), repr(low - 1e-9)]
    else:
        values += [repr(low - 1)]
    if option == "--rate":
        values = [v for v in values if v not in ("1,2",)]
    for value in values:
        if value in ("-1", "-1e9", "-inf") and not low_refused and low < 0:
            continue
        loads.clear()
        assert _run([*traj, f"{option}={value}"]) == 2, (option, value)
        err = capsys.readouterr().err
        assert option in err and _names(value, err), (option, value, err)
        assert "internal error" not in err and "Traceback" not in err
        if option != "--rate":
            assert loads == [], (option, value)   # refused before the setpoints were loaded


@pytest.mark.parametrize("option", sorted(BOUNDS))
def test_the_bounds_themselves_are_accepted(traj, capsys, option):
    low, high, low_refused = BOUNDS[option]
    cast = int if option.startswith("--target") else float
    values = [high] + ([low + (2.0 if option == "--rate" else 1e-6)] if low_refused else [low])
    for value in values:
        extra = ["--hold", "0"] if option in ("--preroll", "--start-delay") else []
        if option == "--rate":
            extra = ["--hold", "10", "--preroll", "10", "--start-delay", "10"]
        assert main([*traj, *extra, option, repr(cast(value))]) == 0, (option, value, capsys.readouterr().err)
    capsys.readouterr()


def test_the_longest_holds_plan_in_bounded_work(traj, capsys):
    """Every longest time at 50 Hz plans (36,000 held setpoints); at 1000 Hz the same is refused by count,
    naming the options, before any is planned."""
    assert main([*traj, "--preroll", "60", "--start-delay", "60", "--hold", "600"]) == 0
    assert "messages over 721.50 s" in capsys.readouterr().out   # 720 s held, the 1.5 s trajectory
    assert main([*traj, "--preroll", "60", "--start-delay", "60", "--hold", "600", "--rate", "1000"]) == 2
    err = capsys.readouterr().err
    assert "--preroll + --start-delay + --hold = 720" in err and f"more than {MAX_HELD_SETPOINTS}" in err


def test_fixed_yaw_extremes_do_not_break_the_stream(traj, capsys):
    """--fixed-yaw is an angle: any finite value is a heading (wrapped), NaN and inf are refused."""
    for value, rc in (("1e9", 0), ("-1e300", 0), ("nan", 2), ("inf", 2), ("abc", 2)):
        assert _run([*traj, "--yaw", "fixed", f"--fixed-yaw={value}"]) == rc, value
        err = capsys.readouterr().err
        assert "internal error" not in err and (rc == 0 or "--fixed-yaw" in err)


# ------------------------------------------------------------------------------------------------ the settings

@pytest.mark.parametrize("field", sorted(SETTING_BOUNDS))
def test_settings_refuse_hostile_values(field):
    """The frozen settings refuse, at construction, every value outside their documented bounds, of any type."""
    bound = SETTING_BOUNDS[field]
    rng = random.Random(field)
    bad = [math.nan, math.inf, -math.inf, 1e9, -1e9, bound.high * (1 + 1e-9) + 1e-12, bound.low - 1e-6, 10 ** 400,
           "1", "abc", None, [1.0], True, False, complex(1, 1), np.array([1.0, 2.0])]
    bad += [rng.uniform(bound.high, 1e6) + 1e-6 for _ in range(20)] + [-rng.uniform(1e-6, 1e6) for _ in range(20)]
    if bound.low_open:
        bad.append(bound.low)
    for value in bad:
        with pytest.raises(InputError, match=f"stream settings: {field} = "):
            StreamSettings(**{field: value})
    for value in [bound.high, bound.low + (1e-6 if bound.low_open else 0.0),
                  *(rng.uniform(bound.low + 1e-6, bound.high) for _ in range(20)), np.float64(bound.high)]:
        assert getattr(StreamSettings(**{field: value}), field) == value


def test_settings_refuse_non_boolean_switches_and_bad_bauds():
    for key in ("arm", "takeoff"):
        for value in ("no", 0, 1, None, "True"):
            with pytest.raises(InputError, match=f"{key} = .*True or False"):
                StreamSettings(**{key: value})
    for baud in (0, -57600, 57601, 57600.0, "57600", True, 10 ** 12, None):
        with pytest.raises(InputError, match="baud = .*one of 9600"):
            StreamSettings(baud=baud)
    assert StreamSettings().baud == 57600 and StreamSettings(baud=115200).baud == 115200


def test_a_library_plan_is_bounded_too():
    """plan_stream refuses more held setpoints than MAX_HELD_SETPOINTS (1000 Hz, every longest time)."""
    fast = sample_setpoints(rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]), 1000.0)
    with pytest.raises(InputError, match="setpoints held at 1000 Hz"):
        plan_stream(fast, StreamSettings(preroll_s=60, start_delay_s=60, hold_s=600))


def test_stream_command_defaults_are_still_the_settings():
    from optplan.cli.stream_cmd import _settings

    args = build_parser().parse_args(["stream", "x.json"])
    assert _settings(args) == StreamSettings()
    dry = build_parser().parse_args(["stream", "x.json", "--dry-run", "--connect", "/dev/ttyUSB0", "--baud", "115200"])
    assert _settings(dry) == StreamSettings(wait_heartbeat_s=0.0, baud=115200)
    assert [f.name for f in dataclasses.fields(StreamSettings)][-1] == "baud"


# --------------------------------------------------------------------------------------------- connection strings

MALFORMED = [
    "udpin:0.0.0.0:99999", "udpin:0.0.0.0:0", "udpin:0.0.0.0:-1", "udpin:0.0.0.0:", "udpin::14540", "udpin:14540",
    "udpout:127.0.0.1:65536", "udpout:127.0.0.1:1e3", "udpout:127.0.0.1:14580x", "udpout:999.1.1.1:14580",
    "udpout:[::1]:14580", "udpout:::1:14580", "udpout:exa mple.com:14580", "udpout:-bad-.com:14580",
    "udp:127.0.0.1:14550", "127.0.0.1:14550", "tcp:localhost", "tcp:localhost:", "serial:/dev/ttyACM0",
    "foo.tlog", "flight.bin", "csv:log.csv", "ws:localhost:80", "wsserver:0.0.0.0:80", "mcast:", "", " ",
    "udpin:0.0.0.0:14540 ", "udpin:0.0.0.0:14540\n", "/dev/ttyACM0,57600", "ttyACM0", "COM3",
    "udpin:0.0.0.0:１４５４０",
    "x" * 5000, "udpout:" + "a" * 300 + ":14580",
]


@pytest.mark.parametrize("connect", MALFORMED, ids=lambda c: repr(c)[:40])
def test_malformed_connection_strings_exit_2(traj, loads, capsys, connect):
    assert main([*traj, f"--connect={connect}"]) == 2
    err = capsys.readouterr().err
    assert "--connect" in err and "internal error" not in err and loads == []


def test_random_connection_strings_never_crash(traj, capsys):
    """Seeded random strings of the characters connection strings are made of: exit 0 (accepted) or 2, never an
    internal error; every accepted one is a scheme of NETWORK_SCHEMES or a path."""
    from optplan.setpoints.link import NETWORK_SCHEMES, parse_connection

    rng = random.Random(28)
    alphabet = "udpintcoa:0123456789./-[]x ,\t"
    for _ in range(300):
        text = rng.choice(["", *[s + ":" for s in NETWORK_SCHEMES]]) + "".join(
            rng.choice(alphabet) for _ in range(rng.randint(0, 24)))
        try:
            spec = parse_connection(text)
        except InputError as e:
            assert e.key == "connection" and e.value == text
            continue
        assert spec.scheme in NETWORK_SCHEMES and 1 <= spec.port <= 65535 or spec.serial and text.startswith("/")


@pytest.mark.parametrize("connect", ["udpin:0.0.0.0:14540", "udpout:127.0.0.1:14580", "tcp:localhost:5760",
                                     "tcpin:0.0.0.0:5760", "udpout:px4.local:14580"])
def test_good_connection_strings_are_accepted(traj, capsys, connect):
    assert main([*traj, "--connect", connect]) == 0
    assert f"to {connect}" in capsys.readouterr().out


def test_a_port_in_use_and_a_host_that_does_not_resolve_exit_2(tmp_path, capsys):
    """Opening fails: exit 2 with the reason, nothing sent (before: an internal error for port 99999)."""
    import socket

    rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]).save(tmp_path / "t.json")
    args = ["stream", str(tmp_path / "t.json"), "--scene", open_scene(tmp_path), "--wait-heartbeat", "0.2"]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as held:
        held.bind(("127.0.0.1", 0))
        port = held.getsockname()[1]
        assert main([*args, "--connect", f"udpin:127.0.0.1:{port}"]) == 2
    assert "cannot be opened" in capsys.readouterr().err
    assert main([*args, "--connect", "udpout:no-such-host.invalid:14580"]) == 2
    assert "cannot look up the host 'no-such-host.invalid'" in capsys.readouterr().err


# -------------------------------------------------------------------------------------------- a survey's photos

@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """An `optplan plan` output folder (planned once for the module) on the open scene."""
    base = tmp_path_factory.mktemp("planned")
    scene = open_scene(base)
    assert main(["plan", scene, "--out", str(base / "plan"), "--no-plot"]) == 0
    return base / "plan"


@pytest.fixture
def survey_dir(planned, tmp_path):
    """The planned folder made survey-like: a ``survey`` key in its summary and a photos.csv of three photos on the
    trajectory (pitch 0, 0, then -30), at a quarter, half and three quarters of it."""
    import shutil

    from optplan.setpoints import read_setpoints_csv

    folder = tmp_path / "survey"
    shutil.copytree(planned, folder)
    summary = json.loads((folder / "summary.json").read_text())
    summary["survey"] = {"status": "ok", "pitches_deg": [0, -30], "photos": 3}
    (folder / "summary.json").write_text(json.dumps(summary))
    sp = read_setpoints_csv(folder / "setpoints.csv")
    rows = [[t, *(float(np.interp(t, sp.t, sp.position[:, i])) for i in range(3)), 0.0, p]
            for t, p in ((0.25 * sp.duration, 0.0), (0.5 * sp.duration, 0.0), (0.75 * sp.duration, -30.0))]
    _write_photos(folder, rows)
    return folder


def _span(folder) -> tuple[float, int]:
    """The duration of the folder's setpoints, and how many there are."""
    from optplan.setpoints import read_setpoints_csv

    sp = read_setpoints_csv(folder / "setpoints.csv")
    return sp.duration, len(sp)


def _write_photos(folder, rows, header=("t", "x", "y", "z", "yaw", "pitch")):
    with open(folder / "photos.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)


def _rows(folder):
    with open(folder / "photos.csv", newline="") as fh:
        return list(csv.reader(fh))[1:]


def test_a_good_survey_streams_its_photos(survey_dir, capsys):
    assert main(["stream", str(survey_dir), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "survey: 3 photos (digicam)" in out and "-30 deg" in out


@pytest.mark.parametrize("row, column, value, words", [
    (0, 5, "720", "outside the gimbal's -90..30 degrees"), (1, 5, "-91", "outside the gimbal's"),
    (2, 5, "30.5", "outside the gimbal's"), (0, 5, "nan", "finite number"), (2, 5, "inf", "finite number"),
    (1, 5, "down", "finite number"), (0, 0, "-1", "outside the setpoints' span"),
    (2, 0, "1e3", "outside the setpoints' span"), (2, 0, "{end}", "outside the setpoints' span"),
    (1, 0, "{first}", "photo times must increase"), (1, 0, "0.0", "photo times must increase"),
    (0, 1, "nan", "finite number"), (0, 3, "1e400", "finite number"),
    (1, 2, "5", "not of this flight"), (2, 4, "inf", "finite number"), (0, 0, "", "finite number"),
])
def test_photos_are_checked_row_by_row(survey_dir, capsys, row, column, value, words):
    """A hand-edited photos.csv: exit 2 naming the file, the row, the column and the value (a pitch of 720 was
    streamed as is)."""
    rows = _rows(survey_dir)
    rows[row][column] = value.format(end=_span(survey_dir)[0] + 0.01, first=rows[0][0])
    _write_photos(survey_dir, rows)
    assert main(["stream", str(survey_dir), "--dry-run"]) == 2
    err = capsys.readouterr().err
    name = ("t", "x", "y", "z", "yaw", "pitch")[column]
    assert "photos.csv" in err and f"row {row + 1}" in err and words in err, err
    assert name in err.split("photos.csv: ")[1].split(" = ")[0] or "x,y,z" in err


def test_random_hostile_photos_never_stream(survey_dir, capsys):
    """Seeded random corruptions of a good photos.csv (a value replaced by a hostile one): each is refused with
    exit 2 and a row named, or, when the new value happens to be valid, streamed."""
    rng = random.Random(9)
    good = _rows(survey_dir)
    duration = _span(survey_dir)[0]
    hostile = ["720", "-720", "1e9", "-1e9", "nan", "inf", "", "x", "1e-300", "0", "31", "-90.0001",
               repr(duration + 1e-3)]
    for _ in range(40):
        rows = [list(r) for r in good]
        k, c = rng.randrange(3), rng.randrange(6)
        rows[k][c] = rng.choice(hostile)
        _write_photos(survey_dir, rows)
        rc = main(["stream", str(survey_dir), "--dry-run"])
        err = capsys.readouterr().err
        assert rc in (0, 2) and "internal error" not in err
        assert rc == 0 or f"row {k + 1}" in err, (rows, err)
        if rc == 0:   # then every value is valid: the pitch within the gimbal's range, the time within the span
            assert all(-90 <= float(r[5]) <= 30 and 0 <= float(r[0]) <= duration for r in rows)


@pytest.mark.parametrize("content, words", [
    ("t,x,y,z,yaw\n1,0,0,1,0\n", "<header>"), ("", "<header>"), ("t,x,y,z,yaw,pitch\n", "<rows> = 0"),
    ("t,x,y,z,yaw,pitch\n1,0,0,1,0\n", "expected 6 values"), ("\x00\xff\xfe", "cannot be read"),
    ("t,x,y,z,yaw,pitch\n" + "1,0,0,1,0,0\n" * 2000, "photos (one a setpoint at most)"),
])
def test_malformed_photo_files(survey_dir, capsys, content, words):
    assert _span(survey_dir)[1] < 2000
    (survey_dir / "photos.csv").write_bytes(content.encode("latin-1"))
    assert main(["stream", str(survey_dir), "--dry-run"]) == 2
    assert words in capsys.readouterr().err


def test_photos_that_are_not_a_regular_file(survey_dir, capsys):
    import os

    (survey_dir / "photos.csv").unlink()
    os.mkfifo(survey_dir / "photos.csv")
    assert main(["stream", str(survey_dir), "--dry-run"]) == 2
    assert "is not a regular file" in capsys.readouterr().err
    (survey_dir / "photos.csv").unlink()
    (survey_dir / "photos.csv").symlink_to("/dev/zero")
    assert main(["stream", str(survey_dir), "--dry-run"]) == 2
    assert "is not a regular file" in capsys.readouterr().err


def test_a_survey_without_photos_is_refused_unless_camera_none(survey_dir, capsys):
    """A survey folder without photos.csv used to stream with no camera trigger and say nothing."""
    (survey_dir / "photos.csv").unlink()
    assert main(["stream", str(survey_dir), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "photos.csv" in err and "missing in a survey folder" in err and "--camera-command none" in err
    assert main(["stream", str(survey_dir), "--dry-run", "--camera-command", "none"]) == 0
    assert "no camera commands (--camera-command none): no photo will be taken" in capsys.readouterr().out


def test_a_plan_folder_without_photos_streams_as_before(survey_dir, capsys):
    """A plain plan folder (no ``survey`` key) has no camera, and needs none."""
    summary = json.loads((survey_dir / "summary.json").read_text())
    del summary["survey"]
    (survey_dir / "summary.json").write_text(json.dumps(summary))
    (survey_dir / "photos.csv").unlink()
    assert main(["stream", str(survey_dir), "--dry-run"]) == 0
    assert "survey:" not in capsys.readouterr().out


@pytest.mark.parametrize("pitch", [720.0, -90.5, 30.1, math.nan, math.inf])
def test_a_camera_plan_refuses_a_gimbal_pitch_out_of_range(pitch):
    with pytest.raises(InputError, match="pitch"):
        CameraPlan([1.0, 2.0], [0.0, pitch])
    with pytest.raises(InputError, match="numbers"):
        CameraPlan(["a"], [0.0])
    assert CameraPlan([1.0, 2.0], [-90.0, 30.0]).gimbal() == [(0.0, -90.0, 0.0), (1.5, 30.0, 0.0)]
    assert CameraPlan([1.0, 2.0], [0.0, 0.0], gimbal_yaw_deg=[10.0, -10.0]).gimbal() == [(0.0, 0.0, 10.0),
                                                                                          (1.5, 0.0, -10.0)]
    with pytest.raises(InputError, match="gimbal_yaw_deg"):
        CameraPlan([1.0, 2.0], [0.0, 0.0], gimbal_yaw_deg=[0.0, 200.0])


# ------------------------------------------------------------------------------------- what the autopilot says

@pytest.mark.parametrize("position", [(math.nan, 0.0, -1.0), (0.0, math.inf, -1.0), (0.0, 0.0, -math.inf),
                                      (math.nan, math.nan, math.nan)])
@pytest.mark.parametrize("takeoff", [False, True])
def test_a_position_that_is_not_one_is_refused(position, takeoff):
    """LOCAL_POSITION_NED with NaN or inf (no valid estimate): refused before OFFBOARD, with or without --takeoff
    (before, a NaN distance passed the hover check: NaN > 1 m is false)."""
    from optplan.setpoints import PreflightError
    from tests.optplan.setpoints.test_stream import Peer, simulate

    short = sample_setpoints(rest_to_rest([[0.0, 0.0, 1.0], [0.8, 0.6, 1.0]], [2.0]), RATE)
    settings = StreamSettings(preroll_s=1.1, start_delay_s=0.1, hold_s=0.1, wait_heartbeat_s=2.0,
                              position_timeout_s=0.4, takeoff=takeoff, arm=takeoff)
    err, sim, _ = simulate(short, settings, Peer(px4=True, position=position))
    assert isinstance(err, PreflightError) and "is not a position" in str(err)
    assert [m for _, m in sim.received if m.get_type() in ("COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED")] == []


@pytest.mark.parametrize("distance", [100.5, 1e4, 1e9, 1e30])
def test_a_takeoff_from_far_away_is_refused(distance):
    """--takeoff from a position farther than 100 m (a wrong EKF origin, or a hostile autopilot): refused before
    OFFBOARD and before a ramp of days is planned."""
    from optplan.setpoints import PreflightError
    from optplan.setpoints.preflight import MAX_TAKEOFF_DISTANCE_M
    from tests.optplan.setpoints.test_stream import Peer, simulate

    short = sample_setpoints(rest_to_rest([[0.0, 0.0, 1.0], [0.8, 0.6, 1.0]], [2.0]), RATE)
    settings = StreamSettings(preroll_s=1.1, start_delay_s=0.1, hold_s=0.1, wait_heartbeat_s=2.0,
                              position_timeout_s=0.4, takeoff=True, arm=True)
    err, sim, _ = simulate(short, settings, Peer(px4=True, position=(distance, 0.0, -1.0)))
    assert isinstance(err, PreflightError) and f"more than {MAX_TAKEOFF_DISTANCE_M:g} m for a --takeoff" in str(err)
    assert [m for _, m in sim.received if m.get_type() == "COMMAND_LONG"] == []
    report, _, _ = simulate(short, settings, Peer(px4=True, position=(50.0, 0.0, -1.0)))
    assert not isinstance(report, Exception) and report.preflight.takeoff    # 50 m: flown
