"""Each mode alone, against a small fake vehicle (tests/modes/context.py): no simulator."""
from __future__ import annotations

import math

import pytest

from autopilot.modes import MODE_CLASSES, ModeNumber, mode_from_name
from autopilot.modes.auto import Auto
from autopilot.modes.base import JetDemand, Setpoint
from autopilot.modes.guided import Guided
from autopilot.modes.hold import Hold
from autopilot.modes.loiter import Loiter
from autopilot.modes.manual import Manual
from autopilot.modes.rtl import Rtl
from autopilot.modes.smart_rtl import SmartRtl
from autopilot.modes import test as open_loop
from autopilot.modes.test import TEST_ZIGZAG
from autopilot.navigation.executor import COMPLETE, PAUSED
from hal.geodesy import wrap_pi
from tests.modes.context import FakeContext


@pytest.fixture
def ctx():
    return FakeContext()


def test_the_registry_is_the_one_list_of_modes():
    numbers = [m.number for m in MODE_CLASSES]
    assert len(set(numbers)) == len(numbers) and len({m.name for m in MODE_CLASSES}) == len(numbers)
    assert [(m.name, int(m)) for m in ModeNumber] == [(c.name, c.number) for c in MODE_CLASSES]
    assert ModeNumber.AUTO == 10 and ModeNumber.GUIDED == 15 and ModeNumber.TEST == 20   # Rover's
    assert mode_from_name("loiter") == ModeNumber.LOITER and mode_from_name("11") == ModeNumber.RTL
    with pytest.raises(ValueError, match="choose one of MANUAL, HOLD"):
        mode_from_name("drift")


def test_what_each_mode_declares():
    assert not open_loop.Test.user_selectable and all(m.user_selectable for m in MODE_CLASSES if m is not open_loop.Test)
    assert {m.name for m in MODE_CLASSES if m.requires_estimate} == {"LOITER", "AUTO", "RTL", "SMART_RTL",
                                                                      "GUIDED"}
    assert "rc" not in Rtl.blocked_by and "gcs" not in Rtl.blocked_by     # the way home
    assert SmartRtl.blocked_by == Rtl.blocked_by and SmartRtl.standard == Rtl.standard
    assert {"rc", "gcs", "motors"} <= set(open_loop.Test.blocked_by) and Hold.blocked_by == ()
    assert Hold.idle and not any(m.idle for m in MODE_CLASSES if m is not Hold)


def test_hold_idles_the_jets(ctx):
    assert Hold(ctx.params).update(ctx, ctx.state) is None


def test_manual_mixes_the_sticks_within_man_thr_max(ctx):
    mode = Manual(ctx.params)
    ctx.stick_values = (0.5, 0.2)                  # half throttle, steering to starboard
    port, stbd = mode.update(ctx, None)
    assert isinstance(mode.update(ctx, None), JetDemand) and port > stbd
    ctx.params.set("MAN_THR_MAX", 0.6)
    ctx.stick_values = (1.0, 0.0)
    assert mode.update(ctx, None) == (0.6, 0.6)
    ctx.stick_values = (-1.0, 0.0)                 # forward-only jets: no reverse
    assert mode.update(ctx, None) == (0.0, 0.0)


def test_test_flies_its_manoeuvre_then_asks_for_hold(ctx):
    mode = open_loop.Test(ctx.params)
    ctx.params.set_many({"TEST_TYPE": TEST_ZIGZAG, "TEST_THR": 0.8, "TEST_DURATION": 14.0,
                         "TEST_ZZ_HALF": 7.0})
    ctx.t = 100.0
    assert mode.enter(ctx) == (True, "")
    assert mode.describe().startswith("zigzag: jets 0.800 swapped every 7 s")
    ctx.t = 101.0
    assert mode.update(ctx, None) == JetDemand(0.8, 0.0)
    ctx.t = 108.0
    assert mode.update(ctx, None) == JetDemand(0.0, 0.8)
    ctx.t = 114.0
    assert mode.update(ctx, None) is None and ctx.requests == [(Hold.number, "test finished")]


