"""Guidance geometry on paper-made cases: errors, laws, switching, short/duplicate/behind legs."""
import math

import pytest

from autopilot.navigation.guidance import (WO_SPEED_MARGIN_M_S, GuidanceParams, PathFollower, TurnCommit,
                                           alos_drift_rate, capture_speed, alos_heading, drift_across_bow, drift_update,
                                           ilos_heading,
                                           los_heading, make_leg, path_errors, turn_rollout_m,
                                           turn_speed, wheel_over_m)

P = GuidanceParams()


def rollout_point(leg, u, drift=(0.0, 0.0), p=P):
    """Distance before the corner at which ``turn_rollout_m`` first puts a boat on the leg's
    line (heading along it, no yaw rate, surge u) onto the next line (bisection), the turn
    flown at the capture's speed as the follower rolls it out (``capture_speed``)."""
    pi_next = math.atan2(leg.next_dest[1] - leg.be, leg.next_dest[0] - leg.bn)
    lo, hi = 0.0, leg.wheel_over_max_m
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        n, e = leg.bn - mid * leg.cos_p, leg.be - mid * leg.sin_p
        _, y = path_errors(n, e, leg.bn, leg.be, math.cos(pi_next), math.sin(pi_next))
        if turn_rollout_m(y, leg.pi_h, 0.0, u, pi_next, drift, capture_speed(leg.speed_m_s),
                          leg.end_speed_m_s, p) <= 0.0:
            lo = mid
        else:
            hi = mid
    return lo


def follower(law="alos", origin=(0.0, 0.0), dest=(100.0, 0.0), next_dest=None, speed=1.5):
    f = PathFollower(GuidanceParams(law=law))
    f.set_leg(make_leg(origin, dest, speed, 2.0, next_dest, f.p))
    return f


def test_cross_track_is_positive_to_starboard_of_the_path():
    # a path north: starboard is east
    assert path_errors(10.0, 3.0, 0.0, 0.0, 1.0, 0.0) == pytest.approx((10.0, 3.0))
    # a path east (pi_h = 90 deg): starboard is south
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    assert path_errors(-2.0, 5.0, 0.0, 0.0, c, s) == pytest.approx((5.0, 2.0))


def test_los_steers_back_toward_the_path():
    assert los_heading(0.0, 0.0, 10.0) == 0.0
    assert los_heading(0.0, 10.0, 10.0) == pytest.approx(-math.pi / 4)   # east of a north path: turn west
    assert los_heading(0.0, -10.0, 10.0) == pytest.approx(math.pi / 4)


def test_alos_crab_angle_pays_the_drift_exactly_on_the_line():
    # 0.3 m/s drift to starboard at 1.5 m/s: heading asin(0.2) to port of the path
    assert alos_heading(0.0, 0.0, 12.0, 0.3, 1.5) == pytest.approx(-math.asin(0.2))
    # equilibrium: cross-track rate U sin(psi - pi_h) + w is zero on the line
    assert 1.5 * math.sin(alos_heading(0.0, 0.0, 12.0, 0.3, 1.5)) + 0.3 == pytest.approx(0.0)
    assert alos_drift_rate(1.0, 12.0, 2e-3) == pytest.approx(2e-3 * 12.0 / math.hypot(12.0, 1.0))
    assert ilos_heading(0.0, 0.0, 10.0, 10.0, 0.5) == pytest.approx(-math.atan(0.5))


def test_drift_estimate_learns_the_component_across_the_bow():
    c, info = (0.0, 0.0), (2.0, 0.0, 2.0)
    for _ in range(5000):     # heading north, 0.3 m/s drift east shows as sway to starboard
        c, info = drift_update(c, info, 0.0, 0.3, 0.02, 0.1)
    assert c[1] == pytest.approx(0.3, abs=1e-3) and c[0] == pytest.approx(0.0)
    assert info == (2.0, 0.0, pytest.approx(10.0))        # learnt across the bow only, 1/k at most
    # without a model of the hull's sway a turn (|r| above 2 deg/s) measures nothing
    assert drift_across_bow(0.0, 0.0, 0.0, 1.5, 0.3, math.radians(5.0), P) is None
    assert drift_across_bow(0.0, 0.0, 0.0, 1.5, 0.3, math.radians(1.0), P) == 0.3


def test_switching_on_the_acceptance_circle():
    f = follower()
    assert not f.update(97.0, 0.0, 0.0, 1.5, 0.0, 0.02)
    assert f.update(98.5, 1.0, 0.0, 1.5, 0.0, 0.02)            # 1.8 m from it: inside 2 m


