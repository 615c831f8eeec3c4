"""The hull's own sway in a steady turn, from the vessel model (what the drift estimate allows for).

A turning hull is not aligned with its velocity through the water: its bow points inside the
turn, so it sways outward, v_h, and the sway over ground is v_h plus the drift across the bow.
In a steady turn (v' = r' = 0) the sway row of the manoeuvring model (eqs. (3), (8), (9);
Table III with the quadratic sway damping Y_v = Y_v' |v|) balances

    -(m - X_udot) u r + Y_r' U r + Y_rr |r| r + (Y_v' + Y_vv) |v| v + (Y_vr |r| v + Y_rv |v| r) = 0,

U ~ u, and with the bow inside the turn (sgn v = -sgn r) the last pair cancels (Y_vr = Y_rv), so

    v_h^2 = (a u + b |r|) |r|,   a = (m - X_udot - Y_r') / -(Y_v' + Y_vv),   b = -Y_rr / -(Y_v' + Y_vv).

And the surge of a one-jet turn (what the turn rollout flies, ``guidance.turn_surge_accel``): the
jets push no more than the yaw needs (the speed loop asks for less: the turn is slower than the
leg), and with forward-only jets that thrust, on one jet at the lever b = B/2, is also a surge
force.  The yaw damping it holds in a steady turn is eq. (10)'s, N_r U r + N_rr |r| r, plus the
pontoons' differential drag of eqs. (12)-(14), D'(u) b^2 r for the drag D(u) = X_u u + X_uu u^2
of eq. (17) (D' = X_u + 2 X_uu u), so (U ~ u)

    (m - X_udot) u' = T - D(u),   T b = (-N_r' u + D'(u) b^2) |r| - N_rr r^2.

The nominal model is the vessel file's, in the condition the controllers are designed on
(the autopilot knows nothing else of the boat).
"""
from __future__ import annotations

from typing import NamedTuple


class HullTurn(NamedTuple):
    """The hull in turns on the nominal model: its sway (``turn_sway_coefficients``) and its
    one-jet turn's surge (``turn_surge_coefficients``)."""

    sway_a_m: float
    sway_b_m2: float
    surge: tuple[float, float, float, float, float]


def hull_turn(hydro) -> HullTurn:
    """The hull in turns for ``hydro`` (a ``vessel.Hydro``)."""
    return HullTurn(*turn_sway_coefficients(hydro), turn_surge_coefficients(hydro))


def turn_sway_coefficients(hydro) -> tuple[float, float]:
    """(a m, b m^2) of v_h^2 = (a u_r + b |r|) |r| for ``hydro`` (a ``vessel.Hydro``)."""
    cross_flow = -(hydro.Yv_k + hydro.Y_vv)          # kg/m: the sway drag (Y_v' + Y_vv) |v| v
    a = (hydro.m_kg - hydro.X_udot - hydro.Yr_k) / cross_flow
    b = -hydro.Y_rr / cross_flow
    return a, b


def turn_surge_coefficients(hydro) -> tuple[float, float, float, float, float]:
    """(d1 1/s, d2 1/m, n_u 1/rad, n_0 m/(s rad), n_rr m/rad^2) of the one-jet turn's surge
    (module docstring) per unit of (m - X_udot): D / m11 = d1 u + d2 u^2 and
    T / m11 = (n_u u + n_0) |r| + n_rr r^2 (``guidance.turn_surge_accel``)."""
    m11 = hydro.m_kg - hydro.X_udot
    b = 0.5 * hydro.B_m
    return (hydro.X_u / m11, hydro.X_uu / m11, (-hydro.Nr_k / b + 2.0 * hydro.X_uu * b) / m11,
            hydro.X_u * b / m11, -hydro.N_rr / (b * m11))
