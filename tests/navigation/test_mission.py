"""Mission validation and the executor's item semantics (ArduPilot Rover's), on a fake vehicle."""
import dataclasses
import math

import pytest

from autopilot.navigation import items as it
from autopilot.navigation.executor import ACTIVE, COMPLETE, PAUSED, MissionExecutor
from autopilot.navigation.items import make_item
from autopilot.navigation.mission import MAX_ITEMS, Mission, MissionError

LAT0, LON0 = 26.0, -80.0


def wp(seq, north_m=0.0, east_m=0.0, hold=0.0, radius=0.0):
    return make_item(seq, it.NAV_WAYPOINT, LAT0 + north_m / 111_000.0, LON0 + east_m / 100_000.0,
                     hold, radius)


def do(seq, command, p1=0.0, p2=0.0):
    return make_item(seq, command, param1=p1, param2=p2, frame=it.FRAME_MISSION)


def mission(*rest):
    return Mission.from_items([dataclasses.replace(item, seq=seq)
                               for seq, item in enumerate([wp(0), *rest])])


class FakeVehicle:
    """A MissionContext: legs end when told, time moves when told; records what it was asked."""

    def __init__(self):
        self.t = 0.0
        self.at_dest = False
        self.legs, self.stations, self.events, self.servos, self.relays, self.homes = [], [], [], [], [], []
        self.speeds = []
        self.joined = []          # the keys of the legs flown as joins (only their destination given)

    def now(self): return self.t
    def position_ne(self): return (0.0, 0.0)
    def item_ne(self, item): return (round((item.lat_deg - LAT0) * 111_000.0, 1), 0.0)
    def return_point_ne(self): return (-1.0, -1.0)
    def default_speed(self): return 1.0
    def wp_radius(self): return 2.0

    def fly_leg(self, origin, dest, speed, radius, next_dest, key, join=False):
        if not self.legs or self.legs[-1][-1] != key:
            self.legs.append((origin, dest, radius, next_dest, key))
            if join:
                self.joined.append(key)
        self.speeds.append(speed)
        arrived, self.at_dest = self.at_dest, False     # one arrival per tick at most
        return arrived

    def keep_station(self, point, key):
        if not self.stations or self.stations[-1][1] != key:
            self.stations.append((point, key))

    def do_servo(self, servo, pulse):
        self.servos.append((self.t, servo, pulse))
        return True, "ok"

    def do_relay(self, relay, on):
        self.relays.append((relay, on))
        return True, "ok"

    def do_set_home(self, lat, lon):
        self.homes.append((lat, lon))
        return True, "ok"

    def event(self, kind, detail):
        self.events.append(detail)


def run(ex, v, seconds=0.0, dt=0.1, arrive=False):
    steps = max(1, int(round(seconds / dt)))
    for _ in range(steps):
        v.at_dest = arrive
        ex.update(v)
        v.t += dt


def started(m):
    ex, v = MissionExecutor(), FakeVehicle()
    ex.replace(m)
    ex.start()
    return ex, v


# ----------------------------------------------------------------------------- validation
def test_valid_mission_and_flyability():
    m = mission(wp(1, 100.0), wp(2, 200.0))
    assert len(m) == 3 and m.flyable_reason() == ""
    assert Mission.from_items([wp(0)]).flyable_reason() == "no mission items"
    assert Mission.from_items([]).flyable_reason() == "no mission items"
    only_do = Mission.from_items([wp(0), do(1, it.DO_CHANGE_SPEED, 1, 2.0)])
    assert only_do.flyable_reason() == "mission has no navigation items"


