"""The surge of a one-jet turn from the vessel model, and the turn rollout that flies it."""
import math

import pytest

import vessel
from autopilot.navigation.guidance import (TURN_AIM_MAX_RAD, GuidanceParams, PathFollower, alos_heading,
                                           make_leg, turn_rollout_m, turn_surge_accel)
from autopilot.navigation.hull import turn_surge_coefficients
from hal.geodesy import wrap_pi
from sim.vessel import VesselDynamics

HYDRO = vessel.hydro_for(vessel.load_vehicle(), "lightship")
SURGE = turn_surge_coefficients(HYDRO)


@pytest.mark.parametrize("u, r_deg", [(0.5, 8.0), (0.8, 8.0), (1.5, 4.0), (2.0, 2.0), (1.0, -6.0)])
def test_the_one_jet_turns_surge_is_the_vessel_models(u, r_deg):
    # the jets supply the yaw moment the manoeuvring model's yaw row (no sway) asks for in a
    # steady turn, on one jet at half the hull separation; that thrust less the pontoons' drag
    # is the surge acceleration (the sway's Coriolis part is left out: a few hundredths)
    dyn = VesselDynamics(HYDRO)
    r = math.radians(r_deg)
    moment = dyn.coriolis(u, 0.0, r)[2] + dyn.damping(u, 0.0, r)[1] + dyn.hull_drag(u, r)[1]
    thrust = abs(moment) / dyn.half_B
    expected = (thrust + dyn.hull_drag(u, r)[0]) / dyn.m11
    assert turn_surge_accel(u, r, SURGE) == pytest.approx(expected, abs=2e-3)


def steady_turn_speed(r):
    lo, hi = 0.0, 3.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if turn_surge_accel(mid, r, SURGE) > 0.0 else (lo, mid)
    return lo


def test_a_steady_turn_runs_where_the_turning_thrust_meets_the_drag():
    u8 = steady_turn_speed(math.radians(8.0))
    # faster than the commanded turn speed (NAV_TURN_SPEED's default): turning takes thrust
    assert u8 > GuidanceParams().turn_speed_m_s
    assert steady_turn_speed(math.radians(4.0)) < u8       # a gentler turn needs less thrust
    assert turn_surge_accel(u8 + 0.3, math.radians(8.0), SURGE) < 0.0 < turn_surge_accel(u8 - 0.3, math.radians(8.0), SURGE)


def test_the_rollout_flies_the_turn_on_the_thrust_that_turns_it():
    # a boat on the line, 20 m before the next line at 90 deg, heading stepped now.  From cruise
    # speed the modelled turn slows on the hull's drag less the turning thrust, faster than the
    # coasting law of NAV_BRAKE_TC (the unmodelled rollout), so it advances less toward the
    # next line; from below the speed its thrust holds it speeds up to it, and advances more
    # than the unmodelled turn held at NAV_TURN_SPEED
    plain = GuidanceParams()
    modelled = GuidanceParams(turn_surge=SURGE)
    for u0 in (1.5, 2.0):
        args = (20.0, 0.0, 0.0, u0, math.pi / 2, (0.0, 0.0), 1.5, 0.6)
        assert turn_rollout_m(*args, modelled) > turn_rollout_m(*args, plain) + 0.5
    args = (20.0, 0.0, 0.0, 0.6, math.pi / 2, (0.0, 0.0), 1.5, 0.6)
    assert turn_rollout_m(*args, modelled) < turn_rollout_m(*args, plain) - 0.1


def turning_follower(drift_ne):
    """Just wheeled over onto a leg east from (0, 0), the drift estimate ``drift_ne``."""
    f = PathFollower(GuidanceParams(turn_surge=SURGE))
    f._wheeled_over = True                  # (the previous leg ended at its wheel-over point)
    f.set_leg(make_leg((0.0, 0.0), (0.0, 100.0), 1.0, 2.0, None, f.p))
    f.drift_ne = drift_ne
    return f


@pytest.mark.parametrize("south_m, drift_north", [(8.0, -0.4), (2.0, 0.3)])
def test_a_turn_is_aimed_where_the_rollout_says_it_ends(south_m, drift_north):
    # a fifth of the way round (heading 020, turning at 8 deg/s, 1 m/s) onto a leg east, south of its
    # line: a drift away from the line (south) leaves the turn short of it, and the heading the
    # turn is flown to is eased toward the line (north of the leg's heading less its crab); a
    # drift toward it carries the boat across, and the turn is tightened (south of it)
    f = turning_follower((drift_north, 0.0))
    psi, r, u = math.radians(20.0), math.radians(8.0), 1.0
    d = turn_rollout_m(south_m, psi, r, u, math.pi / 2, f.drift_ne, 1.0, 0.6, f.p)
    assert (d > 1.0) if drift_north < 0.0 else (d < -1.0)
    f.update(-south_m, 0.0, psi, u, r, 0.02)
    assert f.turning
    leg = f.leg
    through_water = u - drift_north * math.cos(psi)
    plain = alos_heading(leg.pi_h, 0.0, math.inf, -drift_north, through_water)   # no aim
    aim = wrap_pi(plain - f.psi_d)                                  # + : eased toward the line
    delta = f.p.lookahead_min_m
    assert aim == pytest.approx(max(-TURN_AIM_MAX_RAD, min(TURN_AIM_MAX_RAD, math.atan(d / delta))))
    assert abs(aim) > math.radians(10.0)