def test_switching_on_the_line_square_to_the_leg():
    f = follower()
    assert not f.update(90.0, 6.0, 0.0, 1.5, 0.0, 0.02)
    assert not f.update(99.9, 6.0, 0.0, 1.5, 0.0, 0.02)
    assert f.update(100.1, 6.0, 0.0, 1.5, 0.0, 0.02)           # 6 m abeam, past the finish line


def test_waypoint_behind_the_boat_is_flown_to_not_skipped():
    # the leg starts with the boat already past the finish line: only the circle ends it
    f = follower(origin=(0.0, 0.0), dest=(20.0, 0.0))
    assert not f.update(30.0, 0.0, 0.0, 1.0, 0.0, 0.02)
    assert math.degrees(f.psi_d) % 360 != pytest.approx(0.0)    # it turns around
    f2 = PathFollower(P)
    f2.set_leg(make_leg((30.0, 0.0), (20.0, 0.0), 1.0, 2.0, None, P))   # from here, back south
    assert not f2.update(30.0, 0.0, 0.0, 1.0, 0.0, 0.02)
    # the boat heads north: the reversal is committed to one side, at most 90 deg ahead
    assert f2.turn.direction != 0
    assert abs(math.remainder(f2.psi_d - 0.0, math.tau)) == pytest.approx(math.pi / 2)
    assert f2.u_d == pytest.approx(P.speed_min_m_s)


def test_leg_shorter_than_the_lookahead():
    f = follower(dest=(3.0, 0.0))                                 # Delta is 12.9 m
    assert not f.update(0.0, 2.0, 0.0, 1.0, 0.0, 0.02)
    assert -math.pi / 2 < math.remainder(f.psi_d, math.tau) < 0.0    # back toward the line
    assert f.update(1.5, 0.5, 0.0, 1.0, 0.0, 0.02)              # in the circle


def test_duplicate_waypoints_point_at_the_waypoint():
    f = follower(origin=(10.0, 10.0), dest=(10.0, 10.0))
    assert not f.update(0.0, 10.0, 0.0, 1.0, 0.0, 0.02)
    assert f.psi_d == pytest.approx(0.0)                          # due north to it
    assert math.isfinite(f.y_e)
    assert f.update(9.0, 10.0, 0.0, 1.0, 0.0, 0.02)


def test_turn_speed_and_wheel_over_from_the_turn_angle():
    assert turn_speed(math.radians(5.0), 1.5, P) == 1.5          # gentle: no slowing
    u90 = turn_speed(math.pi / 2, 1.5, P)
    assert u90 == P.turn_speed_m_s < 1.5
    assert turn_speed(math.radians(170.0), 1.5, P) == P.speed_min_m_s   # reversal
    # the heading loop keeps closing the new line for T_lag + dchi / (2 r_t)
    assert wheel_over_m(math.pi / 2, u90, 0.0, P) == pytest.approx(
        u90 * (P.turn_lag_s + 0.25 * math.pi / P.turn_rate_rad_s))
    assert wheel_over_m(math.pi / 2, u90, 0.0, P) > wheel_over_m(math.radians(30.0), u90, 0.0, P) > 0.0
    assert wheel_over_m(math.pi / 2, u90, 0.3, P) > wheel_over_m(math.pi / 2, u90, 0.0, P)  # drift outward
    assert wheel_over_m(math.radians(170.0), u90, 0.0, P) == 0.0     # a reversal stops at the point
    leg = make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 20.0), P)
    assert leg.wheel_over_m > 0.0 and leg.end_speed_m_s == pytest.approx(u90)
    # the heading is stepped where the rollout of the turn ends on the next line: a little
    # beyond the formula's point, which leaves out that the boat speeds up out of the turn
    wo = rollout_point(leg, u90)
    assert leg.wheel_over_m < wo < leg.wheel_over_m + 2.5
    f = PathFollower(P)
    f.set_leg(leg)
    assert not f.update(100.0 - wo - 1.0, 0.0, 0.0, u90, 0.0, 0.02)
    assert f.update(100.0 - wo + 0.1, 0.0, 0.0, u90, 0.0, 0.02)   # the turn begins
    f.set_leg(make_leg((100.0, 0.0), (100.0, 20.0), 1.5, 2.0, None, P))
    assert f.turning                                # the next leg opens with the heading stepped
    f.update(100.0 - wo, 0.0, 0.0, u90, 0.0, 0.02)
    assert f.psi_d == pytest.approx(math.pi / 2)    # its path angle, no LOS term (no drift)


