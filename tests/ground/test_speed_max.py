"""SPEED_MAX over the parameter protocol: lowering it under way is accepted
and clamps every speed setpoint held -- GUIDED's, the mission's DO_CHANGE_SPEED, RTL's -- with
a STATUSTEXT saying so; raising a speed setpoint parameter above it is refused with the
reason.  Real UDP, a real Autopilot on the SITL HAL."""
import pytest

from autopilot.config import AutopilotConfig
from autopilot.core import Autopilot
from autopilot.parameters import default_registry
from autopilot.modes import ModeNumber
from ground.dialect import mavlink2 as mav

from conftest import do_item, null_hal, texts, upload, waypoints

CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def param_set(rig, name, value):
    rig.send(mav.MAVLink_param_set_message(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32))
    return rig.wait_for("PARAM_VALUE", lambda m: m.param_id == name).param_value


def fly(rig, seconds, watch=None):
    """Simulated time passes; every tick's speed setpoint goes to ``watch``."""
    for _ in range(round(seconds / 0.02)):
        rig.step()
        if watch is not None:
            watch.append(rig.autopilot.status.u_d_m_s)


def statustext(rig):
    """Every STATUSTEXT so far (chunks joined), once the link has answered."""
    rig.quiet("STATUSTEXT")
    return texts(rig)


def test_lowering_speed_max_in_guided_clamps_the_setpoint_and_says_so(sitl_rig):
    rig = sitl_rig
    assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    assert rig.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, ModeNumber.GUIDED).result == \
        mav.MAV_RESULT_ACCEPTED
    assert rig.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 2.2).result == mav.MAV_RESULT_ACCEPTED
    fly(rig, 25.0)
    assert rig.sitl.truth.u_m_s > 2.0
    rig.drain()
    assert param_set(rig, "SPEED_MAX", 1.0) == pytest.approx(1.0)        # accepted
    assert "param: SPEED_MAX 1 m/s: GUIDED 2.20 -> 1.00" in statustext(rig)
    rig.step()
    assert rig.autopilot.status.u_d_m_s == pytest.approx(1.0)
    seen = []
    fly(rig, 30.0, seen)
    assert max(seen) == pytest.approx(1.0) and rig.sitl.truth.u_m_s < 1.1
    # above it: refused, the old value kept and sent back, the reason as STATUSTEXT
    assert param_set(rig, "CRUISE_SPEED", 1.5) == pytest.approx(1.0)
    assert "refused: CRUISE_SPEED 1.5 m/s above SPEED_MAX 1 m/s (raise SPEED_MAX first)" in \
        statustext(rig)
    assert rig.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 1.5).result == mav.MAV_RESULT_DENIED
    assert param_set(rig, "CRUISE_SPEED", 0.8) == pytest.approx(0.8)       # within: fine


def test_lowering_speed_max_clamps_the_missions_speed_and_rtls(sitl_rig):
    rig = sitl_rig
    items = waypoints((400, 0), (400, 400))
    items.insert(1, do_item(1, mav.MAV_CMD_DO_CHANGE_SPEED, (1, 2.0, -1, 0)))
    for seq, item in enumerate(items):
        item.seq = seq
    assert upload(rig, items).type == mav.MAV_MISSION_ACCEPTED
    assert param_set(rig, "RTL_SPEED", 2.4) == pytest.approx(2.4)
    assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    assert rig.command(mav.MAV_CMD_MISSION_START, 0, 0).result == mav.MAV_RESULT_ACCEPTED
    fly(rig, 40.0)       # (from rest the first line runs at the guidance's design speed until
    assert rig.autopilot.status.mode == ModeNumber.AUTO   # the drift estimate has settled)
    assert rig.autopilot.status.u_d_m_s == pytest.approx(2.0, abs=0.05)   # DO_CHANGE_SPEED
    rig.drain()
    assert param_set(rig, "SPEED_MAX", 1.2) == pytest.approx(1.2)
    assert "SPEED_MAX 1.2 m/s: DO_CHANGE_SPEED 2.00 -> 1.20, RTL_SPEED 2.4 flies at 1.2" in \
        statustext(rig)
    limit = rig.autopilot.params.get("SPEED_MAX")      # 1.2 as a REAL32
    seen = []
    fly(rig, 20.0, seen)
    assert max(seen) <= limit and rig.sitl.truth.u_m_s < 1.3
    assert rig.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == mav.MAV_RESULT_ACCEPTED
    rtl = []
    fly(rig, 30.0, rtl)                        # the turn home, then the leg at RTL_SPEED ...
    assert rig.autopilot.status.mode == ModeNumber.RTL
    assert max(rtl) == limit                   # ... which flies at SPEED_MAX
    assert param_set(rig, "SPEED_MAX", 2.8) == pytest.approx(2.8)
    rtl = []
    fly(rig, 2.0, rtl)
    assert max(rtl) == pytest.approx(2.4)      # the parameter kept its value


def test_a_parameter_file_that_lowered_speed_max_is_reported_at_start():
    params = default_registry()
    params.set_many({"SPEED_MAX": 0.5, "WP_SPEED": 0.9})
    autopilot = Autopilot(AutopilotConfig(), null_hal(), params)
    assert [e.detail for e in autopilot.events if e.kind == "param"] == [
        "SPEED_MAX 0.5 m/s: CRUISE_SPEED 1 flies at 0.5, WP_SPEED 0.9 flies at 0.5"]
