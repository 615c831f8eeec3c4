"""Navigation commands over real UDP against a real Autopilot on the SITL HAL, and the
validation of every parameter a command or a setpoint uses."""
import math

import pytest

from autopilot.modes import ModeNumber
from ground.commands import CAPABILITIES
from ground.dialect import mavlink2 as mav

from conftest import SITL_START, offset, texts, upload, waypoints

CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
CHANGE_MODE = mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
T = {name.removeprefix("POSITION_TARGET_TYPEMASK_").removesuffix("_IGNORE"): bit
     for bit, name in ((k, v.name) for k, v in mav.enums["POSITION_TARGET_TYPEMASK"].items())}
POSITION_ONLY = sum(T[k] for k in ("VX", "VY", "VZ", "AX", "AY", "AZ", "YAW", "YAW_RATE"))
VELOCITY_ONLY = sum(T[k] for k in ("X", "Y", "Z", "AX", "AY", "AZ", "YAW_RATE"))


def set_mode(rig, mode):
    return rig.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, mode).result


def e7(lat_deg, lon_deg):
    return int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7))


def test_qgc_start_mission_guided_arm_mission_start(sitl_rig):
    rig = sitl_rig
    assert rig.command(mav.MAV_CMD_MISSION_START, 0, 0).result == mav.MAV_RESULT_DENIED
    rig.quiet("STATUSTEXT")
    assert "MISSION_START" in texts(rig)                 # no mission: the reason is sent
    upload(rig, waypoints((30, 0), (30, 30)))
    assert set_mode(rig, ModeNumber.GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    assert rig.command(mav.MAV_CMD_MISSION_START, 0, 0).result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    assert rig.autopilot.status.mode == ModeNumber.AUTO
    assert rig.autopilot.status.nav.mission_seq == 1
    assert rig.command(mav.MAV_CMD_MISSION_START, 1.5).result == mav.MAV_RESULT_DENIED


def test_do_set_mission_current_and_minus_one(sitl_rig):
    rig = sitl_rig
    upload(rig, waypoints((10, 0), (20, 0), (30, 0)))
    assert rig.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 2, 0).result == \
        mav.MAV_RESULT_ACCEPTED
    assert rig.wait_for("MISSION_CURRENT", lambda m: m.seq == 2)
    rig.step()
    assert rig.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, -1, 1).result == \
        mav.MAV_RESULT_ACCEPTED
    rig.step()
    assert rig.autopilot.status.nav.mission_seq == 2
    for bad in (2.5, math.inf, math.nan, 70000):
        assert rig.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, bad).result == \
            mav.MAV_RESULT_DENIED
    assert rig.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 9).result == mav.MAV_RESULT_DENIED


def test_do_reposition_command_int_goes_there_in_guided(sitl_rig):
    rig = sitl_rig
    rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    lat, lon = offset(50, -20)
    ack = rig.command(mav.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, *e7(lat, lon), 0, kind="int")
    assert ack.result == mav.MAV_RESULT_DENIED           # HOLD, no CHANGE_MODE flag
    ack = rig.command(mav.MAV_CMD_DO_REPOSITION, 1.2, CHANGE_MODE, 0, math.nan, *e7(lat, lon), 0,
                      kind="int")
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    status = rig.autopilot.status
    assert status.mode == ModeNumber.GUIDED
    assert (status.nav.target_lat_deg, status.nav.target_lon_deg) == pytest.approx((lat, lon),
                                                                                  abs=1e-6)
    ack = rig.command(mav.MAV_CMD_DO_REPOSITION, -1, CHANGE_MODE, 0, 0, 95.0, lon, 0)
    assert ack.result == mav.MAV_RESULT_DENIED           # COMMAND_LONG, latitude off the globe


