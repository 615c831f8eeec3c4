"""Navigation through the Autopilot's command methods on the lockstep SITL (short runs)."""
import math

import pytest

from apps.sitl_main import build_sitl_stack
from autopilot.errors import ParameterError
from autopilot.navigation import items as it
from autopilot.modes import ModeNumber
from autopilot.status import MISSION_STATE_ACTIVE, MISSION_STATE_NO_MISSION
from trials.missions import mission_items, polygon_fence, waypoints, Step


@pytest.fixture
def boat():
    stack, sitl = build_sitl_stack()
    stack.run(1.0)
    yield stack, sitl, stack.autopilot
    stack.close()


def test_a_refused_upload_keeps_the_old_mission(boat):
    stack, sitl, ap = boat
    good = waypoints(sitl.frame, [(50.0, 0.0), (50.0, 50.0)])
    assert ap.upload_mission(good) == (True, "mission of 3 items stored")
    bad = list(good)
    bad[2] = bad[2].__class__(**{**{f: getattr(bad[2], f) for f in bad[2].__dataclass_fields__},
                                 "param4": math.inf})
    ok, reason = ap.upload_mission(bad)
    assert not ok and "mission item 2: param4 = inf is not a number or NaN; old mission kept" in reason
    assert ap.nav.executor.mission.items == tuple(good)
    assert any(e.kind == "mission" and e.detail.startswith("mission refused") for e in ap.events)
    assert ap.upload_mission([]) == (True, "mission cleared") and ap.nav.executor.mission.items == ()
    assert ap.status.nav.mission_state == MISSION_STATE_NO_MISSION


def test_auto_flies_a_mission_and_publishes_its_progress(boat):
    stack, sitl, ap = boat
    assert ap.upload_mission(waypoints(sitl.frame, [(30.0, 0.0), (30.0, 30.0)], speed_m_s=1.5))[0]
    assert ap.arm()[0] and ap.set_mode(ModeNumber.AUTO) == (True, "AUTO")
    stack.run(10.0)
    nav = ap.status.nav
    assert nav.mission_state == MISSION_STATE_ACTIVE and nav.mission_mode == 1
    assert nav.mission_seq == 2 and nav.mission_total == 4          # item 1 is DO_CHANGE_SPEED
    assert 10.0 < nav.wp_dist_m < 30.0 and abs(nav.xtrack_m) < 2.0
    assert abs(nav.target_lat_deg - sitl.frame.to_geodetic(30.0, 0.0)[0]) < 1e-6
    assert ap.status.u_d_m_s == pytest.approx(1.5)
    stack.run(80.0)
    details = [e.detail for e in ap.events if e.kind == "mission"]
    assert "reached item 2" in details and "reached item 3" in details and "Mission Complete" in details
    assert math.hypot(sitl.truth.north_m - 30.0, sitl.truth.east_m - 30.0) < 6.0
    assert ap.mode == ModeNumber.AUTO and ap.status.nav.mission_state == 5     # COMPLETE, loitering


def test_speed_setpoints_stay_within_speed_max_from_every_source(boat):
    stack, sitl, ap = boat
    p = stack.params
    assert ap.arm()[0] and ap.set_mode(ModeNumber.GUIDED)[0] and ap.set_speed(2.0)[0]
    stack.run(20.0)
    assert sitl.truth.u_m_s > 1.8
    p.set("SPEED_MAX", 1.0)                                   # lowered under way
    stack.run(20.04)
    assert ap.status.u_d_m_s == 1.0
    stack.run(40.0)
    assert sitl.truth.u_m_s < 1.1
    # AUTO: a DO_CHANGE_SPEED item above SPEED_MAX (CRUISE_SPEED raised above it is refused)
    with pytest.raises(ParameterError):
        p.set("CRUISE_SPEED", 2.5)
    assert ap.upload_mission(mission_items(sitl.frame, [Step(it.NAV_WAYPOINT, 150.0, 0.0),
                                                        Step(it.DO_CHANGE_SPEED, param1=1, param2=2.8),
                                                        Step(it.NAV_WAYPOINT, 300.0, 0.0)]))[0]
    assert ap.set_mode(ModeNumber.AUTO)[0]
    seen = []
    stack.add_task(50, lambda: seen.append(ap.status.u_d_m_s), "watch")
    stack.run(150.0)
    p.set_many({"CRUISE_SPEED": 0.6, "SPEED_MAX": 0.6})       # lowered under way, together
    assert ap.set_mode(ModeNumber.RTL)[0]
    stack.run(160.0)
    assert ap.set_mode(ModeNumber.LOITER)[0]
    stack.run(165.0)
    assert max(seen[:100]) <= 1.0 and max(seen[-200:]) <= 0.6
    assert all(u <= 1.0 for u in seen)


