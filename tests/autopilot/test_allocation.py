"""Thrust allocation, eq. (16), and thrust -> command, eq. (1)."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from autopilot.control.allocation import allocate_clip, allocate_yaw_priority, battery_voltage_gain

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