def test_set_position_target_global_int_in_guided_is_a_go_to(sitl_rig):
    rig = sitl_rig
    rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    set_mode(rig, ModeNumber.GUIDED)
    lat, lon = offset(-30, 40)
    mask = POSITION_ONLY
    for _ in range(3):                                 # streamed, same target
        rig.send(mav.MAVLink_set_position_target_global_int_message(
            0, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask, *e7(lat, lon), 0,
            0, 0, 0, 0, 0, 0, 0, 0))
        rig.step()
        rig.poll()
    nav = rig.autopilot.status.nav
    assert (nav.target_lat_deg, nav.target_lon_deg) == pytest.approx((lat, lon), abs=1e-6)
    rig.send(mav.MAVLink_set_position_target_global_int_message(
        0, 1, 1, mav.MAV_FRAME_LOCAL_NED, mask, *e7(*offset(90, 90)), 0, 0, 0, 0, 0, 0, 0, 0, 0))
    rig.step()
    nav = rig.autopilot.status.nav
    assert (nav.target_lat_deg, nav.target_lon_deg) == pytest.approx((lat, lon), abs=1e-6)


def test_set_home_here_and_elsewhere_moves_home_position(sitl_rig):
    rig = sitl_rig
    rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    set_mode(rig, ModeNumber.GUIDED)
    rig.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 1.5)
    for _ in range(1000):                             # 20 s: ~30 m north of the start
        rig.step()
    assert rig.command(mav.MAV_CMD_DO_SET_HOME, 1).result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    est = rig.autopilot.status.estimate
    home = rig.wait_for("HOME_POSITION", lambda m: abs(m.latitude - SITL_START[0] * 1e7) > 100)
    assert home.latitude * 1e-7 == pytest.approx(est.lat_lon_deg[0], abs=2e-5)
    lat, lon = offset(-100, 100)
    ack = rig.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, *e7(lat, lon), 0, kind="int")
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    home = rig.wait_for("HOME_POSITION", lambda m: m.longitude == e7(lat, lon)[1], advance_s=0.02)
    assert rig.autopilot.status.home == pytest.approx((lat, lon), abs=1e-6)
    assert rig.command(mav.MAV_CMD_DO_SET_HOME, 0).result == mav.MAV_RESULT_DENIED   # no position
    assert rig.command(mav.MAV_CMD_DO_SET_HOME, 2).result == mav.MAV_RESULT_DENIED
    rig.poll()
    rig._inbox.clear()
    assert rig.command(mav.MAV_CMD_GET_HOME_POSITION).result == mav.MAV_RESULT_ACCEPTED
    assert rig.wait_for("HOME_POSITION").latitude == e7(lat, lon)[0]


def test_rtl_and_loiter_commands(sitl_rig):
    rig = sitl_rig
    rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert rig.command(mav.MAV_CMD_NAV_LOITER_UNLIM).result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    assert rig.autopilot.status.mode == ModeNumber.LOITER
    assert rig.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    assert rig.autopilot.status.mode == ModeNumber.RTL
    lat, lon = offset(20, 20)
    assert rig.command(mav.MAV_CMD_NAV_LOITER_UNLIM, 0, 0, 0, 0, *e7(lat, lon), 0,
                       kind="int").result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    assert rig.autopilot.status.nav.target_lat_deg == pytest.approx(lat, abs=1e-6)


