"""Eq. (3) written literally with 3x3 matrices (numpy): the oracle for the scalar kernel
of sim/vessel.py, and the baseline of benchmarks/plant.py."""
import numpy as np

from vessel import Hydro


def matrices(hy: Hydro, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M (7), C(nu) (8) and D(nu) (9)-(11) with x_G = y_G = 0; surge row of D left out (12)-(13)."""
    u, v, r = nu
    m = hy.m_kg
    M = np.array([[m - hy.X_udot, 0.0, 0.0],
                  [0.0, m - hy.Y_vdot, -hy.Y_rdot],
                  [0.0, -hy.N_vdot, hy.I_z_kgm2 - hy.N_rdot]])
    c13 = hy.coriolis_scale * (hy.Y_vdot * v + 0.5 * (hy.Y_rdot + hy.N_vdot) * r)
    C = (np.array([[0, 0, -m * v], [0, 0, m * u], [m * v, -m * u, 0]])
         + np.array([[0, 0, c13], [0, 0, -hy.X_udot * u], [-c13, hy.X_udot * u, 0]]))
    U = np.hypot(u, v)
    Dl = -np.array([[0, 0, 0], [0, hy.Yv_k * abs(v), hy.Yr_k * U], [0, hy.Nv_k * U, hy.Nr_k * U]])
    Dn = -np.array([[0, 0, 0],
                    [0, hy.Y_vv * abs(v) + hy.Y_vr * abs(r), hy.Y_rv * abs(v) + hy.Y_rr * abs(r)],
                    [0, hy.N_vv * abs(v) + hy.N_vr * abs(r), hy.N_rv * abs(v) + hy.N_rr * abs(r)]])
    return M, C, Dl + Dn


def nu_dot(hy: Hydro, nu: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """M^-1 (tau + tau_hull - C nu - D nu), tau_hull from eqs. (12)-(14)."""
    M, C, D = matrices(hy, nu)
    u, _, r = nu
    hb = 0.5 * hy.B_m
    d_port, d_stbd = 0.5 * hy.surge_drag_N(u + r * hb), 0.5 * hy.surge_drag_N(u - r * hb)
    tau_hull = np.array([-(d_port + d_stbd), 0.0, (d_stbd - d_port) * hb])
    return np.linalg.solve(M, tau + tau_hull - C @ nu - D @ nu)
