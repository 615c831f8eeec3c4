"""The guidance laws closed around a kinematic boat in a cross current: LOS settles off the line
by Delta w / U, ALOS's adaptation takes the drift out (it learns w, the boat returns to the
line), ILOS's integral does; either side of the path.  And the laws' formulas on their own:
(12.79), Fossen 2023's ALOS with its crab saturation and speed floor, (12.108)-(12.109)."""
import math

import pytest

from autopilot.navigation.guidance import (ADAPT_MIN_SPEED_M_S, DRIFT_MAX_YAW_RATE_RAD_S, REVERSAL_RAD,
                                           TURN_DECEL_M_S2, GuidanceParams, PathFollower, TurnCommit,
                                           alos_drift_rate, alos_heading, braking_speed, drift_across_bow,
                                           drift_update, ilos_heading, ilos_integral_rate, los_heading,
                                           make_leg, path_errors, turn_entry_speed, turn_speed, wheel_over_m)

U = 1.5                     # speed through the water, m/s
HEADING_TAU_S = 3.0         # the boat's heading follows the command as a first-order lag


def fly(law, w_m_s, seconds, dt=0.1):
    """A leg north at U in a current w to the east (starboard); the follower's cross-track error
    at every tick and the follower."""
    p = GuidanceParams(law=law)
    f = PathFollower(p)
    f.set_leg(make_leg((0.0, 0.0), (5000.0, 0.0), U, 2.0, None, p))
    n = e = psi = r = 0.0
    ys = []
    for _ in range(int(round(seconds / dt))):
        f.update(n, e, psi, U + w_m_s * math.sin(psi), r, dt, w_m_s * math.cos(psi))
        r = math.remainder(f.psi_d - psi, 2 * math.pi) / HEADING_TAU_S
        psi += r * dt
        n += U * math.cos(psi) * dt
        e += (U * math.sin(psi) + w_m_s) * dt
        ys.append(f.y_e)
    return ys, f


@pytest.mark.parametrize("w", [0.3, -0.3])
def test_los_settles_off_the_line_by_the_lookahead_times_drift_over_speed(w):
    ys, f = fly("los", w, 600.0)
    offset = GuidanceParams().lookahead_m * w / U
    assert ys[-1] == pytest.approx(offset, rel=0.1)
    assert max(ys[-600:]) - min(ys[-600:]) < 0.01                       # settled


@pytest.mark.parametrize("w", [0.3, -0.3])
def test_alos_learns_the_drift_and_brings_the_boat_back_to_the_line(w):
    ys, f = fly("alos", w, 1200.0)
    assert max(abs(y) for y in ys[-600:]) < 0.1                         # the last minute
    assert f.w_hat == pytest.approx(w, abs=0.03)                        # what it learnt
    assert abs(ys[3000]) < abs(GuidanceParams().lookahead_m * w / U)    # better than LOS on the way


@pytest.mark.parametrize("w", [0.3, -0.3])
def test_ilos_integrates_the_drift_out(w):
    ys, f = fly("ilos", w, 600.0)
    assert max(abs(y) for y in ys[-600:]) < 0.05
    assert math.copysign(1.0, f.y_int) == math.copysign(1.0, w)


def test_path_errors_on_a_slanted_path():
    pi_h = math.radians(30.0)
    x_e, y_e = path_errors(10.0, 8.0, 2.0, 1.0, math.cos(pi_h), math.sin(pi_h))
    assert x_e == pytest.approx(8.0 * math.cos(pi_h) + 7.0 * math.sin(pi_h))
    assert y_e == pytest.approx(-8.0 * math.sin(pi_h) + 7.0 * math.cos(pi_h))


