import os
import random
import select
import subprocess
import sys
import time

import pytest

from autopilot.config import AutopilotConfig
from autopilot.core import Autopilot
from ground import signing
from ground.commands import FORCE_MAGIC
from ground.dialect import GCS_COMPONENT_ID, GCS_SYSTEM_ID, mavlink2 as mav
from ground.link import LinkOptions, MavlinkLink
from ground.transport import Channel, parse_endpoint

from conftest import WAIT_S, Rig, StepClock, null_hal

KEY = bytes(range(32))


def arm_command(target=1):
    return mav.MAVLink_command_long_message(target, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                            1, FORCE_MAGIC, 0, 0, 0, 0, 0)


@pytest.fixture
def signed_rig(tmp_path):
    key_file = tmp_path / "signing.key"
    key_file.write_text(KEY.hex() + "\n")
    r = Rig(LinkOptions(signing_key_file=str(key_file)))
    yield r
    r.close()


def test_signing_rejects_unsigned_wrong_key_and_replay(signed_rig):
    rig = signed_rig
    signed = rig.received[0].get_header().incompat_flags & mav.MAVLINK_IFLAG_SIGNED
    assert signed                                            # outgoing messages are signed
    rig.send(arm_command())                                  # unsigned
    signing.enable(rig.gcs.mav, bytes(32 * [7]), 0, time.time())   # wrong key
    rig.send(arm_command())
    assert rig.quiet("COMMAND_ACK") == [] and not rig.autopilot.armed
    signing.enable(rig.gcs.mav, KEY, 0, time.time())
    packet = arm_command().pack(rig.gcs.mav)
    rig.gcs.transport.write(packet)                          # correctly signed: accepted
    assert rig.wait_for("COMMAND_ACK").result == mav.MAV_RESULT_ACCEPTED
    rig.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                              0, 0, 0, 0, 0, 0, 0))
    assert rig.wait_for("COMMAND_ACK").result == mav.MAV_RESULT_ACCEPTED
    assert not rig.autopilot.armed
    rig.gcs.transport.write(packet)                          # replay of the arm command
    assert rig.quiet("COMMAND_ACK") == [] and not rig.autopilot.armed
    assert rig.link.channels[0].stats.frames_bad == 3


def test_forged_future_timestamp_does_not_block_genuine_messages(signed_rig):
    rig = signed_rig
    signing.enable(rig.gcs.mav, bytes(32 * [7]), 0, time.time())
    rig.gcs.mav.signing.timestamp = 2 ** 47                  # forged, far in the future
    rig.send(arm_command())
    signing.enable(rig.gcs.mav, KEY, 0, time.time())
    rig.gcs.mav.signing.timestamp = signing.signing_timestamp(time.time()) + 1000
    rig.send(arm_command())
    assert rig.wait_for("COMMAND_ACK").result == mav.MAV_RESULT_ACCEPTED


def test_radio_status_is_accepted_unsigned(signed_rig):
    rig = signed_rig
    rig.send(mav.MAVLink_radio_status_message(200, 180, 90, 10, 10, 0, 0))
    rig.quiet("COMMAND_ACK", rounds=5)
    assert rig.link.channels[0].stats.by_type.get("RADIO_STATUS") == 1


def test_setup_signing_only_on_a_secure_link(tmp_path):
    setup = mav.MAVLink_setup_signing_message(1, 1, list(KEY), 0)
    rig = Rig()
    try:
        rig.send(setup)
        assert "not a secure link" in rig.wait_for("STATUSTEXT").text
        assert not rig.link.signing_enabled
    finally:
        rig.close()
    key_file = tmp_path / "new.key"
    key_file.write_text(bytes(32 * [9]).hex())
    rig = Rig(LinkOptions(signing_key_file=str(key_file)), secure=True)
    try:
        signing.enable(rig.gcs.mav, bytes(32 * [9]), 0, time.time())
        rig.send(setup)
        rig.quiet("STATUSTEXT")
        assert signing.load_key(key_file) == KEY
        assert os.stat(key_file).st_mode & 0o777 == 0o600
        rig.send(arm_command())                  # signed with the old key: now refused
        assert rig.quiet("COMMAND_ACK") == []
        signing.enable(rig.gcs.mav, KEY, 0, time.time())
        rig.send(arm_command())                  # the vehicle answers signed with the new key
        assert rig.wait_for("COMMAND_ACK").result == mav.MAV_RESULT_ACCEPTED
    finally:
        rig.close()


def test_garbage_and_malformed_datagrams_change_nothing(rig):
    rnd = random.Random(6)
    good = arm_command().pack(rig.gcs.mav)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    datagrams = [bytes(rnd.randrange(256) for _ in range(rnd.randrange(1, 300)))
                 for _ in range(50)]
    datagrams += [good[:7], good[:-3], bytes(bad_crc), b"\xfd" * 40, b"", b"\xfe\x09"]
    before = rig.autopilot.status
    for data in datagrams:
        rig.gcs.transport.write(data)
    assert rig.quiet("COMMAND_ACK") == []
    rig.step()
    assert rig.autopilot.status.armed == before.armed
    assert rig.autopilot.status.mode == before.mode
    assert rig.link.channels[0].stats.frames_bad >= 5
    rig.send(arm_command())                                  # the link still works
    assert rig.wait_for("COMMAND_ACK").result == mav.MAV_RESULT_ACCEPTED


