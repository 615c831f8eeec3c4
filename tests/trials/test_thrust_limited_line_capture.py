"""Survey lines commanded faster than the jets can make them: the boat runs at full thrust,
short of the speed, and still joins each line after a turn within the turn region -- it gives up
speed (the line capture's, ``guidance.capture_speed``), never the line."""
import pytest

from trials.cli import parse_run
from trials.navigation import run

# two draws of the navigation envelope (ideal GPS, on the estimate) whose legs the jets cannot
# make: a 2.3 m/s line with a 0.16 m/s current and a 4.7 m/s wind, and a 2.45 m/s line into a
# 0.36 m/s current (2.8 m/s through the water); the turns were flown at the legs' speed, and the
# boat still closed the next line 2-3 m off it where the turn region ends
DRAWS = {
    74: ("survey --controller dobs --seed 74 --current 0.155133@253.368 --wind 4.70851@15.1036 "
         "--speed 2.33416 --leg-length 144.554 --spacing 25.1859 --plant gps-error-scale=0 --legs 2 "
         "--feedback estimate", 1.0),
    90: ("survey --controller dobs --seed 90 --current 0.357538@172.408 --wind 4.20971@159.839 "
         "--speed 2.44921 --leg-length 255.047 --spacing 39.6013 --plant gps-error-scale=0 --legs 2 "
         "--feedback estimate", 2.0),
}


@pytest.mark.parametrize("seed", sorted(DRAWS))
def test_a_line_the_jets_cannot_make_is_still_joined_after_the_turn(seed):
    draw, bound_m = DRAWS[seed]
    name, opt = parse_run(draw.split())
    doc, _, _ = run(name, opt)
    m = doc["metrics"]
    assert m["mission_complete"]
    assert m["leg_speed_error_mps"] > 0.1            # thrust-limited: the lines' speed is out of reach
    assert m["xtrack_max_m"] < bound_m               # joined near the turn region's end (2.1, 3.2 m before)
    assert m["xtrack_rms_m"] < 0.25
    assert m["turn_xtrack_max_m"] < 1.0              # without overshooting the line instead