@pytest.mark.parametrize("bad, message", [
    (lambda items: items[:1] + [dataclasses.replace(items[1], param1=math.inf)], "param1 = inf"),
    (lambda items: items[:1] + [dataclasses.replace(items[1], z=-math.inf)], "z = -inf"),
    (lambda items: items + [do(len(items), it.DO_JUMP, math.nan, 1)], "target item nan"),
    (lambda items: items + [do(len(items), it.DO_SET_SERVO, 9, math.nan)], "pulse"),
    (lambda items: items + [wp(9)], "seq 9"),
    (lambda items: items[:1] + [make_item(1, it.NAV_WAYPOINT, 95.0, LON0)], "latitude 95"),
    (lambda items: items[:1] + [make_item(1, it.NAV_WAYPOINT, LAT0, 190.0)], "longitude 190"),
    (lambda items: items + [do(len(items), it.DO_JUMP, 7, 1)], "target item 7"),
    (lambda items: items + [do(len(items), it.DO_JUMP, 1, 1.5)], "repeat count"),
    (lambda items: items + [wp(len(items), hold=-1.0)], "hold time"),
    (lambda items: items + [do(len(items), it.DO_SET_SERVO, 9, 3000)], "pulse"),
    (lambda items: items[:1] + [make_item(1, it.NAV_WAYPOINT, LAT0, LON0, frame=1)], "frame 1"),
    (lambda items: items[:1] + [dataclasses.replace(items[1], x=math.nan)], "x, y must be integers"),
    (lambda items: items[:1] + [dataclasses.replace(items[1], y=math.nan)], "x, y must be integers"),
])
def test_bad_missions_are_refused_naming_the_item(bad, message):
    good = [wp(0), wp(1, 100.0)]
    with pytest.raises(MissionError, match=message):
        Mission.from_items(bad(good))


def test_nan_means_the_default():
    nan = math.nan
    ex, v = started(mission(wp(1, 100.0, hold=nan, radius=nan), do(2, it.DO_CHANGE_SPEED, nan, nan),
                            make_item(3, it.NAV_RETURN_TO_LAUNCH, param1=nan, param2=nan, z=nan,
                                      frame=it.FRAME_MISSION)))
    run(ex, v)
    assert v.legs[0][2] == 2.0                                  # WP_RADIUS
    run(ex, v, arrive=True)                                     # no hold: on to RTL at once
    assert ex.nav_index == 3 and v.speeds[-1] == 1.0            # speed unchanged


def test_more_than_500_items_is_refused():
    items = [wp(i, float(i)) for i in range(MAX_ITEMS + 1)]
    with pytest.raises(MissionError, match="501 items exceeds 500"):
        Mission.from_items(items)
    assert len(Mission.from_items(items[:MAX_ITEMS])) == MAX_ITEMS


def test_unknown_commands_are_accepted_and_skipped_with_an_event():
    m = mission(make_item(1, 22, LAT0, LON0), do(2, 206, 1.0), wp(3, 50.0))   # TAKEOFF, DO_SET_CAM_TRIGG_DIST
    ex, v = started(m)
    run(ex, v)
    assert "skipped item 1: command 22 not supported" in v.events
    assert v.legs[-1][1] == (50.0, 0.0)
    assert "skipped item 2: command 206 not supported" in v.events


# ----------------------------------------------------------------------------- semantics
def test_waypoints_in_order_then_complete():
    ex, v = started(mission(wp(1, 100.0), wp(2, 200.0)))
    run(ex, v)
    assert v.legs[0][:2] == ((0.0, 0.0), (100.0, 0.0)) and v.legs[0][3] == (200.0, 0.0)
    run(ex, v, arrive=True)
    assert "reached item 1" in v.events
    assert v.legs[-1][:2] == ((100.0, 0.0), (200.0, 0.0))        # origin = previous waypoint
    run(ex, v, arrive=True)
    assert v.events[-2:] == ["reached item 2", "Mission Complete"] and ex.state == COMPLETE
    assert ex.reached_seq == 2


def test_waypoint_acceptance_radius_and_hold_time():
    ex, v = started(mission(wp(1, 100.0, hold=5.0, radius=4.0), wp(2, 200.0)))
    run(ex, v)
    assert v.legs[0][2] == 4.0 and v.legs[0][3] is None          # holds: no turn anticipation
    run(ex, v, arrive=True)
    assert "reached item 1" in v.events and ex.nav_index == 1
    run(ex, v, seconds=4.8, arrive=False)
    assert ex.nav_index == 1 and v.stations[-1][0] == (100.0, 0.0)  # keeping station
    run(ex, v, seconds=0.5)
    assert ex.nav_index == 2


