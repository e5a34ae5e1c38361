"""The MAVLink messages and the .tlog writer (optplan/setpoints/tlog.py); its read-back is in test_writers.py."""

import numpy as np
import pytest

from optplan.setpoints import MavlinkIds, read_tlog, sample_setpoints, write_tlog
from optplan.setpoints.tlog import NedTrack, PacketSink, arm_command, encode_setpoint, packer, set_mode_offboard
from tests.optplan.setpoints.helpers import line


@pytest.fixture
def setpoints():
    return sample_setpoints(line(), 20.0)


def test_tlog_carries_the_ids(setpoints, tmp_path):
    path = write_tlog(setpoints, tmp_path / "ids.tlog", start_time_s=0.0, ids=MavlinkIds(3, 2, 250, 191))
    msgs = [m for _, m in read_tlog(path)]
    assert len(msgs) == len(setpoints)
    assert {(m.target_system, m.target_component, m.get_srcSystem(), m.get_srcComponent()) for m in msgs} == {
        (3, 2, 250, 191)}


def test_held_state_is_at_rest(setpoints):
    track = NedTrack.of(setpoints)
    k = len(setpoints) // 2
    p, v, a, yaw, yaw_rate = track.state(k, hold=True)
    assert np.all(v == 0) and np.all(a == 0) and yaw_rate == 0.0
    assert np.array_equal(p, track.position[k]) and yaw == track.yaw[k]
    moving = track.state(k)
    assert np.linalg.norm(moving[1]) > 0.1 and np.array_equal(moving[1], track.velocity[k])


def test_messages_pack_as_mavlink2(setpoints):
    sink = PacketSink()
    mav = packer(sink, MavlinkIds())
    mode, arm = set_mode_offboard(mav, (1, 1)), arm_command(mav, (1, 1))
    assert (mode.command, mode.param1, mode.param2) == (176, 1.0, 6.0)
    assert (arm.command, arm.param1) == (400, 1.0)
    msg = encode_setpoint(mav, 2 ** 32 + 5, (1, 1), NedTrack.of(setpoints).state(0))
    assert msg.time_boot_ms == 5 and msg.type_mask == 0 and msg.coordinate_frame == 1   # wraps like PX4's ms
    mav.send(msg)
    assert sink.chunks[-1][0] == 0xFD   # MAVLink 2 start byte
