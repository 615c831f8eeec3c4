"""Helpers shared by every controller: heading-error wrapping and the input envelope.

A controller must return finite commands in [0, 1] for any finite input (base.py).  The
input envelope clamps each measured quantity to a generous physical range of the
WAM-V USV14 (top speed 2.8 m/s, peak yaw rate 13 deg/s) before any law sees it, so
absurd but finite values cannot overflow the arithmetic; a non-finite input gives the
idle output (both jets off) instead of a number.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.base import ControlInput, ControlOutput
from hal.geodesy import wrap_pi

SPEED_LIMIT_M_S = 10.0        # |u|, |v| envelope
YAW_RATE_LIMIT_RAD_S = 3.0    # |r| envelope (~170 deg/s)
SPEED_SETPOINT_MAX_M_S = 4.0  # u_d is clamped to [0, this]: the jets cannot reverse
DT_MAX_S = 0.5                # a longer gap is integrated as this (a stalled loop)


def heading_error_rad(psi_rad: float, psi_d_rad: float) -> float:
    """e_psi = psi - psi_d wrapped to [-pi, pi] (the paper's sign, eqs. 22 and 25)."""
    return wrap_pi(psi_rad - psi_d_rad)


def clamp(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


@dataclass(slots=True)
class State:
    """A ControlInput inside the envelope (angles wrapped, dt limited).  Not frozen: a
    frozen dataclass's __init__ costs a setattr call per field, in every control tick."""

    dt_s: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float
    psi_rad: float
    u_d_m_s: float
    psi_d_rad: float
    e_psi_rad: float


def checked_state(x: ControlInput) -> State | None:
    """The input clamped to the envelope, or None if any field is not finite."""
    if not all(map(math.isfinite, x[1:8])):        # dt_s .. psi_d_rad (u_dot_m_s2 may be NaN)
        return None
    psi = wrap_pi(x.psi_rad)
    psi_d = wrap_pi(x.psi_d_rad)
    return State(                                  # positional: keywords cost 0.4 us a tick
        clamp(x.dt_s, 0.0, DT_MAX_S),                                  # dt_s
        clamp(x.u_m_s, -SPEED_LIMIT_M_S, SPEED_LIMIT_M_S),             # u_m_s
        clamp(x.v_m_s, -SPEED_LIMIT_M_S, SPEED_LIMIT_M_S),             # v_m_s
        clamp(x.r_rad_s, -YAW_RATE_LIMIT_RAD_S, YAW_RATE_LIMIT_RAD_S),  # r_rad_s
        psi,                                                           # psi_rad
        clamp(x.u_d_m_s, 0.0, SPEED_SETPOINT_MAX_M_S),                 # u_d_m_s
        psi_d,                                                         # psi_d_rad
        heading_error_rad(psi, psi_d),                                 # e_psi_rad
    )


def idle_output() -> ControlOutput:
    """Both jets off: the safe answer to an input that is not a number."""
    return ControlOutput(0.0, 0.0, 0.0, 0.0, False, {"input_invalid": 1.0})