def test_the_laws_formulas():
    assert los_heading(0.4, 3.0, 6.0) == pytest.approx(0.4 - math.atan(0.5))
    assert alos_heading(0.4, 3.0, 6.0, 0.3, 1.2) == pytest.approx(0.4 - math.asin(0.25) - math.atan(0.5))
    # the crab saturates at asin(0.95), and U is never taken below 0.3 m/s
    assert alos_heading(0.0, 0.0, 6.0, 2.0, 1.0) == pytest.approx(-math.asin(0.95))
    assert alos_heading(0.0, 0.0, 6.0, -2.0, 1.0) == pytest.approx(math.asin(0.95))
    assert alos_heading(0.0, 0.0, 6.0, 0.15, 0.1) == pytest.approx(-math.asin(0.5))
    assert alos_drift_rate(3.0, 4.0, 0.01) == pytest.approx(0.01 * 4.0 * 3.0 / 5.0)
    assert alos_drift_rate(-3.0, 4.0, 0.01) == pytest.approx(-0.024)
    assert ilos_heading(0.4, 1.0, 6.0, 4.0, 0.5) == pytest.approx(0.4 - math.atan(3.0 / 6.0))
    assert ilos_integral_rate(1.0, 6.0, 4.0, 0.5) == pytest.approx(6.0 * 1.0 / (36.0 + 9.0))


def test_turn_speeds_at_the_thresholds():
    p = GuidanceParams()
    assert turn_speed(math.radians(20.0), 1.5, p) == 1.5
    assert turn_speed(math.radians(20.5), 1.5, p) == p.turn_speed_m_s
    assert turn_speed(math.radians(119.0), 1.5, p) == p.turn_speed_m_s
    assert turn_speed(math.radians(120.0), 1.5, p) == p.speed_min_m_s
    assert turn_speed(math.radians(60.0), 0.4, p) == 0.4                  # never faster than the leg


def test_turn_commit_passes_small_changes_and_commits_large_ones_to_one_side():
    t = TurnCommit()
    assert t.heading(math.radians(100.0), 0.0, 0.0) == math.radians(100.0) and t.direction == 0
    assert t.heading(math.radians(150.0), 0.0, 0.0) == pytest.approx(math.radians(90.0))
    assert t.direction == 1
    # still committed to starboard although the target is now "to port" by the short way
    assert t.heading(math.radians(150.0), math.radians(-60.0), 0.0) == pytest.approx(math.radians(30.0))
    assert t.heading(math.radians(150.0), math.radians(70.0), 0.0) == math.radians(150.0)   # < 90 left
    assert t.direction == 0
    dead_astern = TurnCommit()
    assert dead_astern.heading(math.pi, 0.0, -0.1) == pytest.approx(-math.radians(90.0))   # turning to port


def test_the_drift_estimate_learns_fast_at_first_then_averages_and_not_in_turns():
    f = PathFollower(GuidanceParams())
    p = f.p
    f.learn_drift(0.0, 1.5, 0.3, 0.0, 0.02)              # heading north, 0.3 m/s sway to starboard
    assert f.drift_ne == pytest.approx((0.0, p.drift_gain_start_1_s * 0.02 * 0.3))
    assert f.drift_learnt_s == pytest.approx(0.02)
    before = f.drift_ne
    f.learn_drift(0.0, 1.5, 0.3, math.radians(5.0), 0.02)  # turning: nothing learnt
    assert f.drift_ne == before
    f.learn_drift(0.0, 0.1, 0.3, 0.0, 0.02)              # too slow: nothing either
    assert f.drift_ne == before
    for _ in range(int(1.0 / p.drift_gain_1_s / 0.02)):  # the heading held long: the floor gain
        f.learn_drift(0.0, 1.5, 0.3, 0.0, 0.02)
    before = f.drift_ne
    f.learn_drift(0.0, 1.5, 0.0, 0.0, 0.5)
    assert f.drift_ne == pytest.approx((0.0, before[1] - p.drift_gain_1_s * 0.5 * before[1]))
    f2 = PathFollower(GuidanceParams())
    for _ in range(25):                                  # 0.5 s learnt (no drift)
        f2.learn_drift(0.0, 1.5, 0.0, 0.0, 0.02)
    f2.learn_drift(0.0, 1.5, 0.3, 0.0, 0.02)             # gain 1 / (0.5 + 2): between the two
    assert f2.drift_ne[1] == pytest.approx(1.0 / 2.5 * 0.02 * 0.3)
    assert f2.drift_learnt_s == pytest.approx(0.52)


