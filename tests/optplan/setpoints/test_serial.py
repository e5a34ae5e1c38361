"""``optplan stream --connect /dev/tty...`` (a Pixhawk on USB, a telemetry radio) on a pseudo-terminal pair: the
stream opens one end with pyserial at ``--baud``, a pymavlink peer on the other end answers like PX4 (heartbeat,
position, COMMAND_ACKs). Asserted: what crosses the link, in order, and how many; never wall-clock rates."""

from __future__ import annotations

import os
import time
import tty

import numpy as np
import pytest

from optplan.cli import main
from optplan.setpoints import StreamError, StreamSettings, enu_to_ned, plan_stream, sample_setpoints, stream_setpoints
from tests.optplan.setpoints.helpers import open_scene, rest_to_rest
from tests.optplan.setpoints.test_stream import Peer, Receiver, _in_order, _split, pymavlink_defaults  # noqa: F401

RATE = 50.0


class PtyPeer:
    """The far end of a pseudo-terminal as a pymavlink connection (a ``mavfile`` on the master descriptor)."""

    def __new__(cls, fd: int):
        from pymavlink import mavutil

        class _Peer(mavutil.mavfile):
            def recv(self, n=None):
                try:
                    return os.read(self.fd, n or 4096)
                except (BlockingIOError, OSError):    # nothing waiting; EIO once the stream's end is closed
                    return b""

            def write(self, buf):
                os.write(self.fd, bytes(buf))

            def close(self):
                if self.fd is not None:
                    os.close(self.fd)
                    self.fd = None

        os.set_blocking(fd, False)
        return _Peer(fd, "pty", source_system=1, source_component=1)


@pytest.fixture
def pty_pair():
    """(the device the stream opens, the peer's descriptor); both ends raw, closed afterwards."""
    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    name = os.ttyname(slave)
    yield name, master
    os.close(slave)
    os.close(master)


@pytest.fixture
def traj(tmp_path):
    rest_to_rest([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]], [1.5]).save(tmp_path / "t.json")
    return ["stream", str(tmp_path / "t.json"), "--scene", open_scene(tmp_path)]


def _peer(master: int, **peer) -> Receiver:
    """A PX4-like peer on the master end (on a copy of its descriptor, which it closes)."""
    rx = Receiver(peer=Peer(px4=True, **peer), conn=PtyPeer(os.dup(master)))
    rx.start()
    return rx


def test_the_stream_flies_over_a_serial_link(traj, pty_pair, capsys, pymavlink_defaults):  # noqa: F811
    """The command line on the pty at 57600 baud: heartbeat wait, pre-flight, OFFBOARD, its ACK, arm, its ACK,
    the trajectory, the hold; exit 0. Before pyserial was a dependency this failed with "No module named
    'serial'"."""
    device, master = pty_pair
    rx = _peer(master)
    try:
        rc = main([*traj, "--connect", device, "--baud", "57600", "--arm", "--wait-heartbeat", "5", "--preroll", "1.1",
                   "--start-delay", "0", "--hold", "0.1"])
        time.sleep(0.1)
    finally:
        rx.close()
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert f"on {device}" in out and "done: autopilot 1/1" in out and "acks set_mode accepted" in out
    assert "arm accepted" in out and "pre-flight: vehicle at NED (0.00, 0.00, -1.00) m" in out
    order = _in_order(rx.received).replace("H", "")
    assert order.count("M") == order.count("A") == 1 and order.index("M") < order.index("A")
    assert "?" not in order and order.index("M") > RATE    # more than 1 s of setpoints before OFFBOARD
    sps, cmds, beats = _split(rx.received)
    assert [c.command for _, c in cmds] == [176, 400] and beats
    last = sps[-1][1]
    assert [last.x, last.y, last.z] == pytest.approx(enu_to_ned([0.3, 0.0, 1.0]), abs=1e-6)


