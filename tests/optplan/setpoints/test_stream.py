import os
import threading
import time

import numpy as np
import pytest

from optplan.errors import InputError
from optplan.setpoints import (
    SetpointLimitError,
    StreamSettings,
    enu_to_ned,
    plan_stream,
    sample_setpoints,
    stream_setpoints,
    yaw_enu_to_ned,
)
from tests.optplan.setpoints.helpers import free_udp_port, line, rest_to_rest

RATE = 50.0
SETTINGS = dict(preroll_s=1.2, start_delay_s=0.2, hold_s=0.3)


@pytest.fixture
def short():
    """A 2 s, 1 m move: well inside the px4-default limits."""
    return sample_setpoints(rest_to_rest([[0.0, 0.0, 1.0], [0.8, 0.6, 1.0]], [2.0]), RATE)


@pytest.fixture
def pymavlink_defaults():
    """pymavlink switches its process-wide default to MAVLink 2 when it receives a v2 frame: restore it."""
    from pymavlink import mavutil

    had, dialect = "MAVLINK20" in os.environ, mavutil.current_dialect
    yield
    if not had:
        os.environ.pop("MAVLINK20", None)
        mavutil.set_dialect(dialect)


class Receiver(threading.Thread):
    """A pymavlink peer on loopback that records every message with its arrival time."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        from pymavlink import mavutil

        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
        self.received: list[tuple[float, object]] = []
        self.stop = threading.Event()

    def run(self):
        while not self.stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is not None and msg.get_type() != "BAD_DATA":
                self.received.append((time.monotonic(), msg))

    def close(self):
        self.stop.set()
        self.join(timeout=2.0)
        self.conn.close()


def test_stream_on_loopback(short, pymavlink_defaults):
    port = free_udp_port()
    rx = Receiver(port)
    rx.start()
    try:
        report = stream_setpoints(short, f"udpout:127.0.0.1:{port}", StreamSettings(arm=True, **SETTINGS))
        time.sleep(0.1)
    finally:
        rx.close()
    got = rx.received
    sps = [(t, m) for t, m in got if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    cmds = [(t, m) for t, m in got if m.get_type() == "COMMAND_LONG"]
    beats = [m for _, m in got if m.get_type() == "HEARTBEAT"]
    planned = plan_stream(short, StreamSettings(arm=True, **SETTINGS))
    n_planned = sum(e.kind == "setpoint" for e in planned)
    assert report.setpoints_sent == len(sps) == n_planned and not report.interrupted
    assert report.commands_sent == ("set_mode", "arm")
    # rate within 5 % (measured at the receiver and at the sender)
    arrival = np.array([t for t, _ in sps])
    measured = (len(arrival) - 1) / (arrival[-1] - arrival[0])
    assert abs(measured - RATE) / RATE < 0.05, measured
    assert abs(report.setpoint_rate_hz - RATE) / RATE < 0.05
    # heartbeat at 1 Hz from a ground station
    assert len(beats) == report.heartbeats_sent == int(planned[-1].time_s) + 1
    assert all(b.type == 6 for b in beats)
    # handshake: more than 1 s of setpoints, then OFFBOARD, then arm
    assert [m.command for _, m in cmds] == [176, 400]
    t_mode, mode = cmds[0]
    assert (mode.param1, mode.param2, mode.target_system, mode.target_component) == (1.0, 6.0, 1, 1)
    assert cmds[1][1].param1 == 1.0 and cmds[1][0] >= t_mode
    assert t_mode - arrival[0] > 1.0 and np.sum(arrival < t_mode) > RATE
    # contents: the trajectory part is the ENU setpoints converted to NED; the holds are at rest
    msgs = [m for _, m in sps]
    assert {m.type_mask for m in msgs} == {0} and {m.coordinate_frame for m in msgs} == {1}
    k0 = int(round((SETTINGS["preroll_s"] + SETTINGS["start_delay_s"]) * RATE))
    traj = msgs[k0:k0 + len(short)]
    np.testing.assert_allclose([[m.x, m.y, m.z] for m in traj], enu_to_ned(short.position), atol=1e-6)
    np.testing.assert_allclose([[m.vx, m.vy, m.vz] for m in traj], enu_to_ned(short.velocity), atol=1e-6)
    np.testing.assert_allclose([m.yaw for m in traj], yaw_enu_to_ned(short.yaw), atol=1e-6)
    for m in msgs[:k0] + msgs[k0 + len(short):]:
        assert (m.vx, m.vy, m.vz, m.afx, m.afy, m.afz, m.yaw_rate) == (0, 0, 0, 0, 0, 0, 0)
    assert [msgs[-1].x, msgs[-1].y, msgs[-1].z] == pytest.approx(enu_to_ned(short.position[-1]), abs=1e-6)


def test_arm_only_when_asked(short):
    kinds = [e.kind for e in plan_stream(short, StreamSettings(**SETTINGS))]
    assert "arm" not in kinds and kinds.count("set_mode") == 1
    events = plan_stream(short, StreamSettings(arm=True, **SETTINGS))
    kinds = [e.kind for e in events]
    assert kinds.index("set_mode") < kinds.index("arm")
    mode_at = events[kinds.index("set_mode")].time_s
    assert mode_at == SETTINGS["preroll_s"]
    assert sum(e.kind == "setpoint" and e.time_s < mode_at for e in events) > RATE  # > 1 s of setpoints first
    assert all(a.time_s <= b.time_s for a, b in zip(events, events[1:], strict=False))


class InterruptAfter:
    """A connection that takes ``n`` messages, then behaves as if Ctrl-C was pressed."""

    def __init__(self, n: int):
        self.n, self.written = n, []

    def write(self, buf):
        if len(self.written) == self.n:
            raise KeyboardInterrupt
        self.written.append(bytes(buf))


def test_ctrl_c_stops_cleanly(short):
    conn = InterruptAfter(5)
    report = stream_setpoints(short, conn, StreamSettings(**SETTINGS))
    assert report.interrupted and report.messages_sent == 5 == len(conn.written)
    assert report.commands_sent == ()


def test_stream_refuses_bad_input(short):
    with pytest.raises(InputError, match="preroll_s"):
        StreamSettings(preroll_s=1.0)
    with pytest.raises(InputError, match="target_system"):
        StreamSettings(target_system=300)
    slow = sample_setpoints(line(), 2.0)
    with pytest.raises(InputError, match="2 Hz"):
        stream_setpoints(slow, InterruptAfter(0))
    with pytest.raises(InputError, match="connection"):
        stream_setpoints(short, object())
    conn = InterruptAfter(100)
    with pytest.raises(SetpointLimitError):
        stream_setpoints(sample_setpoints(line(0.8), RATE), conn)
    assert conn.written == []  # nothing sent