def test_a_new_speed_rebuilds_the_leg_and_its_turn():
    p = GuidanceParams()
    f = PathFollower(p)
    f.set_leg(make_leg((0.0, 0.0), (100.0, 0.0), 1.5, 2.0, (100.0, 100.0), p))
    leg = f.leg
    f.set_speed(1.5)
    assert f.leg is leg                                   # the same speed: the same leg
    f.drift_ne = (0.2, 0.0)                               # north: across the next (east) line
    f.set_speed(0.5)
    assert f.leg.speed_m_s == 0.5 and f.leg.end_speed_m_s == turn_speed(math.pi / 2, 0.5, p)
    assert (f.leg.an, f.leg.ae, f.leg.bn, f.leg.be, f.leg.radius_m, f.leg.next_dest) == \
        (0.0, 0.0, 100.0, 0.0, 2.0, (100.0, 100.0))
    assert f.leg.drift_out_m_s == pytest.approx(0.2)      # the drift it was built with: outward


def test_the_crab_saturates_beyond_0_95_of_the_speed_either_side():
    for ratio in (0.97, -0.97, 0.95, -0.95):
        assert alos_heading(0.0, 0.0, 6.0, ratio * 1.5, 1.5) == pytest.approx(-math.copysign(math.asin(0.95), ratio))
    assert alos_heading(0.0, 0.0, 6.0, 0.9 * 1.5, 1.5) == pytest.approx(-math.asin(0.9))


def test_the_drift_estimate_on_an_east_heading_and_at_its_limits():
    c, info = (0.0, 0.0), (2.0, 0.0, 2.0)
    for _ in range(3000):      # heading east: sway to starboard is a drift to the south
        c, info = drift_update(c, info, math.pi / 2, 0.3, 0.02, 0.1)
    assert c == (pytest.approx(-0.3, abs=2e-3), pytest.approx(0.0, abs=1e-9))
    p = GuidanceParams()
    assert drift_across_bow(0.1, -0.2, 0.4, ADAPT_MIN_SPEED_M_S, 0.3, DRIFT_MAX_YAW_RATE_RAD_S, p) == 0.3
    at_limit, _ = drift_update((0.1, -0.2), (10.0, 0.0, 10.0), 0.4, 0.3, 0.5, 0.1)
    nn, ne = -math.sin(0.4), math.cos(0.4)
    k = 0.1 * 0.5 * (0.3 - (0.1 * nn - 0.2 * ne))
    assert at_limit == pytest.approx((0.1 + k * nn, -0.2 + k * ne))      # still learning there


def test_wheel_over_distance_and_its_limits():
    p = GuidanceParams()
    turn = math.radians(60.0)
    t_close = p.turn_lag_s + 0.5 * turn / p.turn_rate_rad_s
    t_turn = p.turn_lag_s + turn / p.turn_rate_rad_s
    expected = (0.6 * t_close * math.sin(turn) + 0.1 * t_turn) / math.sin(turn)
    assert wheel_over_m(turn, 0.6, 0.1, p) == pytest.approx(expected)
    assert wheel_over_m(turn, 0.6, -0.1, p) == pytest.approx(0.6 * t_close)   # drift inward: none
    assert wheel_over_m(REVERSAL_RAD, 0.6, 0.1, p) == 0.0
    assert wheel_over_m(1e-3, 0.6, 0.0, p) == pytest.approx(0.6 * (p.turn_lag_s + 0.5e-3 / p.turn_rate_rad_s))
    assert wheel_over_m(0.9e-3, 0.6, 0.0, p) == 0.0