def test_the_report_counts_what_crossed_the_link(pty_pair, pymavlink_defaults):  # noqa: F811
    """Library path: every setpoint, command and heartbeat the report counts arrived at the far end, in order; the
    trajectory's setpoints are the samples converted to NED."""
    device, master = pty_pair
    short = sample_setpoints(rest_to_rest([[0.0, 0.0, 1.0], [0.4, 0.3, 1.0]], [2.0]), RATE)
    settings = StreamSettings(wait_heartbeat_s=5.0, preroll_s=1.1, start_delay_s=0.0, hold_s=0.1, baud=115200)
    rx = _peer(master, ack_delay_s=0.1)
    try:
        report = stream_setpoints(short, device, settings)
        time.sleep(0.1)
    finally:
        rx.close()
    sps, cmds, beats = _split(rx.received)
    assert report.acks == (("set_mode", "accepted"),) and not report.open_loop
    assert len(sps) == report.setpoints_sent and len(beats) == report.heartbeats_sent
    extra = round((report.trajectory_start_s - settings.preroll_s) * RATE)
    assert len(sps) == sum(e.kind == "setpoint" for e in plan_stream(short, settings)) + extra
    k0 = len(sps) - len(short) - round(settings.hold_s * RATE)
    np.testing.assert_allclose([[m.x, m.y, m.z] for _, m in sps[k0:k0 + len(short)]], enu_to_ned(short.position),
                               atol=1e-6)


def test_an_unplugged_device_stops_the_stream(pymavlink_defaults):  # noqa: F811
    """The far end goes away after the pre-flight check (the cable pulled): a StreamError naming the device, exit
    1, not a hang or an internal error."""
    from optplan.setpoints import StreamHooks

    master, slave = os.openpty()
    tty.setraw(slave)
    device = os.ttyname(slave)
    os.close(slave)
    short = sample_setpoints(rest_to_rest([[0.0, 0.0, 1.0], [0.4, 0.3, 1.0]], [2.0]), RATE)
    rx = _peer(master)
    os.close(master)                       # the peer's copy is the far end now
    settings = StreamSettings(wait_heartbeat_s=5.0, preroll_s=5.0, start_delay_s=0.0, hold_s=0.0)
    try:
        with pytest.raises(StreamError, match=f"on '{device}' failed|from '{device}' failed") as err:
            stream_setpoints(short, device, settings, hooks=StreamHooks(on_preflight=lambda check: rx.close()))
    finally:
        rx.close()
    assert err.value.exit_code == 1


def test_a_missing_device_exits_2(traj, capsys):
    assert main([*traj, "--connect", "/dev/ttyACM_no_such_device"]) == 2
    err = capsys.readouterr().err
    assert "--connect = '/dev/ttyACM_no_such_device': no such device" in err and "plugged in" in err


@pytest.mark.parametrize("kind", ["file", "folder", "fifo", "dev-null", "dev-zero", "executable"])
def test_what_is_not_a_serial_port_is_refused(traj, tmp_path, capsys, kind):
    """A regular file (pymavlink would replay it as a log), a folder, a FIFO, /dev/null, /dev/zero (character
    devices but not terminals), an executable (pymavlink would run it): exit 2, nothing sent."""
    path = {"file": tmp_path / "x.tlog", "folder": tmp_path, "fifo": tmp_path / "fifo", "dev-null": "/dev/null",
            "dev-zero": "/dev/zero", "executable": "/bin/true"}[kind]
    if kind == "file":
        path.write_bytes(b"\xfd" * 100)
    if kind == "fifo":
        os.mkfifo(path)
    assert main([*traj, "--connect", str(path), "--wait-heartbeat", "0.2"]) == 2
    err = capsys.readouterr().err
    assert "not a serial" in err and "internal error" not in err


@pytest.mark.parametrize("baud, words", [("12345", "one of 9600"), ("0", "one of 9600"), ("-57600", "one of 9600"),
                                         ("1e9", "invalid int"), ("abc", "invalid int"), ("9600", "lower the setpoint"),
                                         ("19200", "lower the setpoint"), ("nan", "invalid int")])
def test_hostile_baud_rates_exit_2(traj, pty_pair, capsys, baud, words):
    """Not a baud rate, or too slow for 50 Hz of setpoints (65 bytes each, 10 bits a byte, 80 % of the link)."""
    device, _ = pty_pair
    try:
        rc = main([*traj, "--connect", device, f"--baud={baud}", "--dry-run"])
    except SystemExit as e:      # argparse's refusal of what is not an integer
        rc = e.code
    assert rc == 2
    err = capsys.readouterr().err
    assert "--baud" in err and words in err


def test_baud_only_with_a_serial_device(traj, capsys):
    assert main([*traj, "--connect", "udpout:127.0.0.1:14580", "--baud", "115200", "--dry-run"]) == 2
    assert "--baud = 115200: only for a serial device" in capsys.readouterr().err


def test_a_dry_run_names_a_device_that_is_not_plugged_in(traj, capsys):
    assert main([*traj, "--connect", "/dev/ttyUSB_not_here", "--dry-run"]) == 0
    assert "note: /dev/ttyUSB_not_here is not there now" in capsys.readouterr().out
