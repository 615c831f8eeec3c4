"""Station keeping on paper-made cases: the drift sensed, calm water, points needing a loop."""
import math

import pytest

from autopilot.navigation.loiter import CALM, DRIFT, DRIFT_PATIENCE_S, KEEP, SENSE, LoiterParams, StationKeeper

P = LoiterParams()
DT = 0.02


def sensed(drift_ne=(0.0, 0.0), psi=0.0, point=(0.0, 0.0), at=(0.0, 0.0)):
    """A keeper that has watched the idle boat drift at drift_ne (m/s, north/east) for the sense time."""
    k = StationKeeper(P)
    k.start(point, *at, psi, 0.0, (0.0, 0.0))
    c, s = math.cos(psi), math.sin(psi)
    u, v = drift_ne[0] * c + drift_ne[1] * s, -drift_ne[0] * s + drift_ne[1] * c   # body axes
    t = 0.0
    while k.phase == SENSE and t < 3.0 * P.sense_time_s:
        k.update(t, *at, psi, u, v, 0.0, DT)
        assert k.idle or k.phase != SENSE                 # jets idle while it measures
        t += DT
    return k, t


def test_the_bow_is_put_into_the_sensed_drift():
    k, _ = sensed(drift_ne=(0.0, 0.2), psi=math.radians(100.0))    # drifting east
    assert k.phase in (KEEP, DRIFT)
    assert math.degrees(k.psi_up) % 360.0 == pytest.approx(270.0, abs=1.0)   # bow west, into it


def test_calm_water_idles_within_the_radius():
    k, t = sensed(point=(1.5, 0.0))
    assert k.phase == CALM
    k.update(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, DT)
    assert k.idle and k.u_d == 0.0


def test_calm_water_creeps_to_a_point_ahead_slowly_enough_to_stop_there():
    k, t = sensed(point=(8.0, 1.0))
    k.update(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, DT)
    d = math.hypot(8.0, 1.0)
    assert not k.idle and 0.0 < k.u_d <= d / P.brake_tc_s + 1e-9   # the coasting law stops it at P
    assert abs(math.degrees(k.psi_d + math.pi) % 360.0 - 180.0) < 10.0   # pointed at it


def test_calm_water_runs_out_before_turning_to_a_point_inside_its_turning_circle():
    # P 6 m abeam to starboard: turning at once would circle it (6 < 2 R)
    k, t = sensed(point=(0.0, 6.0))
    k.update(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, DT)
    assert not k.idle and k.u_d > 0.0 and k.psi_d == pytest.approx(0.0)   # straight on, no turn
    # further on, P is reachable: the boat turns toward it
    k.update(t + 10.0, 8.0, 0.0, 0.0, 0.4, 0.0, 0.0, DT)
    assert not k.idle and k.psi_d > math.radians(40.0)


def test_calm_water_leaves_a_point_behind_nearer_than_the_turning_radius_alone():
    k, t = sensed(point=(-3.0, 0.0))
    assert P.radius_m < 3.0 < P.turn_radius_m
    k.update(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, DT)
    assert k.idle                                          # not worth a loop


def test_drifting_back_that_gets_no_nearer_senses_again():
    k, t = sensed(drift_ne=(-0.2, 0.0), point=(0.0, 0.0))          # drifting south: bow north
    assert k.phase == KEEP and math.degrees(k.psi_up) % 360.0 == pytest.approx(0.0, abs=1.0)
    # the boat lies 3 m north of P (P behind) and the drift has stopped bringing it back
    for i in range(int((DRIFT_PATIENCE_S + 2.0) / DT)):
        k.update(t + i * DT, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, DT)
        if i == 0:
            assert k.phase == DRIFT and k.idle
    assert k.phase == SENSE and k.idle


def test_drifting_back_after_being_carried_further_off_is_progress_not_a_reason_to_sense_again():
    k, t = sensed(drift_ne=(-0.2, 0.0), point=(0.0, 0.0))          # bow north, P behind below
    # entering DRIFT 2 m north of P, the boat first runs on to 4 m (its own way), then the drift
    # brings it back at 0.1 m/s: that is progress from the farthest point, not a stall
    n, steps = 2.0, int((DRIFT_PATIENCE_S + 10.0) / DT)
    for i in range(steps):
        n += DT * (0.2 if i * DT < 10.0 else -0.1)
        k.update(t + i * DT, n, 0.0, 0.0, 0.0, 0.0, 0.0, DT)
        assert k.phase == DRIFT, f"{k.phase} at {i * DT:.1f} s, {n:.2f} m north of P"
    assert n < 3.0