def test_servo_relay_and_fence_enable_commands(sitl_rig):
    rig = sitl_rig
    for bad in ((0, 1500), (2.5, 1500), (9, math.nan), (9, -5)):
        assert rig.command(mav.MAV_CMD_DO_SET_SERVO, *bad).result == mav.MAV_RESULT_DENIED
    for bad in ((1, 2), (-1, 1), (math.inf, 0)):
        assert rig.command(mav.MAV_CMD_DO_SET_RELAY, *bad).result == mav.MAV_RESULT_DENIED
    assert rig.command(mav.MAV_CMD_DO_SET_SERVO, 9, 1900).result == mav.MAV_RESULT_ACCEPTED
    for command, params, reason in ((mav.MAV_CMD_DO_SET_SERVO, (1, 1500), "drives a jet"),
                                    (mav.MAV_CMD_DO_SET_RELAY, (0, 1), "relays configured")):
        assert rig.command(command, *params).result == mav.MAV_RESULT_DENIED   # the autopilot's
        rig.quiet("STATUSTEXT")                                                # verdict, with
        assert reason in texts(rig)                                            # its reason
    assert rig.command(mav.MAV_CMD_DO_FENCE_ENABLE, 1).result == mav.MAV_RESULT_ACCEPTED
    assert rig.wait_for("PARAM_VALUE", lambda m: m.param_id == "FENCE_ENABLE").param_value == 1
    rig.step()
    assert rig.autopilot.params.get("FENCE_ENABLE") == 1 and rig.autopilot.status.fence.enabled
    assert rig.command(mav.MAV_CMD_DO_FENCE_ENABLE, 0).result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    assert not rig.autopilot.status.fence.enabled
    assert rig.command(mav.MAV_CMD_DO_FENCE_ENABLE, 2).result == mav.MAV_RESULT_UNSUPPORTED
    assert rig.command(mav.MAV_CMD_DO_FENCE_ENABLE, math.nan).result == mav.MAV_RESULT_DENIED


NEW_COMMANDS = [
    (mav.MAV_CMD_MISSION_START, (0, 0)),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, (1, 0)),
    (mav.MAV_CMD_DO_REPOSITION, (-1, CHANGE_MODE, 0, 0, *offset(10, 10), 0)),
    (mav.MAV_CMD_DO_SET_HOME, (1,)),
    (mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, ()),
    (mav.MAV_CMD_NAV_LOITER_UNLIM, ()),
    (mav.MAV_CMD_DO_SET_SERVO, (9, 1500)),
    (mav.MAV_CMD_DO_SET_RELAY, (0, 0)),
    (mav.MAV_CMD_DO_FENCE_ENABLE, (0,)),
    (mav.MAV_CMD_GET_HOME_POSITION, ()),
]


@pytest.mark.parametrize("command, params", NEW_COMMANDS,
                         ids=[mav.enums["MAV_CMD"][c].name for c, _ in NEW_COMMANDS])
def test_every_copy_of_each_new_command_is_acknowledged(sitl_rig, command, params):
    rig = sitl_rig
    upload(rig, waypoints((10, 0)))
    p = list(params) + [0.0] * (7 - len(params))
    for confirmation in range(3):
        rig.send(mav.MAVLink_command_long_message(1, 1, command, confirmation, *p))
    acks = rig.quiet("COMMAND_ACK")
    assert len(acks) == 3 and {a.command for a in acks} == {command}
    assert all(a.result in (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED) for a in acks)
    assert rig.link.handler_errors == 0


def test_capabilities_name_fence_rally_and_global_position_targets(rig):
    rig.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    version = rig.wait_for("AUTOPILOT_VERSION")
    assert version.capabilities == CAPABILITIES
    for bit in (mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
                mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
                mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT,
                mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT, mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT):
        assert version.capabilities & bit


# ---------------------------------------------------------------- parameter validation
@pytest.mark.parametrize("custom", [math.inf, -math.inf, 1e20, 4.5])
def test_do_set_mode_with_infinite_or_fractional_mode_is_denied_and_nothing_changes(rig, custom):
    """On main int(inf) raised OverflowError out of update() (the task failsafe, HOLD)."""
    set_mode(rig, ModeNumber.MANUAL)
    rig.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, CUSTOM, custom,
                                              0, 0, 0, 0, 0))
    rig.link.update()                                     # raised on main
    assert rig.wait_for("COMMAND_ACK").result == mav.MAV_RESULT_DENIED
    assert rig.autopilot.mode == ModeNumber.MANUAL and rig.link.handler_errors == 0
    rig.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, math.inf,
                                              ModeNumber.HOLD, 0, 0, 0, 0, 0))
    assert rig.wait_for("COMMAND_ACK").result == mav.MAV_RESULT_DENIED


