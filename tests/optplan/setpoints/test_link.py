"""The offboard link's parts (optplan/setpoints/link.py) without a network: framing and what is read."""

import time

import pytest

from optplan.setpoints import StreamSettings
from optplan.setpoints.link import ACK_ACCEPTED, ACK_DENIED, ACK_NONE, Clock, FrameReader, Link


@pytest.fixture
def peer():
    from pymavlink.dialects.v20 import common as m

    return m, m.MAVLink(None, srcSystem=1, srcComponent=1)


def _beat(m, mav, armed=True):
    return mav.heartbeat_encode(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4,
                                m.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0, 0, m.MAV_STATE_ACTIVE).pack(mav)


def test_a_datagram_cut_short_does_not_eat_the_next(peer):
    m, mav = peer
    beat = _beat(m, mav)
    reader = FrameReader(datagrams=True)
    assert reader.feed(beat[:-4]) == [] and reader.rx == b""     # cannot complete in another datagram
    assert [msg.get_type() for msg in reader.feed(beat)] == ["HEARTBEAT"]


def test_a_bad_frame_in_a_datagram_gives_up_only_its_start(peer):
    m, mav = peer
    ack = mav.command_ack_encode(m.MAV_CMD_DO_SET_MODE, m.MAV_RESULT_ACCEPTED).pack(mav)
    bad = bytearray(_beat(m, mav))
    bad[-1] ^= 0xFF                                              # bad CRC
    got = FrameReader(datagrams=True).feed(bytes(bad) + b"\xfd\x00" + ack + b"\xfe\xff")
    assert [msg.get_type() for msg in got] == ["COMMAND_ACK"]


class Peer:
    """A connection whose reads are the given datagrams, one per recv()."""

    def __init__(self, *chunks):
        self.chunks, self.written = list(chunks), []

    def recv(self):
        return self.chunks.pop(0) if self.chunks else b""

    def write(self, buf):
        self.written.append(buf)


def test_the_link_keeps_the_autopilots_state_and_acks(peer):
    m, mav = peer
    other = m.MAVLink(None, srcSystem=7, srcComponent=1)
    conn = Peer(_beat(m, other), _beat(m, mav, armed=False),
                mav.local_position_ned_encode(0, 1.0, 2.0, -3.0, 0, 0, 0).pack(mav),
                other.local_position_ned_encode(0, 9.0, 9.0, 9.0, 0, 0, 0).pack(other),
                mav.extended_sys_state_encode(0, m.MAV_LANDED_STATE_IN_AIR).pack(mav))
    link = Link(conn, "peer", StreamSettings(), 50.0, Clock(time.monotonic, lambda s: None))
    link.poll()
    assert link.autopilot == (1, 1) and link.others == {(7, 1)} and link.autopilot_heartbeats == 1
    assert link.vehicle.position_ned == (1.0, 2.0, -3.0) and link.vehicle.armed is False and link.vehicle.complete
    link.send("set_mode", m.MAVLink_command_long_message(1, 1, m.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0))
    link.send("arm", m.MAVLink_command_long_message(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    conn.chunks += [mav.command_ack_encode(m.MAV_CMD_DO_SET_MODE, m.MAV_RESULT_IN_PROGRESS).pack(mav),
                    other.command_ack_encode(m.MAV_CMD_DO_SET_MODE, m.MAV_RESULT_DENIED).pack(other),
                    mav.command_ack_encode(m.MAV_CMD_DO_SET_MODE, m.MAV_RESULT_ACCEPTED).pack(mav),
                    mav.command_ack_encode(m.MAV_CMD_COMPONENT_ARM_DISARM, m.MAV_RESULT_DENIED, 0, 0, 255,
                                           190).pack(mav)]
    link.poll()
    assert link.commands.outcomes == {"set_mode": ACK_ACCEPTED, "arm": ACK_DENIED}
    assert link.commands.denied == ("arm", m.MAV_RESULT_DENIED)
    report = link.report(False)
    assert report.commands_sent == ("set_mode", "arm") and report.command("arm").result == m.MAV_RESULT_DENIED
    assert report.acks == (("set_mode", ACK_ACCEPTED), ("arm", ACK_DENIED)) and ACK_NONE not in dict(report.acks)