def test_speed_brakes_toward_the_turn():
    leg = make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 20.0), P)
    f = PathFollower(P)
    f.set_leg(leg)
    f.update(10.0, 0.0, 0.0, 1.5, 0.0, 0.02)
    assert f.u_d == 1.5
    f.update(100.0 - leg.wheel_over_m - 1.0, 0.0, 0.0, 1.5, 0.0, 0.02)
    assert f.u_d < 1.0


def test_the_wheel_over_point_waits_for_the_braking_a_boat_at_cruise_speed_still_has_room_for():
    # 1.5 m/s toward a 90 deg turn planned at 0.6 m/s: at the distance a boat still at 1.5 m/s
    # would need, there is room to coast down first, so the heading is not stepped there
    leg = make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 40.0), P)
    at_cruise = wheel_over_m(leg.turn_rad, leg.end_speed_m_s + WO_SPEED_MARGIN_M_S, 0.0, P)
    assert at_cruise > leg.wheel_over_m
    f = PathFollower(P)
    f.set_leg(leg)
    assert not f.update(100.0 - at_cruise + 0.1, 0.0, 0.0, 1.5, 0.0, 0.02)
    # a boat that did not brake, at the planned point, wheels over earlier than planned
    f = PathFollower(P)
    f.set_leg(leg)
    assert f.update(100.0 - leg.wheel_over_m - 1.0, 0.0, 0.0, 1.5, 0.0, 0.02)
    # ... and one at the turn's speed where its rollout puts it
    wo = rollout_point(leg, leg.end_speed_m_s)
    f = PathFollower(P)
    f.set_leg(leg)
    assert not f.update(100.0 - wo - 0.1, 0.0, 0.0, leg.end_speed_m_s, 0.0, 0.02)
    assert f.update(100.0 - wo + 0.1, 0.0, 0.0, leg.end_speed_m_s, 0.0, 0.02)


def test_the_wheel_over_point_follows_the_drift_learnt_after_the_leg_began():
    # east, then north, at the turn's speed; a current toward the east (0.3 m/s), learnt only
    # on this leg (the leg's formula point knows none): the rollout carries the boat on across
    # the next line during the turn, so it turns earlier than in still water
    leg = make_leg((0.0, 0.0), (0.0, 100.0), 1.5, 2.0, (40.0, 100.0), P)
    u = leg.end_speed_m_s
    still = rollout_point(leg, u)
    wo = rollout_point(leg, u, (0.0, 0.3))
    assert wo > still + 1.0 and still > leg.wheel_over_m
    f = PathFollower(P)
    f.set_leg(leg)
    f.drift_ne = (0.0, 0.3)
    assert not f.update(0.0, 100.0 - wo - 0.1, math.pi / 2, u, 0.0, 0.02)
    assert f.update(0.0, 100.0 - wo + 0.1, math.pi / 2, u, 0.0, 0.02)


def test_a_boat_already_swinging_toward_the_next_line_wheels_over_later():
    leg = make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 40.0), P)
    u = leg.end_speed_m_s
    wo = rollout_point(leg, u)
    assert wo - 0.5 > leg.wheel_over_m           # (before the formula's point)
    f = PathFollower(P)
    f.set_leg(leg)
    assert not f.update(100.0 - wo + 0.5, 0.0, 0.0, u, P.turn_rate_rad_s, 0.02)
    f = PathFollower(P)
    f.set_leg(leg)
    assert f.update(100.0 - wo + 0.5, 0.0, 0.0, u, 0.0, 0.02)


def test_a_planned_turn_is_flown_at_the_turn_speed_not_slowed_to_the_least():
    # the wheel-over point assumes the boat keeps closing the new line at the turn's speed
    leg = make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 40.0), P)
    f = PathFollower(P)
    f.set_leg(leg)
    assert f.update(100.0 - leg.wheel_over_m + 0.1, 0.0, 0.0, leg.end_speed_m_s, 0.0, 0.02)
    f.set_leg(make_leg((100.0, 0.0), (100.0, 40.0), 1.5, 2.0, None, P))
    f.update(100.0 - leg.wheel_over_m, 0.0, 0.0, leg.end_speed_m_s, 0.0, 0.02)   # 90 deg off heading
    assert f.turning and f.u_d == pytest.approx(P.turn_speed_m_s)
    # off heading outside a planned turn (joining a leg from astern): the least speed
    f = PathFollower(P)
    f.set_leg(make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, None, P))
    f.update(0.0, 0.0, math.pi / 2, 0.6, 0.0, 0.02)
    assert not f.turning and f.u_d == pytest.approx(P.speed_min_m_s)


