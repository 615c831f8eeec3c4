"""Thrust allocation, eq. (16), and thrust -> motor command, eq. (1).

    T_port = tau_x/2 + tau_z/B,   T_stbd = tau_x/2 - tau_z/B          (eq. 16)
    n/n_max = T_jet / T_jet_max                                      (eq. 1, per jet)

The jets are forward-only (no reversing buckets): a command is always in [0, 1].  Two
ways to meet that limit:

* ``allocate_clip`` -- the paper's: each jet command is clipped to [0, 1] on its own
  (BS and ABS, together with their 0.5 / 0.05 scale factors).  Clipping one jet changes
  the yaw moment as well as the surge force.
* ``allocate_yaw_priority`` -- saturation-aware: the differential thrust (yaw moment) is
  kept whenever the jets can produce it at all, and the common-mode thrust (surge force)
  is moved into the feasible band instead.  If even the moment is out of reach, the
  largest moment of the right sign is produced (one jet full, the other off).

Both return ``(port, stbd, saturated)``; ``saturated`` is True when the request was
changed to fit the limits.
"""
from __future__ import annotations

from autopilot.control.signals import clamp   # min(max()) gives the same floats, 4x slower (3.11)


def _split(tau_x_N: float, tau_z_Nm: float, B_m: float) -> tuple[float, float]:
    """Eq. (16) written as common-mode and differential thrust per jet [N]."""
    return 0.5 * tau_x_N, tau_z_Nm / B_m


def allocate_clip(tau_x_N: float, tau_z_Nm: float, B_m: float,
                  T_jet_max_N: float) -> tuple[float, float, bool]:
    """Eq. (16) + eq. (1), each jet command clipped to [0, 1] (the paper's saturation)."""
    common_N, diff_N = _split(tau_x_N, tau_z_Nm, B_m)
    port = (common_N + diff_N) / T_jet_max_N
    stbd = (common_N - diff_N) / T_jet_max_N
    port_c = clamp(port, 0.0, 1.0)
    stbd_c = clamp(stbd, 0.0, 1.0)
    return port_c, stbd_c, (port_c != port or stbd_c != stbd)


def allocate_yaw_priority(tau_x_N: float, tau_z_Nm: float, B_m: float,
                          T_jet_max_N: float) -> tuple[float, float, bool]:
    """Eq. (16) + eq. (1), keeping the yaw moment first and giving up surge force.

    With common-mode thrust s = tau_x/2 and differential d = tau_z/B per jet, the jets
    need 0 <= s - |d| and s + |d| <= T_jet_max.  |d| is limited to T_jet_max/2 (the largest
    moment the pair can make, one jet full and one off); then s is moved into
    [|d|, T_jet_max - |d|].
    """
    common_N, diff_N = _split(tau_x_N, tau_z_Nm, B_m)
    half_N = 0.5 * T_jet_max_N
    diff_c = clamp(diff_N, -half_N, half_N)
    reach = abs(diff_c)
    common_c = clamp(common_N, reach, T_jet_max_N - reach)
    port = clamp((common_c + diff_c) / T_jet_max_N, 0.0, 1.0)   # guards rounding only
    stbd = clamp((common_c - diff_c) / T_jet_max_N, 0.0, 1.0)
    return port, stbd, (diff_c != diff_N or common_c != common_N)



def battery_voltage_gain(voltage_v: float, reference_v: float, min_v: float, max_v: float) -> float:
    """The factor on a jet command that keeps its thrust as the pack voltage changes:
    ArduPilot's motor battery voltage compensation (MOT_BAT_VOLT_MAX / MOT_BAT_VOLT_MIN: the
    motor library's lift_max, from the filtered resting voltage, and the command divided by it).

    A jet's thrust at command c on a pack at V is T_max c (V / V_ref)^2 (the ESC's duty cycle
    sets the motor speed as a share of the pack voltage, and the jet's thrust goes with its
    speed squared; V_ref is the voltage at which T_max holds: eq. (1) of the allocation).  So
    the command that gives the thrust the allocation asked for is c (V_ref / V)^2: ArduPilot's
    law with its thrust curve exponent at 1 (lift_max = (V / V_max)^2), referred to V_ref
    instead of V_max.  V is clamped to [min_v, max_v] (no further scaling outside); the law is
    off (1.0) when max_v <= 0, min_v >= max_v or the voltage is not finite and positive, and
    min_v is raised to 0.6 max_v as ArduPilot does (a too low minimum cannot make the gain
    unbounded).
    """
    if not (max_v > 0.0 and min_v < max_v and reference_v > 0.0 and voltage_v > 0.0):
        return 1.0                                  # also False for NaN
    low = min_v if min_v > 0.6 * max_v else 0.6 * max_v
    v = clamp(voltage_v, low, max_v)
    ratio = reference_v / v
    return ratio * ratio


def compensated(command: float, gain: float) -> tuple[float, bool]:
    """A jet command times its battery voltage gain, within [0, 1]; True if it was clipped."""
    scaled = command * gain
    out = clamp(scaled, 0.0, 1.0)
    return out, out != scaled