def test_loiter_keeps_station_ahead_of_a_moving_boat(ctx):
    mode = Loiter(ctx.params)
    ctx.at(0.0, psi_rad=0.0, u_m_s=1.0)             # 1 m/s north
    assert mode.enter(ctx) == (True, "")
    assert mode.point == pytest.approx((ctx.params.get("NAV_BRAKE_TC") * 1.0, 0.0))   # it coasts there
    ctx.at(0.02, psi_rad=0.0, u_m_s=1.0)
    demand = mode.update(ctx, ctx.state)
    assert demand is None or isinstance(demand, Setpoint)
    assert ctx.nav.keeper.point == mode.point


def test_rtl_is_refused_without_home_and_goes_home_with_it(ctx):
    mode = Rtl(ctx.params)
    ctx.nav.home = None
    assert mode.enter(ctx) == (False, "RTL refused: no home position yet")
    ctx.nav.set_home_deg(*ctx.frame.to_geodetic(0.0, 0.0)[:2], locked=False)
    ctx.at(0.0, north_m=100.0, east_m=0.0, psi_rad=0.0, u_m_s=1.0)
    assert mode.enter(ctx)[0] and not mode.arrived
    demand = mode.update(ctx, ctx.at(0.02, 100.0, 0.0, 0.0, 1.0))
    # home is astern: a reversal, turned at the turn speed, committed to one side
    assert isinstance(demand, Setpoint) and demand.u_d_m_s <= ctx.params.get("NAV_TURN_SPEED")
    assert abs(math.remainder(demand.psi_d_rad, math.tau)) >= math.radians(90.0)
    mode.update(ctx, ctx.at(10.0, 0.5, 0.0, math.pi, 0.5))     # at home
    assert mode.arrived and ("mission", "reached destination") in ctx.events
    ctx.params.set("RTL_DONE_BEHAVE", 0)           # HOLD at home: jets idle
    ctx.nav.clear_output()
    assert mode.update(ctx, ctx.at(10.02, 0.5, 0.0, math.pi, 0.5)) is None


def test_guided_holds_the_heading_then_flies_setpoints_and_targets(ctx):
    mode = Guided(ctx.params)
    ctx.at(0.0, psi_rad=math.radians(30.0))
    assert mode.enter(ctx) == (True, "")
    assert mode.update(ctx, ctx.state) == Setpoint(0.0, pytest.approx(math.radians(30.0)))
    assert mode.set_speed(ctx, 1.2)[0] and mode.set_heading(ctx, math.radians(-90.0))[0]
    assert mode.update(ctx, ctx.state) == Setpoint(1.2, pytest.approx(math.radians(270.0)))
    lat, lon, _ = ctx.frame.to_geodetic(0.0, 80.0)              # a target due east
    assert mode.go_to(ctx, lat, lon, 1.5) == (True, f"going to {lat:.7f}, {lon:.7f}")
    demand = mode.update(ctx, ctx.at(0.02, psi_rad=math.radians(30.0)))
    # turning to starboard, toward it (the line there begins where that turn ends)
    assert isinstance(demand, Setpoint) and 35.0 < ctx.bearing_deg(demand.psi_d_rad) < 135.0
    assert mode.clamp_speeds(ctx, 1.0) == ["GUIDED 1.20 -> 1.00", "go-to 1.50 -> 1.00"]
    assert mode.set_heading(ctx, 0.0)[0] and mode.target is None     # a heading replaces it
    assert mode.update(ctx, ctx.state) == Setpoint(0.0, 0.0)


def test_auto_is_refused_without_a_mission_and_flies_and_pauses_one(ctx):
    mode = Auto(ctx.params)
    assert mode.enter(ctx)[0] is False and "AUTO refused" in mode.enter(ctx)[1]
    ctx.upload([(0.0, 60.0), (60.0, 60.0)])
    assert mode.enter(ctx) == (True, "")
    demand = mode.update(ctx, ctx.at(0.02))
    assert isinstance(demand, Setpoint) and 45.0 < ctx.bearing_deg(demand.psi_d_rad) < 135.0
    assert mode.set_speed(ctx, 1.7)[0] and ctx.nav.executor.speed_m_s == 1.7
    assert mode.clamp_speeds(ctx, 1.5) == ["DO_CHANGE_SPEED 1.70 -> 1.50"]
    mode.exit(ctx)
    assert ctx.nav.executor.state == PAUSED


