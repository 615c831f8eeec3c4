"""Station keeping after arriving bow into a current: the boat stops, then the current takes it
back; the drift it senses must be the current, not the calm the two average to."""
import math

import pytest

from autopilot.navigation.loiter import CALM, KEEP, SENSE, LoiterParams, StationKeeper

DT = 0.02


def test_arriving_bow_into_the_current_the_current_is_sensed_not_calm():
    k = StationKeeper(LoiterParams())
    psi = math.pi                                   # heading south, into a current setting north
    k.start((0.0, 0.0), 0.0, 0.0, psi, 0.1, (0.0, 0.0))
    t, n, phases = 0.0, 0.0, set()
    while k.phase == SENSE and t < 30.0:
        vn = min(0.2, -0.1 + 0.05 * t)              # its own way dies out, the current takes over
        n += vn * DT
        k.update(t, n, 0.0, psi, -vn, 0.0, 0.0, DT)   # u = -vn: the bow points south
        phases.add(k.phase)
        t += DT
    assert CALM not in phases and k.phase == KEEP
    assert math.degrees(k.psi_up) % 360.0 == pytest.approx(180.0, abs=5.0)   # bow into it


def test_a_boat_still_gliding_on_its_own_way_in_calm_water_is_not_taken_for_a_drift():
    # arrived at 0.25 m/s, jets idle, no current: its way dies out as u' = -u / NAV_BRAKE_TC.
    # Taken for a drift, the keeper would turn the bow round "into" it (astern of the boat)
    # and run a loop a turning circle wide about the point it has reached
    p = LoiterParams()
    k = StationKeeper(p)
    k.start((0.0, 0.0), 0.0, 0.0, 0.0, 0.25, (0.0, 0.0))
    t, n, u = 0.0, 0.0, 0.24
    while k.phase == SENSE and t < 60.0:
        k.update(t, n, 0.0, 0.0, u, 0.0, 0.0, DT)
        n += u * DT
        u -= DT * u / p.brake_tc_s
        t += DT
    assert k.phase == CALM
    assert u < 0.1                                  # (sensed once its own way had died out)