def test_the_speed_to_brake_from_before_a_turn_and_before_a_stop():
    assert turn_entry_speed(10.0, 0.6) == pytest.approx(math.sqrt(0.36 + 2.0 * TURN_DECEL_M_S2 * 10.0))
    assert turn_entry_speed(-5.0, 0.6) == 0.6 and turn_entry_speed(0.0, 0.6) == 0.6
    assert braking_speed(12.0, 0.5, 10.0) == pytest.approx(1.7)
    assert braking_speed(-3.0, 0.5, 10.0) == 0.5 and braking_speed(0.5, 0.5, 10.0) == pytest.approx(0.55)


def test_a_leg_knows_its_turn_and_the_drift_outward_across_the_next_line():
    p = GuidanceParams()
    bearing = math.radians(30.0)          # east, then on at 30 deg: a 60 deg turn to port
    leg = make_leg((0.0, 0.0), (0.0, 100.0), 1.5, 2.0,
                   (100.0 * math.cos(bearing), 100.0 + 100.0 * math.sin(bearing)), p, (0.1, 0.2))
    assert leg.pi_h == pytest.approx(math.pi / 2) and leg.length_m == pytest.approx(100.0)
    assert leg.turn_rad == pytest.approx(math.radians(60.0))
    outward = (-0.5, math.sqrt(3) / 2)    # this leg's direction less its part along the next line
    assert leg.drift_out_m_s == pytest.approx(0.1 * outward[0] + 0.2 * outward[1])
    assert leg.end_speed_m_s == turn_speed(leg.turn_rad, 1.5, p)
    assert leg.wheel_over_max_m == pytest.approx(0.65 * 100.0)
    assert leg.wheel_over_m == pytest.approx(min(wheel_over_m(leg.turn_rad, leg.end_speed_m_s,
                                                              leg.drift_out_m_s, p), 65.0))
    assert leg.next_dest == (100.0 * math.cos(bearing), 100.0 + 100.0 * math.sin(bearing))
    last = make_leg((0.0, 0.0), (0.0, 100.0), 1.5, 2.0, None, p, (0.1, 0.2))
    assert (last.wheel_over_m, last.end_speed_m_s, last.turn_rad, last.drift_out_m_s,
            last.wheel_over_max_m, last.next_dest) == (0.0, p.arrive_speed_m_s, 0.0, 0.0, 0.0, None)
    point = make_leg((5.0, 5.0), (5.0, 5.0), 1.5, 2.0, (50.0, 5.0), p)
    assert (point.pi_h, point.turn_rad, point.length_m) == (0.0, 0.0, 0.0)
    same = make_leg((0.0, 0.0), (0.0, 100.0), 1.5, 2.0, (0.0, 100.0), p)     # next point repeated
    assert same.turn_rad == 0.0 and same.wheel_over_m == 0.0


def test_ilos_starts_its_integral_at_the_crab_the_drift_predicts():
    p = GuidanceParams(law="ilos")
    f = PathFollower(p)
    f.drift_ne = (0.2, -0.3)
    leg = make_leg((0.0, 0.0), (100.0, 100.0), 1.2, 2.0, None, p)
    f.set_leg(leg)
    across = -0.2 * leg.sin_p - 0.3 * leg.cos_p
    assert f.y_int == pytest.approx(p.lookahead_m * math.tan(math.asin(across / 1.2)) / p.sigma)
    f.drift_ne = (0.0, -5.0)                                   # more than the speed: saturated
    f.set_leg(make_leg((0.0, 0.0), (100.0, 0.0), 1.2, 2.0, None, p))
    assert f.y_int == pytest.approx(p.lookahead_m * math.tan(math.asin(-0.95)) / p.sigma)
    f.drift_ne = (0.0, 5.0)
    f.set_leg(make_leg((0.0, 0.0), (100.0, 0.0), 1.2, 2.0, None, p))
    assert f.y_int == pytest.approx(p.lookahead_m * math.tan(math.asin(0.95)) / p.sigma)
    alos = PathFollower(GuidanceParams(law="alos"))
    alos.drift_ne = (0.2, -0.3)
    alos.set_leg(leg)
    assert alos.y_int == 0.0