def test_tlog_is_read_by_mavlogdump(tmp_path):
    path = tmp_path / "flight.tlog"
    rig = Rig(LinkOptions(tlog_path=str(path)))
    try:
        rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE_MAGIC)
        rig.run(2.0)
    finally:
        rig.close()
    out = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", "--types",
                          "HEARTBEAT,COMMAND_LONG,COMMAND_ACK", str(path)],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.count("HEARTBEAT") >= 3
    assert "COMMAND_LONG" in out and "COMMAND_ACK" in out


class TwoEndpointVehicle:
    """A signed vehicle link on two endpoints (say radio and UDP), a GCS socket on each,
    and a wall clock the test moves (signing time)."""

    def __init__(self, key_file):
        self.wall_offset_s = 0.0
        self.clock = StepClock()
        hal = null_hal()
        hal.clock = self.clock
        self.autopilot = Autopilot(AutopilotConfig(), hal)
        self.gcs = [Channel(parse_endpoint("udpin:127.0.0.1:0"), GCS_SYSTEM_ID, GCS_COMPONENT_ID)
                    for _ in range(2)]
        endpoints = [f"udpout:127.0.0.1:{g.transport.local_port}" for g in self.gcs]
        self.link = MavlinkLink(self.autopilot, endpoints, clock=self.clock,
                                options=LinkOptions(signing_key_file=str(key_file)),
                                wall_time_s=lambda: time.time() + self.wall_offset_s)
        for link_id, gcs in enumerate(self.gcs):
            signing.enable(gcs.mav, KEY, link_id, time.time())

    def vehicle_port(self, endpoint: int) -> int:
        return self.link.channels[endpoint].transport.local_port

    def deliver(self, endpoint: int, packet: bytes) -> list:
        """``packet`` into the vehicle's endpoint; pump until it is handled; what came back."""
        stats = self.link.channels[endpoint].stats
        seen = stats.frames_ok + stats.frames_bad
        target = ("127.0.0.1", self.vehicle_port(endpoint))
        self.gcs[endpoint].transport._sock.sendto(packet, target)
        deadline = time.monotonic() + WAIT_S
        while stats.frames_ok + stats.frames_bad == seen and time.monotonic() < deadline:
            self.link.update()
            time.sleep(0.001)
        assert stats.frames_ok + stats.frames_bad > seen, "the vehicle never read the packet"
        self.link.update()
        replies = []
        while select.select([self.gcs[endpoint].transport._sock], [], [], 0.05)[0]:
            replies += self.gcs[endpoint].receive()
        return [m for m in replies if m.get_type() == "COMMAND_ACK"]

    def close(self):
        self.link.close()
        for gcs in self.gcs:
            gcs.close()


def force_arm_disarm(arm: bool):
    return mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                            1.0 if arm else 0.0, FORCE_MAGIC, 0, 0, 0, 0, 0)


def test_a_signed_packet_captured_on_one_endpoint_is_refused_on_the_other(tmp_path):
    key_file = tmp_path / "signing.key"
    key_file.write_text(KEY.hex() + "\n")
    boat = TwoEndpointVehicle(key_file)
    radio = boat.gcs[0]
    try:
        assert boat.deliver(0, force_arm_disarm(True).pack(radio.mav))[0].result == \
            mav.MAV_RESULT_ACCEPTED
        captured = force_arm_disarm(False).pack(radio.mav)          # heard on the radio
        assert boat.deliver(0, captured)[0].result == mav.MAV_RESULT_ACCEPTED
        assert not boat.autopilot.armed
        boat.deliver(0, force_arm_disarm(True).pack(radio.mav))
        assert boat.autopilot.armed
        elsewhere = Channel(parse_endpoint("udpin:127.0.0.1:0"), GCS_SYSTEM_ID, GCS_COMPONENT_ID)
        signing.enable(elsewhere.mav, KEY, 7, time.time())          # a stream the boat never heard
        recorded = force_arm_disarm(False).pack(elsewhere.mav)
        elsewhere.close()
        boat.wall_offset_s = 100.0                                  # 100 s later, through UDP
        assert boat.deliver(1, captured) == []
        assert boat.deliver(1, recorded) == []                      # new stream, > 1 min old
        assert boat.autopilot.armed
        assert boat.deliver(0, captured) == [] and boat.autopilot.armed
        udp = boat.gcs[1]                                           # a genuine GCS on UDP
        signing.enable(udp.mav, KEY, 1, time.time() + 100.0)
        assert boat.deliver(1, force_arm_disarm(False).pack(udp.mav))[0].result == \
            mav.MAV_RESULT_ACCEPTED
        assert not boat.autopilot.armed
    finally:
        boat.close()