def test_loiter_time_counts_from_arrival_and_loiter_unlimited_stays():
    ex, v = started(mission(make_item(1, it.NAV_LOITER_TIME, LAT0 + 100 / 111_000.0, LON0, 30.0),
                            make_item(2, it.NAV_LOITER_UNLIM, LAT0, LON0), wp(3, 10.0)))
    run(ex, v, seconds=10.0)                                     # travelling: the clock has not started
    run(ex, v, seconds=29.8, arrive=True)
    assert ex.nav_index == 1
    run(ex, v, seconds=0.5, arrive=True)
    assert ex.nav_index == 2
    run(ex, v, seconds=1000.0, arrive=True)
    assert ex.nav_index == 2 and ex.state == ACTIVE
    assert v.events.count("reached item 2") == 1


def test_do_items_run_when_their_nav_item_starts_and_condition_delay_holds_them():
    ex, v = started(mission(wp(1, 100.0), make_item(2, it.NAV_LOITER_TIME, LAT0 + 100 / 111_000.0, LON0, 30.0),
                            do(3, it.DO_SET_SERVO, 9, 1900), do(4, it.CONDITION_DELAY, 5.0),
                            do(5, it.DO_SET_RELAY, 0, 1), make_item(6, it.NAV_RETURN_TO_LAUNCH)))
    run(ex, v, seconds=20.0)
    assert v.servos == []                                        # not on the leg to the site
    run(ex, v, arrive=True)                                      # at the site: loiter starts
    assert v.servos and v.servos[0][1:] == (9, 1900)
    t_release = v.servos[0][0]
    run(ex, v, seconds=4.8)
    assert v.relays == []
    run(ex, v, seconds=0.4)
    assert v.relays == [(0, True)]
    assert v.t - t_release == pytest.approx(5.2, abs=0.11)
    run(ex, v, seconds=29.0, arrive=True)                       # there: the loiter's 30 s run
    assert ex.nav_index == 2
    run(ex, v, seconds=2.0)
    assert ex.nav_index == 6 and v.legs[-1][1] == (-1.0, -1.0)  # RTL to the return point
    assert v.joined == [v.legs[-1][-1]]        # ... joined from the site: only home is given
    run(ex, v, arrive=True)
    assert v.events[-1] == "Mission Complete"


def test_do_items_of_a_nav_item_that_ends_first_are_reported_not_run():
    ex, v = started(mission(wp(1, 100.0), do(2, it.CONDITION_DELAY, 60.0), do(3, it.DO_SET_SERVO, 9, 1900),
                            wp(4, 200.0)))
    run(ex, v, seconds=1.0, arrive=True)
    assert v.servos == [] and any("items 2, 3 not run: item 1 ended first" in e for e in v.events)


def test_do_change_speed_and_set_home():
    ex, v = started(mission(do(1, it.DO_CHANGE_SPEED, 1, 2.2), wp(2, 100.0), do(3, it.DO_SET_HOME, 1.0),
                            make_item(4, it.DO_SET_HOME, 26.5, -80.5), wp(5, 200.0),
                            do(6, it.DO_CHANGE_SPEED, 1, -1), wp(7, 300.0)))
    run(ex, v)
    run(ex, v)
    assert v.speeds[-1] == 2.2 and v.homes == [(None, None), (26.5, -80.5)]
    run(ex, v, arrive=True)
    run(ex, v, arrive=False)
    assert v.speeds[-1] == 1.0                                   # -1: back to the default


def test_do_jump_repeats_its_count_then_goes_on():
    ex, v = started(mission(wp(1, 10.0), wp(2, 20.0), do(3, it.DO_JUMP, 1, 2), wp(4, 40.0)))
    visited = []
    for _ in range(10):
        run(ex, v)
        visited.append(ex.nav_index)
        run(ex, v, arrive=True)
        if ex.state == COMPLETE:
            break
    assert visited == [1, 2, 1, 2, 1, 2, 4]                       # 2 jumps back = 3 passes


def test_do_jump_forever_and_a_jump_loop_without_nav_items_ends():
    ex, v = started(mission(wp(1, 10.0), do(2, it.DO_JUMP, 1, -1)))
    for _ in range(20):
        run(ex, v, arrive=True)
    assert ex.state == ACTIVE
    ex2, v2 = started(mission(wp(1, 10.0), do(2, it.DO_CHANGE_SPEED, 1, 1.0), do(3, it.DO_JUMP, 2, -1)))
    run(ex2, v2, arrive=True)
    run(ex2, v2, arrive=True)
    assert ex2.state == COMPLETE and any("DO_JUMP loop" in e for e in v2.events)


