"""The hull's own sway in a steady turn, from the vessel model (what the drift estimate allows for).

A turning hull is not aligned with its velocity through the water: its bow points inside the
turn, so it sways outward, v_h, and the sway over ground is v_h plus the drift across the bow.
In a steady turn (v' = r' = 0) the sway row of the manoeuvring model (eqs. (3), (8), (9);
Table III with the quadratic sway damping Y_v = Y_v' |v|) balances

    -(m - X_udot) u r + Y_r' U r + Y_rr |r| r + (Y_v' + Y_vv) |v| v + (Y_vr |r| v + Y_rv |v| r) = 0,

U ~ u, and with the bow inside the turn (sgn v = -sgn r) the last pair cancels (Y_vr = Y_rv), so

    v_h^2 = (a u + b |r|) |r|,   a = (m - X_udot - Y_r') / -(Y_v' + Y_vv),   b = -Y_rr / -(Y_v' + Y_vv).

The nominal model is the vessel file's, in the condition the controllers are designed on
(the autopilot knows nothing else of the boat).
"""
from __future__ import annotations


def turn_sway_coefficients(hydro) -> tuple[float, float]:
    """(a m, b m^2) of v_h^2 = (a u_r + b |r|) |r| for ``hydro`` (a ``vessel.Hydro``)."""
    cross_flow = -(hydro.Yv_k + hydro.Y_vv)          # kg/m: the sway drag (Y_v' + Y_vv) |v| v
    a = (hydro.m_kg - hydro.X_udot - hydro.Yr_k) / cross_flow
    b = -hydro.Y_rr / cross_flow
    return a, b
