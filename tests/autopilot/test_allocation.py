"""Thrust allocation, eq. (16), and thrust -> command, eq. (1)."""
import math
import random
import statistics

import pytest
from hypothesis import given, settings, strategies as st

from autopilot.control.allocation import (allocate_band_priority, allocate_clip, allocate_yaw_priority,
                                         battery_voltage_gain)

B_M = 1.83
T_JET_N = 102.0
MAX_MOMENT_NM = T_JET_N * B_M / 2.0          # one jet full, the other off: 93.33 N*m

forces = st.floats(-1e6, 1e6, allow_nan=False)


def realised(port, stbd):
    """Eq. (15) with eq. (1): tau_x, tau_z from the two commands."""
    return (port + stbd) * T_JET_N, (port - stbd) * T_JET_N * B_M / 2.0


def test_eq16_unsaturated_hand_computed():
    # T_port = 100/2 + 20/1.83 = 60.9290 N -> 0.597343 ; T_stbd = 50 - 10.9290 = 39.0710 N -> 0.383049
    for allocate in (allocate_clip, allocate_yaw_priority):
        port, stbd, saturated = allocate(100.0, 20.0, B_M, T_JET_N)
        assert port == pytest.approx(0.597343, abs=1e-6)
        assert stbd == pytest.approx(0.383049, abs=1e-6)
        assert not saturated


def test_forward_only_never_negative():
    port, stbd, saturated = allocate_clip(-50.0, 0.0, B_M, T_JET_N)
    assert (port, stbd, saturated) == (0.0, 0.0, True)
    port, stbd, saturated = allocate_yaw_priority(-50.0, 0.0, B_M, T_JET_N)
    assert (port, stbd, saturated) == (0.0, 0.0, True)


def test_clip_loses_yaw_moment_where_yaw_priority_keeps_it():
    # full surge (300 N) plus a 30 N*m turn: clipping the port jet at 1 loses moment
    tau_x, tau_z = 300.0, 30.0
    p, s, sat = allocate_clip(tau_x, tau_z, B_M, T_JET_N)
    assert sat and realised(p, s)[1] < 0.1   # both jets at 1: no moment left
    p, s, sat = allocate_yaw_priority(tau_x, tau_z, B_M, T_JET_N)
    assert sat
    assert realised(p, s)[1] == pytest.approx(30.0, abs=1e-9)
    assert p == pytest.approx(1.0) and s < 1.0


def test_yaw_priority_out_of_reach_gives_largest_moment_of_right_sign():
    p, s, sat = allocate_yaw_priority(50.0, -500.0, B_M, T_JET_N)
    assert sat and (p, s) == (0.0, 1.0)
    assert realised(p, s)[1] == pytest.approx(-MAX_MOMENT_NM)


@settings(max_examples=300, deadline=None)
@given(forces, forces)
def test_commands_always_in_unit_interval(tau_x, tau_z):
    for allocate in (allocate_clip, allocate_yaw_priority):
        port, stbd, _ = allocate(tau_x, tau_z, B_M, T_JET_N)
        assert 0.0 <= port <= 1.0 and 0.0 <= stbd <= 1.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e4, 1e4), st.floats(-MAX_MOMENT_NM, MAX_MOMENT_NM))
def test_yaw_priority_keeps_any_reachable_moment(tau_x, tau_z):
    port, stbd, saturated = allocate_yaw_priority(tau_x, tau_z, B_M, T_JET_N)
    tau_x_real, tau_z_real = realised(port, stbd)
    assert tau_z_real == pytest.approx(tau_z, abs=1e-6)
    if not saturated:
        assert tau_x_real == pytest.approx(tau_x, abs=1e-6)
    else:   # surge was given up, towards the feasible band only
        assert math.isfinite(tau_x_real)


def test_clipping_one_jet_is_saturation():
    # T_port = 100 + 10.93 N > T_jet_max: the port jet alone is clipped
    port, stbd, saturated = allocate_clip(200.0, 20.0, B_M, T_JET_N)
    assert port == 1.0 and stbd == pytest.approx((100.0 - 20.0 / B_M) / T_JET_N) and saturated
    port, stbd, saturated = allocate_clip(200.0, -20.0, B_M, T_JET_N)
    assert stbd == 1.0 and port < 1.0 and saturated


