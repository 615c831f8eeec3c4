"""Waterjet thrust of the simulator (Section IV.A.1).  The controllers' bollard model, eq. (1),
lives with them (autopilot/control/model.py)."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class WaterjetTruth:
    """Speed-dependent thrust of one jet (Section IV.A.1, see vessel/wamv14.toml [waterjet]).

    T(c, u_a) = T_max c - k1 u_a sqrt(c) - k2 u_a|u_a|, clipped to [0, T_max c]: forward
    thrust only, and no more than the bollard value at the same command.
    """

    T_max_N: float          # per jet, at command 1, at rest
    k1_N_per_m_s: float
    k2_N_per_m2_s2: float

    def thrust_N(self, command: float, u_a_m_s: float) -> float:
        if command <= 0.0:
            return 0.0
        t_static = self.T_max_N * command
        t = t_static - self.k1_N_per_m_s * u_a_m_s * math.sqrt(command) - self.k2_N_per_m2_s2 * u_a_m_s * abs(u_a_m_s)
        return 0.0 if t < 0.0 else (t_static if t > t_static else t)
