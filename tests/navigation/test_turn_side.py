"""The end of a turn, from its rollout: the side it goes round (rolled out both ways when it
begins, the long way taken where it ends clearly nearer the next line), and its aim at a line
it will end short of."""
import math

import pytest

import vessel
from autopilot.navigation.guidance import (NavParameters, PathFollower, capture_speed, lookahead_at,
                                           make_leg, turn_rollout_ends, turn_side_m)
from autopilot.navigation.hull import hull_turn
from autopilot.navigation.navigator import guidance_params

P = guidance_params(NavParameters(), 4.29, hull_turn(vessel.hydro_for(vessel.load_vehicle(), "lightship")))

# a lawnmower's 18 m crossing leg east, then the second line south; the boat on the crossing
# leg 6.5 m after its corner, still swinging to starboard out of the turn onto it (heading
# 54 deg at 8 deg/s, 1.3 m/s), in 0.56 m/s setting east: across the second line, outward
CORNER, END, NEXT = (206.0, 0.0), (206.0, 18.3), (0.0, 18.3)
STATE = dict(n=204.7, e=6.5, psi=math.radians(54.0), u=1.3, r=math.radians(8.3))
CURRENT = (0.04, 0.55)


def second_turn(drift):
    """The follower at the start of the turn onto the second line; None if the crossing leg
    did not end (wheel over) at STATE."""
    f = PathFollower(P)
    f.set_leg(make_leg(CORNER, END, 1.47, 2.0, NEXT, P, drift))
    f.drift_ne = drift
    s = STATE
    if not f.update(s["n"], s["e"], s["psi"], s["u"], s["r"], 0.02):
        return None
    f.set_leg(make_leg(END, NEXT, 1.47, 2.0, None, P, drift))
    f.update(s["n"], s["e"], s["psi"], s["u"], s["r"], 0.02)
    return f


def test_the_rollout_of_each_side_says_where_the_turn_leaves_the_boat():
    s, pi_next = STATE, math.pi
    y0 = END[1] - s["e"]          # short of the line, to starboard of the leg south
    args = (y0, s["psi"], s["r"], s["u"], pi_next, CURRENT, 1.47, 0.6, P)
    short, long = turn_side_m(*args, +1), turn_side_m(*args, -1)
    # to starboard the bow swings through the current's direction: carried metres beyond the
    # line; to port it is held up into the current, and ends short of the line instead
    assert short > 5.0 and long < short - 2.0
    calm = (y0, s["psi"], s["r"], s["u"], pi_next, (0.0, 0.0), 1.47, 0.6, P)
    assert turn_side_m(*calm, +1) < turn_side_m(*calm, -1)   # in still water the short way is best


def test_a_second_turn_swinging_into_a_current_across_the_next_line_goes_the_long_way():
    f = second_turn(CURRENT)
    assert f is not None and f.turning
    # committed to port, the long way round (the short way, 170 deg to starboard, would be
    # committed to starboard), and fed a heading to port
    assert f.turn.direction == -1
    assert math.remainder(f.psi_d - STATE["psi"], math.tau) < -math.radians(45.0)


def test_in_still_water_the_turn_goes_the_short_way():
    f = second_turn((0.0, 0.0))
    assert f is not None and f.turning and f.turn.direction != -1


# the turn onto a 33 m crossing leg east, late: the boat 3.8 m short of the line, 8.8 m past the
# corner, heading 60 deg and still swinging to starboard at 3.7 deg/s (1.73 m/s), in a current
# setting back across the line that the turn has only begun to learn
LATE = dict(y=3.82, along=8.8, psi=math.radians(60.0), u=1.73, r=math.radians(3.7))
SETBACK = (-0.19, 0.27)


def test_the_rollout_says_how_far_off_the_line_the_turn_hands_over_to_the_los_law():
    s = LATE
    closest, done = turn_rollout_ends(s["y"], s["psi"], s["r"], s["u"], math.pi / 2, SETBACK,
                                      1.76, 0.6, P)
    # swung onto the leg's heading the boat would close the rest only slowly: where the turn
    # ends it is still well short of the line, far more than the least distance long after
    assert closest > 0.0 and done > closest + 1.0 and done < s["y"]


def test_a_turn_ending_short_is_aimed_at_the_intercept_the_los_law_will_ask_for():
    f = PathFollower(P)
    first = make_leg((0.0, 0.0), (180.0, 0.0), 1.76, 2.0, (180.0, 33.0), P, SETBACK)
    f.set_leg(first)
    f.drift_ne = SETBACK
    assert f.update(180.0 - first.wheel_over_m + 0.05, 0.0, 0.0, 1.6, 0.0, 0.02)   # wheel over
    f.set_leg(make_leg((180.0, 0.0), (180.0, 33.0), 1.76, 2.0, (0.0, 33.0), P, SETBACK))
    s = LATE
    f.update(180.0 - s["y"], s["along"], s["psi"], s["u"], s["r"], 0.02)
    _, done = turn_rollout_ends(s["y"], s["psi"], s["r"], s["u"], math.pi / 2, SETBACK,
                                capture_speed(1.76), 0.6, P)   # (the turn flown at the capture's speed)
    assert f._aim_rad == pytest.approx(math.atan(done / lookahead_at(1.76, P)))
    # the boat is held on its intercept (its heading), not swung on toward the leg's heading
    # (away from the line: the turn aimed at the least distance asked for 16 deg more)
    assert abs(math.remainder(f.psi_d - s["psi"], math.tau)) < math.radians(5.0)
