"""3-DOF maneuvering model of the WAM-V USV14, eqs. (3)-(15).

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau + tau_hull + tau_env        (3)
    eta_dot = J(psi) nu                                                        (6)

nu = [u, v, r] is the velocity over ground in body axes; nu_r = nu - nu_c is the velocity
through the water (the current nu_c is irrotational and constant in NED).  The surge row
of D is replaced by the per-hull drag of eqs. (12)-(14) (tau_hull), as in the paper.
One method per equation: the reference the tests check against the matrix form, and the
coefficients the simulator's inlined derivative (sim.simulator.Simulator.derivatives) uses.
"""
from __future__ import annotations

import math

from vessel import Hydro


class VesselDynamics:
    """Kinetics for one displacement condition; build a new one when the condition changes."""

    def __init__(self, hy: Hydro):
        self.hy = hy
        m = hy.m_kg
        self.m11 = m - hy.X_udot                        # eq. (7), x_G = y_G = 0
        a, b = m - hy.Y_vdot, -hy.Y_rdot
        c, d = -hy.N_vdot, hy.I_z_kgm2 - hy.N_rdot
        det = a * d - b * c
        if not det > 0.0:
            raise ValueError(f"mass matrix of condition {hy.condition!r} is not positive definite")
        self.Mi = (d / det, -b / det, -c / det, a / det)  # inverse of the sway-yaw block
        self.half_B = 0.5 * hy.B_m

    def coriolis(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """-C(nu) nu of eq. (8) with x_G = y_G = 0 and the scaled C_A(1,3), C_A(3,1)."""
        hy = self.hy
        m = hy.m_kg
        c13a = hy.coriolis_scale * (hy.Y_vdot * v + 0.5 * (hy.Y_rdot + hy.N_vdot) * r)
        return ((m * v - c13a) * r,
                -(m - hy.X_udot) * u * r,
                c13a * u - hy.X_udot * u * v)

    def damping(self, u: float, v: float, r: float) -> tuple[float, float]:
        """-D(nu) nu of eqs. (9)-(11), sway and yaw rows, Table III coefficients."""
        hy = self.hy
        U = math.sqrt(u * u + v * v)
        av, ar = abs(v), abs(r)
        Y = (hy.Yv_k * av * v + hy.Yr_k * U * r
             + (hy.Y_vv * av + hy.Y_vr * ar) * v + (hy.Y_rv * av + hy.Y_rr * ar) * r)
        N = (hy.Nv_k * U * v + hy.Nr_k * U * r
             + (hy.N_vv * av + hy.N_vr * ar) * v + (hy.N_rv * av + hy.N_rr * ar) * r)
        return Y, N

    def hull_drag(self, u: float, r: float) -> tuple[float, float]:
        """Eqs. (12)-(14): per-pontoon surge drag -> surge force and yaw moment."""
        u_port, u_stbd = u + r * self.half_B, u - r * self.half_B   # port hull at y = -B/2
        d_port = 0.5 * self.hy.surge_drag_N(u_port)
        d_stbd = 0.5 * self.hy.surge_drag_N(u_stbd)
        return -(d_port + d_stbd), (d_stbd - d_port) * self.half_B

    def nu_r_dot(self, u: float, v: float, r: float, X: float, Y: float, N: float) -> tuple[float, float, float]:
        """Solve eq. (3) for the acceleration through the water; X, Y, N: tau + environment."""
        cx, cy, cn = self.coriolis(u, v, r)
        dy, dn = self.damping(u, v, r)
        hx, hn = self.hull_drag(u, r)
        fx, fy, fn = X + cx + hx, Y + cy + dy, N + cn + dn + hn
        i11, i12, i21, i22 = self.Mi
        return fx / self.m11, i11 * fy + i12 * fn, i21 * fy + i22 * fn