def test_nav_delay_and_zero_position_means_here():
    ex, v = started(mission(make_item(1, it.NAV_DELAY, param1=3.0, frame=it.FRAME_MISSION),
                            make_item(2, it.NAV_WAYPOINT, 0.0, 0.0), wp(3, 50.0)))
    run(ex, v, seconds=2.9)
    assert ex.nav_index == 1 and v.stations[-1][0] == (0.0, 0.0)
    run(ex, v, seconds=0.3)
    assert ex.nav_index == 2 and v.legs[-1][1] == (0.0, 0.0)        # 0, 0: where the boat is


def test_resume_after_a_mode_change_continues_the_current_item_on_its_leg():
    ex, v = started(mission(wp(1, 100.0), wp(2, 200.0), wp(3, 300.0)))
    run(ex, v)
    run(ex, v, arrive=True)
    run(ex, v)
    assert ex.nav_index == 2
    ex.pause()
    assert ex.state == PAUSED and ex.current_seq == 2
    run(ex, v, seconds=5.0)                                      # not flown while paused
    legs = len(v.legs)
    ex.resume()
    run(ex, v)
    assert ex.nav_index == 2 and len(v.legs) == legs + 1
    assert v.legs[-1][:2] == ((100.0, 0.0), (200.0, 0.0))        # the planned leg is rejoined


def test_set_current_and_restart_after_complete():
    ex, v = started(mission(wp(1, 100.0), wp(2, 200.0), wp(3, 300.0)))
    run(ex, v)
    ex.set_current(3)
    run(ex, v)
    assert ex.nav_index == 3 and v.legs[-1][0] == (0.0, 0.0)      # from where the boat is
    run(ex, v, arrive=True)
    assert ex.state == COMPLETE
    ex.resume()                                                  # AUTO again: from the start
    run(ex, v)
    assert ex.nav_index == 1


def test_replacing_the_mission_while_flying_keeps_the_seq_or_restarts_at_1():
    ex, v = started(mission(wp(1, 100.0), wp(2, 200.0), wp(3, 300.0)))
    run(ex, v)
    run(ex, v, arrive=True)
    run(ex, v)
    ex.replace(mission(wp(1, 10.0), wp(2, 20.0), wp(3, 30.0)))
    run(ex, v)
    assert ex.nav_index == 2 and v.legs[-1][1] == (20.0, 0.0)
    ex.replace(mission(wp(1, 5.0)))
    run(ex, v)
    assert ex.nav_index == 1 and v.legs[-1][1] == (5.0, 0.0)


def test_items_that_end_at_once_end_at_most_two_a_tick():
    """A DO_JUMP loop of a NAV item that ends at once (NAV_DELAY 0): the executor does not spin
    through it within a tick (it ran ~len(mission) passes and hundreds of "reached" a tick); the
    next item still begins in the tick its predecessor ended."""
    from autopilot.navigation.executor import NAV_ENDS_PER_TICK
    delay0 = make_item(1, it.NAV_DELAY, param1=0.0, frame=it.FRAME_MISSION)
    ex, v = started(mission(delay0, do(2, it.DO_JUMP, 1, -1)))
    for _ in range(10):
        before = len(v.events)
        run(ex, v)
        assert len([e for e in v.events[before:] if e.startswith("reached item")]) <= NAV_ENDS_PER_TICK
    assert ex.state == ACTIVE
    ex2, v2 = started(mission(wp(1, 10.0), make_item(2, it.NAV_DELAY, param1=0.0, frame=it.FRAME_MISSION),
                              wp(3, 30.0)))
    run(ex2, v2)
    run(ex2, v2, arrive=True)           # item 1 ends, NAV_DELAY 0 ends, item 3 waits a tick
    assert ex2.nav_index == 2
    run(ex2, v2)
    assert ex2.nav_index == 3 and v2.legs[-1][1] == (30.0, 0.0)
