import math

import pytest

from ground.dialect import mavlink2 as mav
from ground.mission import ITEM_TIMEOUT_S, MAX_RETRIES


def param_set(rig, name, value):
    rig.send(mav.MAVLink_param_set_message(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32))
    return rig.wait_for("PARAM_VALUE", lambda m: m.param_id == name)


def test_param_list_sends_every_parameter_as_real32(rig):
    registry = rig.autopilot.params
    rig.send(mav.MAVLink_param_request_list_message(1, 1))
    got = {}
    while len(got) < len(registry):
        msg = rig.wait_for("PARAM_VALUE")
        got[msg.param_id] = msg
    assert set(got) == set(registry.names())
    for name, msg in got.items():
        assert msg.param_type == mav.MAV_PARAM_TYPE_REAL32
        assert msg.param_count == len(registry)
        assert msg.param_index == registry.index(name)
        assert msg.param_value == pytest.approx(registry.get(name), rel=1e-6)


def test_param_read_by_name_and_index(rig):
    registry = rig.autopilot.params
    rig.send(mav.MAVLink_param_request_read_message(1, 1, b"CRUISE_SPEED", -1))
    assert rig.wait_for("PARAM_VALUE").param_value == pytest.approx(registry.get("CRUISE_SPEED"))
    rig.send(mav.MAVLink_param_request_read_message(1, 1, b"", 2))
    assert rig.wait_for("PARAM_VALUE").param_id == registry.names()[2]
    rig.send(mav.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1))
    assert "NO_SUCH_PARAM" in rig.wait_for("STATUSTEXT").text


def test_param_set_accepted_and_refused_keeps_old_value(rig):
    registry = rig.autopilot.params
    assert param_set(rig, "CRUISE_SPEED", 1.3).param_value == pytest.approx(1.3)
    assert registry.get("CRUISE_SPEED") == pytest.approx(1.3)
    reply = param_set(rig, "CRUISE_SPEED", 1e6)           # out of bounds
    assert reply.param_value == pytest.approx(1.3)
    assert registry.get("CRUISE_SPEED") == pytest.approx(1.3)
    assert "CRUISE_SPEED" in rig.wait_for("STATUSTEXT").text
    assert param_set(rig, "CRUISE_SPEED", math.nan).param_value == pytest.approx(1.3)


def item(seq, lat_deg=26.1, lon_deg=-80.1, command=mav.MAV_CMD_NAV_WAYPOINT):
    return mav.MAVLink_mission_item_int_message(
        1, 1, seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0, 0, 0, 0,
        int(lat_deg * 1e7), int(lon_deg * 1e7), 0.0, 0)


def upload(rig, items):
    rig.send(mav.MAVLink_mission_count_message(1, 1, len(items), 0))
    while True:
        msg = rig.wait_for(("MISSION_REQUEST_INT", "MISSION_ACK"))
        if msg.get_type() == "MISSION_ACK":
            return msg
        rig.send(items[msg.seq])


def test_mission_upload_then_download(rig):
    items = [item(i, 26.1 + 0.001 * i) for i in range(3)]
    assert upload(rig, items).type == mav.MAV_MISSION_ACCEPTED
    assert [it.x for it in rig.link.mission.items] == [m.x for m in items]
    rig.send(mav.MAVLink_mission_request_list_message(1, 1, 0))
    assert rig.wait_for("MISSION_COUNT").count == 3
    for seq in range(3):
        rig.send(mav.MAVLink_mission_request_int_message(1, 1, seq, 0))
        got = rig.wait_for("MISSION_ITEM_INT")
        assert (got.seq, got.x, got.y, got.command) == (seq, items[seq].x, items[seq].y, 16)
    rig.send(mav.MAVLink_mission_request_message(1, 1, 1, 0))            # float download
    assert rig.wait_for("MISSION_ITEM").x == pytest.approx(26.101, abs=1e-6)


def test_invalid_item_fails_upload_and_keeps_old_mission(rig):
    upload(rig, [item(0), item(1)])
    old = rig.link.mission.items
    ack = upload(rig, [item(0), item(1, lat_deg=123.0), item(2)])
    assert ack.type == mav.MAV_MISSION_INVALID_PARAM5_X
    assert rig.link.mission.items == old
    first = rig.wait_for("STATUSTEXT", lambda m: m.id != 0 and m.chunk_seq == 0)
    rest = rig.wait_for("STATUSTEXT", lambda m: m.id == first.id and m.chunk_seq == 1)
    assert "old mission kept" in first.text + rest.text     # chunked: longer than 50 bytes


def test_upload_retries_then_times_out_keeping_old_mission(rig):
    upload(rig, [item(0)])
    old = rig.link.mission.items
    rig.send(mav.MAVLink_mission_count_message(1, 1, 2, 0))
    first = rig.wait_for("MISSION_REQUEST_INT")
    rig.send(item(first.seq))                            # item 0, then silence
    requests = [rig.wait_for("MISSION_REQUEST_INT", advance_s=0.1) for _ in range(MAX_RETRIES + 1)]
    assert all(r.seq == 1 for r in requests)              # the request repeated
    ack = rig.wait_for("MISSION_ACK", advance_s=0.1)
    assert ack.type == mav.MAV_MISSION_OPERATION_CANCELLED
    assert rig.clock.now() >= (MAX_RETRIES + 1) * ITEM_TIMEOUT_S
    assert rig.link.mission.items == old


def test_fence_missions_refused_and_clear_all(rig):
    rig.send(mav.MAVLink_mission_count_message(1, 1, 2, mav.MAV_MISSION_TYPE_FENCE))
    assert rig.wait_for("MISSION_ACK").type == mav.MAV_MISSION_UNSUPPORTED
    upload(rig, [item(0)])
    rig.send(mav.MAVLink_mission_clear_all_message(1, 1, 0))
    assert rig.wait_for("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED
    assert rig.link.mission.items == ()


def test_param_set_that_disagrees_with_another_parameter_is_refused(rig):
    registry = rig.autopilot.params
    assert param_set(rig, "RC3_MIN", 1900).param_value == registry.get("RC3_MIN") == 172
    assert "refused: RC3_MIN 1900 must be" in rig.wait_for("STATUSTEXT").text   # 1st chunk
    assert param_set(rig, "RCMAP_STEER", 3).param_value == registry.get("RCMAP_STEER") == 1
    assert "RCMAP_THROTTLE and RCMAP_STEER" in rig.wait_for(
        "STATUSTEXT", lambda m: m.chunk_seq == 0 and "RCMAP" in m.text).text