def test_fence_refuses_arming_outside_and_a_breach_starts_rtl_in_the_same_tick(boat):
    stack, sitl, ap = boat
    p = stack.params
    p.set("FENCE_ENABLE", 1)
    away = polygon_fence(sitl.frame, [(100.0, 100.0), (200.0, 100.0), (200.0, 200.0), (100.0, 200.0)])
    assert ap.nav.upload_fence(away)[0]
    stack.run(1.1)
    ok, reason = ap.arm()
    assert not ok and reason.startswith("outside the fence (") and "inclusion polygon" in reason
    around = polygon_fence(sitl.frame, [(-60.0, -60.0), (60.0, -60.0), (60.0, 60.0), (-60.0, 60.0)])
    assert ap.nav.upload_fence(around)[0] and ap.nav.fence.items == tuple(around)
    stack.run(1.2)
    assert ap.arm()[0]
    assert ap.upload_mission(waypoints(sitl.frame, [(100.0, 0.0)], speed_m_s=2.0))[0]
    assert ap.set_mode(ModeNumber.AUTO)[0]
    crossed = []

    def watch():
        # the fence is flown on the estimate, in the autopilot's own frame (the simulator's
        # frame puts the fence's edge a few millimetres elsewhere: a tick at 2 m/s is 40 mm)
        state = ap.nav.state
        if not crossed and ap.nav.fence_outside(state.north_m, state.east_m):
            crossed.append((ap.status.t_s, ap.mode))
    stack.add_task(50, watch, "watch")
    stack.run(60.0)
    t_cross, mode_then = crossed[0]
    rtl = next(e for e in ap.events if e.kind == "mode" and "-> RTL (fence breach)" in e.detail)
    assert rtl.t_s == pytest.approx(t_cross, abs=1e-9) and mode_then == ModeNumber.RTL
    assert any(e.kind == "fence" and e.detail.endswith("-> RTL") for e in ap.events)
    assert ap.status.fence.breach_count == 2      # the first: outside the far fence, disarmed


def test_go_to_then_keep_station_and_set_home(boat):
    stack, sitl, ap = boat
    lat, lon, _ = sitl.frame.to_geodetic(40.0, -30.0)
    assert ap.go_to(math.nan, lon)[0] is False
    assert ap.arm()[0]
    assert ap.go_to(lat, lon, 1.2) == (True, f"going to {lat:.7f}, {lon:.7f}")
    assert ap.mode == ModeNumber.GUIDED
    stack.run(20.0)
    leg = ap.nav.follower.leg
    assert ap.go_to(lat, lon)[0] and ap.go_to(lat, lon, 1.2)[0]    # streamed: nothing restarts
    stack.run(20.1)
    assert ap.nav.follower.leg is leg and ap.status.u_d_m_s == pytest.approx(1.2)
    stack.run(70.0)
    assert any(e.detail == "reached destination" for e in ap.events)
    far = [0.0]
    stack.add_task(50, lambda: far.append(max(far.pop(), math.hypot(sitl.truth.north_m - 40.0,
                                                                       sitl.truth.east_m + 30.0))), "w")
    stack.run(90.0)
    assert far[0] < 1.0                                      # keeps station there (calm water)
    assert ap.set_heading(1.0)[0] and ap.status.nav is not None        # a heading replaces it
    stack.run(91.0)
    assert math.isnan(ap.status.nav.wp_dist_m)
    assert ap.set_home(None, None) == (True, "home set")
    stack.run(91.1)                                           # the status shows it next tick
    hlat, hlon = ap.status.home
    n, e, _ = sitl.frame.to_ned(hlat, hlon)
    assert math.hypot(n - 40.0, e + 30.0) < 8.0                # where the boat keeps station (above)
    assert ap.set_home(95.0, 0.0)[0] is False
    ap.disarm()
    assert ap.arm()[0]
    stack.run(91.2)
    assert ap.status.home == (hlat, hlon)                      # set by hand: arming keeps it


