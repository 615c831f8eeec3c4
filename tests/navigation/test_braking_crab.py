"""Braking to a stop in a current across the line: the crab the drift needs grows as the boat
slows, and the heading loop follows a ramp late, so the ALOS crab is the one of the speed the
braking plan has BRAKE_CRAB_AHEAD_S ahead, not of the speed the boat has."""
import math

import pytest

from autopilot.navigation.guidance import (BRAKE_CRAB_AHEAD_S, SPEED_LOOP_LAG_S, GuidanceParams,
                                           PathFollower, alos_heading, braking_speed, make_leg,
                                           path_errors)
from trials.cli import parse_run
from trials.navigation import TURN_REGION_M, run

PI_H = 0.6                                   # the leg's course, rad
LENGTH_M = 60.0


def at(along_m):
    p = GuidanceParams(law="alos")
    f = PathFollower(p)
    f.set_leg(make_leg((0.0, 0.0), (LENGTH_M * math.cos(PI_H), LENGTH_M * math.sin(PI_H)),
                       1.5, 2.0, None, p))                       # the last leg: a stop
    f.drift_ne = (-0.3 * math.sin(PI_H), 0.3 * math.cos(PI_H))   # 0.3 m/s across, to starboard
    return f, p, along_m * math.cos(PI_H), along_m * math.sin(PI_H)


@pytest.mark.parametrize("along_m, braking", [(10.0, False), (52.0, True)])
def test_the_crab_is_that_of_the_speed_the_braking_will_have_come_down_to(along_m, braking):
    f, p, n, e = at(along_m)
    u = 1.4
    f.update(n, e, PI_H, u, 0.0, 0.1, 0.0)
    to_go = LENGTH_M - (along_m + u * BRAKE_CRAB_AHEAD_S) - 2.0 - u * SPEED_LOOP_LAG_S
    u_ahead = min(1.5, braking_speed(to_go, p.arrive_speed_m_s, p.brake_tc_s))
    assert (u_ahead < u) == braking
    through = u - max(0.0, u - u_ahead)         # on the line's heading the drift is all across
    assert f.psi_d == pytest.approx(alos_heading(PI_H, 0.0, math.inf, 0.3, through) % (2 * math.pi),
                                    abs=1e-9)
    if braking:                                 # more crab than the present speed needs
        assert PI_H - f.psi_d > math.asin(0.3 / u) + math.radians(5.0)


# the envelope's draw whose last line (33 m, flown south at 2.2 m/s) ends in 0.35 m/s across it:
# braked to its stop the crab it needs grows from 10 to over 40 deg; ideal GPS, on the estimate
DRAW = ("survey --controller dobs --seed 31 --current 0.400157@117.709 --wind 4.51403@288.603 "
        "--speed 2.19852 --leg-length 32.7762 --spacing 35.5257 --plant gps-error-scale=0 --legs 2 "
        "--feedback estimate")


def test_the_last_line_is_held_to_its_end_while_the_boat_brakes_across_a_current():
    name, opt = parse_run(DRAW.split())
    doc, tr, _ = run(name, opt)
    assert doc["metrics"]["mission_complete"]
    last = len(tr.legs) - 1
    an, ae, bn, be, _ = tr.legs[last]
    length = math.hypot(bn - an, be - ae)
    cos_p, sin_p = (bn - an) / length, (be - ae) / length
    errors = [path_errors(n, e, an, ae, cos_p, sin_p) for n, e, k in zip(tr.north, tr.east, tr.leg)
              if k == last]
    off = [abs(y_e) for x_e, y_e in errors if x_e >= TURN_REGION_M]
    # (with the crab of the present speed, the heading fell behind the growing crab and the
    # boat was set off the line steadily to its end, beyond 1 m)
    assert off and max(off) < 0.6
