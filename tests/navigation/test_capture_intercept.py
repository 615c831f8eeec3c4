"""The line capture after a turn: the LOS intercept is no steeper than the heading loop's turn
rate can take out within the lookahead (``capture_intercept_rad``)."""
import math

from autopilot.navigation.guidance import GuidanceParams, capture_intercept_rad, lookahead_at
from trials.cli import parse_run
from trials.navigation import run

# the current envelope's draw whose second turn, stepped while the first still swung, ended far
# short of the second line in a 0.49 m/s current setting the boat onto it; ideal GPS, estimate
DRAW = ("survey --controller dobs --seed 62 --current 0.494211@67.8293 --wind 7.06292@73.3669 "
        "--speed 1.6421 --leg-length 257.051 --spacing 32.0499 --plant gps-error-scale=0 --legs 2 "
        "--feedback estimate")


def test_the_intercept_closes_the_line_no_faster_than_the_turn_rate_takes_out():
    p = GuidanceParams()
    for u in (0.6, 1.0, 1.5, 2.5):
        delta = lookahead_at(u, p)
        theta = capture_intercept_rad(u, delta, p)
        assert u * math.sin(theta) <= p.turn_rate_rad_s * delta + 1e-9
        assert 0.0 < theta < 0.5 * math.pi
    # at the design speed about 29 deg; slower, the lookahead's floor allows a steeper one
    assert math.degrees(capture_intercept_rad(1.5, lookahead_at(1.5, p), p)) < 30.0
    assert capture_intercept_rad(0.8, lookahead_at(0.8, p), p) > capture_intercept_rad(
        1.5, lookahead_at(1.5, p), p)
    assert capture_intercept_rad(0.1, lookahead_at(0.1, p), p) == 0.5 * math.pi


def test_a_turn_that_ends_far_short_of_a_line_captures_it_without_running_across():
    name, opt = parse_run(DRAW.split())
    doc, _, _ = run(name, opt)
    m = doc["metrics"]
    assert m["mission_complete"]
    # handed to the LOS law 8 m short of the line at 1.5 m/s, the boat intercepted it at 50 deg
    # and its rate-limited heading came round late: 1.57 m beyond the line past the turn region
    assert m["xtrack_max_m"] < 1.35
    assert m["turn_xtrack_max_m"] < 1.2
