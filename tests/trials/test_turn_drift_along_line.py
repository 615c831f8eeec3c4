"""A survey whose first line runs against a current that no sway on that line shows: the turn
at its end learns the drift along it and is flown to where it will end, not where it was planned."""
from trials.cli import parse_run
from trials.navigation import run

# the navigation envelope's hardest draw of its kind: 0.56 m/s setting nearly straight down the
# first line (the plan knows only its small part across it), a 6.6 m/s wind from ahead, a 36 m
# crossing leg; ideal GPS, on the estimate
DRAW = ("survey --controller dobs --seed 4 --current 0.562001@192.265 --wind 6.58853@7.40747 "
        "--speed 1.54976 --leg-length 79.468 --spacing 36.3184 --plant gps-error-scale=0 --legs 2 "
        "--feedback estimate")


def test_turns_planned_without_the_drift_along_the_line_still_end_on_the_next_line():
    name, opt = parse_run(DRAW.split())
    doc, tr, _ = run(name, opt)
    m = doc["metrics"]
    assert m["mission_complete"]
    # the crossing leg (and the second line) are joined within 1.3 m by the end of the turn
    # region, and the lines flown within 0.25 m RMS (planned on the drift it knew, the first
    # turn ended well short of the crossing leg, and the lines were flown beyond 2.5 m and
    # 0.6 m; aimed at the least distance the boat would come to long after the turn, instead of
    # where the turn hands the leg to the LOS law, the crossing leg was still being closed at
    # its end, 2 m off)
    assert m["xtrack_max_m"] < 1.3 and m["xtrack_rms_m"] < 0.25
    assert m["turn_xtrack_max_m"] < 1.0                 # and no overshoot for it