def test_condition_yaw_with_a_huge_relative_angle_is_denied(sitl_rig):
    """On main 1e38 deg relative was ACCEPTED as some heading."""
    rig = sitl_rig
    set_mode(rig, ModeNumber.GUIDED)
    rig.command(mav.MAV_CMD_CONDITION_YAW, 100, 0, 0, 0)
    rig.step()
    for angle, direction, relative in ((1e38, 1, 1), (-1e38, -1, 1), (361, 0, 0), (-10, 0, 0),
                                       (30, 5, 1), (30, 1, 0.5)):
        ack = rig.command(mav.MAV_CMD_CONDITION_YAW, angle, 0, direction, relative)
        assert ack.result == mav.MAV_RESULT_DENIED, (angle, direction, relative)
    rig.step()
    assert math.degrees(rig.autopilot.status.psi_d_rad) == pytest.approx(100.0)
    assert rig.command(mav.MAV_CMD_CONDITION_YAW, 30, 0, 1, 1).result == mav.MAV_RESULT_ACCEPTED
    rig.step()
    assert math.degrees(rig.autopilot.status.psi_d_rad) == pytest.approx(130.0)


@pytest.mark.parametrize("message", ["SET_POSITION_TARGET_LOCAL_NED",
                                     "SET_POSITION_TARGET_GLOBAL_INT"])
@pytest.mark.parametrize("vx, vy, yaw", [(-math.inf, 0.0, None), (math.nan, 1.0, None),
                                         (1.0, math.inf, None), (1.0, 0.0, math.inf),
                                         (1.0, 0.0, 1e30)])
def test_position_target_with_infinite_velocity_or_yaw_is_ignored(sitl_rig, message, vx, vy, yaw):
    """On main vx = -inf became a 180 deg heading."""
    rig = sitl_rig
    set_mode(rig, ModeNumber.GUIDED)
    rig.command(mav.MAV_CMD_CONDITION_YAW, 45, 0, 0, 0)
    rig.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 0.7)
    rig.step()
    mask = VELOCITY_ONLY | (mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE if yaw is None else 0)
    yaw_value = 0.0 if yaw is None else yaw
    if message == "SET_POSITION_TARGET_LOCAL_NED":
        msg = mav.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, mav.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, vx, vy, 0, 0, 0, 0, yaw_value, 0)
    else:
        msg = mav.MAVLink_set_position_target_global_int_message(
            0, 1, 1, mav.MAV_FRAME_GLOBAL_INT, mask, 0, 0, 0, vx, vy, 0, 0, 0, 0, yaw_value, 0)
    rig.send(msg)
    rig.quiet("STATUSTEXT")
    rig.step()
    status = rig.autopilot.status
    assert math.degrees(status.psi_d_rad) == pytest.approx(45.0)
    assert status.u_d_m_s == pytest.approx(0.7)
    assert "ignored" in texts(rig) and rig.link.handler_errors == 0


def test_mission_current_after_set_current_0_names_the_item_used(sitl_rig):
    """DO_SET_MISSION_CURRENT 0 (and MISSION_SET_CURRENT 0) make item 1 current (home is not
    flown): the MISSION_CURRENT answering it says 1, the item actually current (it said 0)."""
    rig = sitl_rig
    upload(rig, waypoints((30, 0), (30, 30)))
    rig.drain()
    assert rig.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 0, 0).result == mav.MAV_RESULT_ACCEPTED
    assert rig.wait_for("MISSION_CURRENT").seq == 1
    rig.drain()
    rig.send(mav.MAVLink_mission_set_current_message(1, 1, 0))
    assert rig.wait_for("MISSION_CURRENT").seq == 1