def test_do_set_servo_on_the_release_channel_drops_the_payload_in_the_simulator():
    stack, sitl = build_sitl_stack(condition="full")
    ap = stack.autopilot
    stack.run(1.0)
    assert ap.aux.set_servo(1, 1500) == (False, "servo 1 (Maestro channel 0) drives a jet")
    assert ap.aux.set_servo(10, 1900) == (True, "servo 10 at 1900 us")     # another channel: nothing
    stack.run(1.1)
    assert sitl.sim.condition == "full"
    assert ap.aux.set_servo(9, 1900)[0]
    stack.run(1.2)
    assert sitl.sim.condition == "lightship" and sitl.payload_released_t_s == pytest.approx(1.1, abs=0.03)
    assert [e["kind"] for e in sitl.events] == ["payload"]
    assert ap.aux.set_relay(0, True)[0] is False                         # no relays configured
    stack.close()


def test_servo_and_relay_without_aux_hardware_are_refused(boat):
    _, _, ap = boat
    ap.hal.aux = None
    assert ap.aux.set_servo(9, 1900) == (False, "no aux outputs on this vehicle")
    assert ap.aux.set_relay(0, True) == (False, "no aux outputs on this vehicle")


def test_mission_current_and_start(boat):
    stack, sitl, ap = boat
    assert ap.start_mission() == (False, "mission cannot be flown: no mission items")
    assert ap.upload_mission(waypoints(sitl.frame, [(20.0, 0.0), (20.0, 20.0), (0.0, 20.0)]))[0]
    assert ap.set_mission_current(7)[0] is False
    assert ap.set_mission_current(3)[0] and ap.status.nav is not None
    stack.run(1.1)
    assert ap.status.nav.mission_seq == 3
    assert ap.arm()[0] and ap.start_mission() == (True, "mission started")
    stack.run(1.2)
    assert ap.mode == ModeNumber.AUTO and ap.status.nav.mission_seq == 1


@pytest.mark.parametrize("behave", [0, 1])
def test_done_behaviour_of_a_mission_and_of_rtl(boat, behave):
    """MIS_DONE_BEHAVE / RTL_DONE_BEHAVE: 0 HOLD (jets idle, nothing navigated), 1 keep station
    at the last waypoint / at home (calm water: the keeper idles within LOIT_RADIUS too)."""
    stack, sitl, ap = boat
    stack.params.set_many({"MIS_DONE_BEHAVE": behave, "RTL_DONE_BEHAVE": behave})
    assert ap.upload_mission(waypoints(sitl.frame, [(15.0, 0.0)], speed_m_s=1.0))[0]
    assert ap.arm()[0] and ap.set_mode(ModeNumber.AUTO)[0]
    jets = []
    stack.add_task(10, lambda: jets.append((ap.status.t_s, ap.status.motor_port + ap.status.motor_stbd)),
                   "jets")

    def run_until(detail, limit_s):
        while not any(e.detail == detail for e in ap.events):
            assert ap.status.t_s < limit_s, f"no {detail!r} by {limit_s} s"
            stack.run(ap.status.t_s + 1.0)
        return next(e.t_s for e in ap.events if e.detail == detail)

    def kept_point():
        nav = ap.status.nav
        if behave == 0:
            assert math.isnan(nav.wp_dist_m) and math.isnan(nav.target_lat_deg)
            assert max(j for t, j in jets if t > jets[-1][0] - 4.0) == 0.0      # idle
            return None
        return sitl.frame.to_ned(nav.target_lat_deg, nav.target_lon_deg)[:2]

    done = run_until("Mission Complete", 60.0)
    stack.run(done + 5.0)
    assert ap.mode == ModeNumber.AUTO and ap.status.nav.mission_state == 5          # COMPLETE
    point = kept_point()
    assert point is None or math.hypot(point[0] - 15.0, point[1]) < 0.1   # the last waypoint
    assert ap.set_mode(ModeNumber.RTL)[0]
    home = run_until("reached destination", done + 80.0)
    stack.run(home + 5.0)
    point, home_ne = kept_point(), sitl.frame.to_ned(*ap.status.home)[:2]
    assert point is None or math.dist(point, home_ne) < 0.1                # home
    assert math.dist((sitl.truth.north_m, sitl.truth.east_m), home_ne) < 6.0