def test_a_turn_that_crosses_the_next_line_early_keeps_the_turn_speed():
    # across the new line still 90 deg off its heading (LOS from there): the turn goes on at
    # the turn's speed, not the least speed a boat joining a leg from astern slows to
    leg = make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 40.0), P)
    f = PathFollower(P)
    f.set_leg(leg)
    assert f.update(95.0, 0.0, 0.0, P.turn_speed_m_s, 0.0, 0.02)
    f.set_leg(make_leg((100.0, 0.0), (100.0, 40.0), 1.5, 2.0, None, P))
    f.update(95.0, 0.0, 0.0, P.turn_speed_m_s, 0.0, 0.02)
    assert f.turning
    f.update(101.0, 0.5, 0.0, P.turn_speed_m_s, 0.0, 0.02)      # across the line, heading north
    assert not f.turning and f.u_d == pytest.approx(P.turn_speed_m_s)


def test_turn_commit_never_dithers_through_a_reversal():
    turn = TurnCommit()
    psi_target = math.pi                       # dead astern of a boat heading north
    psi = 0.0
    first = turn.heading(psi_target, psi, r=0.0)
    side = turn.direction
    assert side != 0 and abs(math.remainder(first - psi, math.tau)) == pytest.approx(math.pi / 2)
    # noise that flips the shortest way round does not flip the turn
    for noise in (0.01, -0.01, 0.02, -0.02):
        cmd = turn.heading(psi_target + noise, psi, r=0.0)
        assert math.copysign(1.0, math.remainder(cmd - psi, math.tau)) == side
    psi = side * math.radians(100.0)          # most of the way round: released
    assert turn.heading(psi_target, psi, 0.0) == pytest.approx(psi_target)
    assert turn.direction == 0


def test_the_dataclass_defaults_are_the_parameters_defaults_for_the_wamv():
    import dataclasses

    import vessel
    from autopilot.navigation.navigator import guidance_params
    from autopilot.parameters import default_registry
    length = vessel.load_vehicle().L_oa_m
    from autopilot.navigation.guidance import NavParameters
    from_params = guidance_params(default_registry().view(NavParameters), length)
    for field in dataclasses.fields(GuidanceParams):
        assert getattr(from_params, field.name) == pytest.approx(getattr(P, field.name)), field.name


def test_on_a_short_crossing_leg_the_second_turn_is_stepped_while_the_first_still_swings():
    # a 16 m crossing leg east between two lines, the next one south: the boat 12 m before its
    # corner, still swinging out of the first turn (45 deg, 8 deg/s, 1 m/s).  Stepping the
    # heading now brings it onto the next line, 12 m away -- beyond the formula's cap
    # (WO_MAX_FRACTION of the leg) but within the rollout's window: it wheels over there
    # instead of stopping the swing and starting it again 2 m on, across the line by then
    leg = make_leg((100.0, 0.0), (100.0, 16.0), 1.3, 2.0, (0.0, 16.0), P)
    assert leg.wheel_over_max_m < 12.0 < leg.rollout_max_m < 13.0

    def wheels_over(to_corner_m, psi_deg, u=1.0):
        f = PathFollower(P)
        f.set_leg(leg)
        return f.update(100.0, 16.0 - to_corner_m, math.radians(psi_deg), u, P.turn_rate_rad_s, 0.02)

    def rollout(to_corner_m, psi_deg, u=1.0):
        _, y_next = path_errors(100.0, 16.0 - to_corner_m, 100.0, 16.0, -1.0, 0.0)
        return turn_rollout_m(y_next, math.radians(psi_deg), P.turn_rate_rad_s, u, math.pi, (0.0, 0.0),
                              capture_speed(1.3), leg.end_speed_m_s, P)

    assert rollout(12.0, 45.0) < 0.0 and wheels_over(12.0, 45.0)
    assert rollout(12.5, 60.0) > 0.0 and not wheels_over(12.5, 60.0)   # it would end short
    # beyond the window the rollout is not run, even where it would step
    assert rollout(13.5, 20.0, 1.3) < 0.0 and not wheels_over(13.5, 20.0, 1.3)
