import os
import random
import subprocess
import sys
import time

import pytest

from ground import signing
from ground.commands import FORCE_MAGIC
from ground.dialect import mavlink2 as mav
from ground.link import LinkOptions

from conftest import Rig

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