def test_auto_keeps_station_at_the_end_with_mis_done_behave_1(ctx):
    mode = Auto(ctx.params)
    ctx.upload([(0.0, 1.0)])                          # a waypoint at the boat: done at once
    assert mode.enter(ctx)[0]
    mode.update(ctx, ctx.at(0.02))
    assert ctx.nav.executor.state == COMPLETE and mode.done_point == pytest.approx((0.0, 1.0), abs=0.1)
    assert ctx.nav.keeper.point == mode.done_point


def test_auto_at_the_end_measures_the_drift_once_and_keeps_station_up_it(ctx):
    """The end point's station keeping is set up once, not anew each tick: a boat drifting
    north at 0.15 m/s has its drift measured within the sense time and keeps station bow
    into it (a keeper restarted every tick would sense for ever, the jets idle, and drift off)."""
    mode = Auto(ctx.params)
    ctx.upload([(0.0, 1.0)])
    assert mode.enter(ctx)[0]
    t, north = 0.02, 0.0
    mode.update(ctx, ctx.at(t))
    sense_s = ctx.nav.keeper.p.sense_time_s
    while t < sense_s + 1.0:
        t, north = t + 0.02, north + 0.15 * 0.02
        mode.update(ctx, ctx.at(t, north_m=north, u_m_s=0.15))
    assert ctx.nav.keeper.phase != "sense"
    assert abs(math.degrees(wrap_pi(ctx.nav.keeper.psi_up - math.pi))) < 5.0     # bow south, into it


def test_modes_refuse_the_commands_they_do_not_take(ctx):
    for cls in (Hold, Manual, Loiter, Rtl, open_loop.Test):
        mode = cls(ctx.params)
        assert mode.set_speed(ctx, 1.0)[0] is False
        assert mode.set_heading(ctx, 1.0)[0] is False
        assert mode.go_to(ctx, 26.0, -80.0, None) == (False, f"{cls.name} takes no position target "
                                                              f"(GUIDED does)")


def test_auto_restarts_a_complete_mission_at_the_item_set_current(ctx):
    mode = Auto(ctx.params)
    ctx.upload([(0.0, 60.0), (60.0, 60.0)])
    assert mode.enter(ctx)[0]
    ctx.nav.executor.state = COMPLETE                     # as after "Mission Complete"
    assert mode.set_mission_current(ctx, 1) == (True, "current item 1")
    mode.update(ctx, ctx.at(0.02))
    assert ctx.nav.executor.state == "active" and ctx.nav.executor.nav_index == 1
    assert mode.done_point is None


def test_auto_refuses_to_clear_the_mission_it_flies(ctx):
    mode = Auto(ctx.params)
    assert mode.mission_replaced(ctx, 1)[0] is False and mode.mission_replaced(ctx, 0)[0] is False
    assert mode.mission_replaced(ctx, 3) == (True, "")
    assert Hold(ctx.params).mission_replaced(ctx, 0) == (True, "")


def test_loiter_keeps_its_point_inside_an_enabled_fence(ctx):
    ctx.params.set_many({"FENCE_ENABLE": 1, "FENCE_TYPE": 2, "FENCE_RADIUS": 40.0})
    ctx.nav.set_home_deg(*ctx.frame.to_geodetic(0.0, 0.0)[:2], locked=True)
    mode = Loiter(ctx.params)
    ctx.at(0.0, north_m=41.0, psi_rad=0.0, u_m_s=2.5)      # just out, 25 m of way on
    assert mode.enter(ctx)[0]
    depth = ctx.params.get("FENCE_MARGIN") + ctx.params.get("LOIT_RADIUS")
    assert math.hypot(*mode.point) == pytest.approx(40.0 - depth)