def test_the_voltage_gain_holds_in_any_unit_and_is_off_for_a_zero_maximum_or_reference():
    """The law (V_ref / V)^2 with V clamped to [max(min, 0.6 max), max] has no scale of its own:
    a pack measured in tens of volts and one in fractions of a volt (a divider's output) get the
    same gains.  A maximum or a reference of 0 turns it off (1.0): a zero reference must never
    scale the jets to nothing, nor a zero maximum divide by zero."""
    for scale in (1.0, 1.0 / 30.0):
        ref, lo, hi = 23.04 * scale, 19.8 * scale, 25.2 * scale
        assert battery_voltage_gain(22.0 * scale, ref, lo, hi) == pytest.approx((23.04 / 22.0) ** 2)
        assert battery_voltage_gain(10.0 * scale, ref, lo, hi) == pytest.approx((23.04 / 19.8) ** 2)
    assert battery_voltage_gain(0.5, 0.8, 0.6, 1.0) == pytest.approx((0.8 / 0.6) ** 2)   # below min
    assert battery_voltage_gain(22.0, 0.0, 19.8, 25.2) == 1.0
    assert battery_voltage_gain(22.0, 23.04, -1.0, 0.0) == 1.0


# ---------------------------------------------------------------- band priority (dobs docstring 4)
def noisy_demand_at_full_thrust(seed=1, ticks=4000):
    """The tow's demand: a steady moment that needs 0.05 of a jet's differential, a surge
    request at the top that moment leaves (0.95 per jet), and zero-mean moment noise of
    0.07 per jet (std) -- the gyro noise through the rate gain and the lead."""
    rng = random.Random(seed)
    low_Nm = 0.05 * T_JET_N * B_M
    tau_x = 2.0 * 0.95 * T_JET_N
    return low_Nm, tau_x, [low_Nm + rng.gauss(0.0, 0.07 * T_JET_N * B_M) for _ in range(ticks)]


def test_band_priority_keeps_the_mean_moment_and_the_surge_under_moment_noise_at_full_thrust():
    low_Nm, tau_x, demands = noisy_demand_at_full_thrust()
    band = [realised(*allocate_band_priority(tau_x, low_Nm, tau_z, B_M, T_JET_N)[:2]) for tau_z in demands]
    assert statistics.fmean(f for f, _ in band) == pytest.approx(tau_x, rel=1e-9)    # surge kept
    assert statistics.fmean(m for _, m in band) == pytest.approx(low_Nm, rel=1e-9)   # mean moment kept
    # the per-tick yaw priority keeps every tick's moment and pays for the noise with mean surge
    yaw = [realised(*allocate_yaw_priority(tau_x, tau_z, B_M, T_JET_N)[:2]) for tau_z in demands]
    assert statistics.fmean(f for f, _ in yaw) < tau_x - 0.03 * T_JET_N


def test_band_priority_serves_the_noise_where_the_jets_have_room_on_both_sides():
    low_Nm, _, demands = noisy_demand_at_full_thrust()
    tau_x = 2.0 * 0.70 * T_JET_N                       # 0.25 per jet of room above the steady level
    swing = [realised(*allocate_band_priority(tau_x, low_Nm, tau_z, B_M, T_JET_N)[:2])[1] - low_Nm
             for tau_z in demands]
    asked = [tau_z - low_Nm for tau_z in demands]
    assert statistics.pstdev(swing) > 0.99 * statistics.pstdev(asked)
    assert max(map(abs, swing)) <= 0.25 * T_JET_N * B_M + 1e-9     # within the room per jet


def test_band_priority_gives_the_low_frequency_moment_before_surge():
    port, stbd, saturated = allocate_band_priority(2.0 * T_JET_N, 30.0, 30.0, B_M, T_JET_N)
    f, m = realised(port, stbd)
    assert m == pytest.approx(30.0) and port == pytest.approx(1.0) and saturated
    assert f == pytest.approx(2.0 * (T_JET_N - 30.0 / B_M))


@settings(max_examples=400, deadline=None)
@given(forces, forces, forces)
def test_band_priority_is_yaw_priority_away_from_the_top(tau_x, tau_low, tau_z):
    common, low, diff = 0.5 * tau_x, tau_low / B_M, tau_z / B_M
    band = allocate_band_priority(tau_x, tau_low, tau_z, B_M, T_JET_N)
    assert all(0.0 <= c <= 1.0 for c in band[:2])
    if abs(low) <= 0.5 * T_JET_N and common + abs(low) + abs(diff - low) <= T_JET_N:
        assert band == allocate_yaw_priority(tau_x, tau_z, B_M, T_JET_N)
