"""Joining a leg of which only the destination is the operator's (RTL, GUIDED): the line
begins where the turn onto it ends (``Navigator.join_point``)."""
import math

import pytest

from apps.sitl_main import build_sitl_stack
from autopilot.config import AutopilotConfig, LogConfig
from autopilot.navigation.guidance import path_errors
from autopilot.navigation.navigator import GoThenStay, Navigator, NavState
from autopilot.parameters import default_registry
from hal.geodesy import wrap_pi
from sim.environment import CurrentSpec, Environment
from tests.navigation.guided_flight import arm_and_go

HOME = (-100.0, 0.0)


def navigator_at(psi, u=0.6, r=0.0, drift_ne=(0.0, 0.0)):
    nav = Navigator(default_registry(), 4.29, lambda kind, detail: None)
    nav.follower.drift_ne = drift_ne
    nav.track(NavState(0.0, 0.0, 0.0, psi, u, 0.0, r, 0.02))
    return nav


def turning_diameter(nav):
    p = nav.follower.p
    return 2.0 * p.turn_speed_m_s / p.turn_rate_rad_s


def test_a_boat_pointing_away_joins_the_line_home_where_its_turn_ends():
    nav = navigator_at(psi=0.0)                          # heading north, home 100 m south
    go = GoThenStay((0.0, 0.0), HOME)
    go.fly(nav, 1.5, stay=False)
    leg = nav.follower.leg
    assert (leg.bn, leg.be) == HOME
    # the reversal carries it across: it begins a turning diameter or so to the side of the
    # boat (and about abeam of it), and heads home from there
    assert abs(leg.an) < 0.5 * abs(leg.ae)
    assert 0.7 * turning_diameter(nav) < abs(leg.ae) < 2.0 * turning_diameter(nav)
    assert leg.pi_h == pytest.approx(math.atan2(HOME[1] - leg.ae, HOME[0] - leg.an))
    # the first heading the follower commands turns the boat to the side the line was put on
    turn = wrap_pi(nav.follower.psi_d - 0.0)
    assert math.copysign(1.0, turn) == math.copysign(1.0, leg.ae)


def test_the_turn_is_planned_in_the_drift():
    calm = navigator_at(psi=0.0)
    calm_origin = calm.join_point((0.0, 0.0), HOME, 1.5)
    drift = navigator_at(psi=0.0, drift_ne=(0.3, 0.0))     # setting north, the way the bow points
    origin = drift.join_point((0.0, 0.0), HOME, 1.5)
    assert origin[0] > calm_origin[0] + 2.0                # carried further on through the turn


def test_the_origin_is_kept_on_the_leg_s_heading_or_too_near_its_end():
    ahead = navigator_at(psi=math.pi)                      # already heading home
    assert ahead.join_point((0.0, 0.0), HOME, 1.5) == (0.0, 0.0)
    near = navigator_at(psi=0.0)                           # the turn would take it most of the way
    assert near.join_point((0.0, 0.0), (-5.0, 0.0), 1.5) == (0.0, 0.0)


def test_from_an_approach_point_the_last_part_is_not_joined():
    # the approach leg's wheel-over flies the turn onto the last part: its line stays the one
    # planned up the drift from the approach point
    nav = navigator_at(psi=0.0, u=1.0, drift_ne=(0.0, 0.2))
    go = GoThenStay((0.0, 0.0), (100.0, 0.0))
    go.approach, go._planned, go._at_approach = (100.0, 10.0), True, True
    nav.track(NavState(1.0, 99.0, 10.0, math.pi / 2, 1.0, 0.0, 0.0, 0.02))
    go.fly(nav, 1.0, stay=True)
    leg = nav.follower.leg
    assert (leg.an, leg.ae) == (100.0, 10.0) and (leg.bn, leg.be) == (100.0, 0.0)


# ---------------------------------------------------------------------------- the whole stack
def fly_a_reversal() -> dict:
    """GUIDED north at 1.5 m/s (lockstep SITL, 0.2 m/s current setting east); 40 m out, GUIDED
    to a point 90 m behind: the largest turn back against the reversal's direction after it
    (the heading unwrapped, 1 s steps), and the farthest the boat is from the line it flies
    beyond the first 15 m of it."""
    stack, sitl = build_sitl_stack(AutopilotConfig(log=LogConfig(enabled=False)), seed=0,
                                   env=Environment(current=CurrentSpec(0.2, 90.0)))
    ap = stack.autopilot
    try:
        t, _ = arm_and_go(stack, sitl, (200.0, 0.0), 1.5)
        while sitl.truth.north_m < 40.0:
            t += 0.5
            stack.loop.run(t)
        assert ap.go_to(*ap.nav.to_deg(-50.0, 0.0), 1.5)[0]
        heading, off = [sitl.truth.psi_rad], []
        while not ap.active.leg.arrived and t < 300.0:
            t += 1.0
            stack.loop.run(t)
            heading.append(heading[-1] + wrap_pi(sitl.truth.psi_rad - heading[-1]))
            leg = ap.nav.follower.leg
            n, e = ap.nav.position_ne()
            x, y = path_errors(n, e, leg.an, leg.ae, leg.cos_p, leg.sin_p)
            if x > 15.0:
                off.append(abs(y))
        assert ap.active.leg.arrived, "never arrived"
        side = math.copysign(1.0, next(h - heading[0] for h in heading if abs(h - heading[0]) > 1.5))
        swung = [side * (h - heading[0]) for h in heading]
        back = max(max(swung[:i + 1]) - swung[i] for i in range(len(swung)))
        return {"turned_back_deg": math.degrees(back), "off_max_m": max(off)}
    finally:
        stack.close()


def test_a_reversal_onto_a_goal_behind_is_one_turn_then_a_straight_line():
    # from the boat's position the line is one the reversal swings a turning diameter off:
    # the boat came back to it in an S (turned back by more than 40 deg) and overshot it
    # beyond its first 15 m
    r = fly_a_reversal()
    assert r["turned_back_deg"] < 25.0, r
    assert r["off_max_m"] < 0.8, r
