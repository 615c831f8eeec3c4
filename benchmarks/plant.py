"""Plant-only benchmark: simulated seconds per wall second of sim.Simulator (RK4, dt 0.01 s).

    python benchmarks/plant.py [--seconds 300]

Baseline in the same run: eq. (3) with numpy 3x3 matrices and np.linalg.solve (the style
of Fossen's PythonVehicleSimulator), stepped by the same RK4 on the same state.  The
compiled kernel's one-time cost in a process (numba loading it from its cache, or compiling
it on a machine that has no cache yet) is timed apart, before the rates.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.environment import TRIALS_CURRENT, TRIALS_WIND, Environment, TowSpec  # noqa: E402
from sim.simulator import Simulator                                            # noqa: E402
from tests.sim.matrix_form import nu_dot                                       # noqa: E402


def time_plant(sim: Simulator, seconds: float) -> float:
    sim.set_command(0.9, 0.8)
    t0 = time.perf_counter()
    sim.advance_to(sim.t_s + seconds)
    return seconds / (time.perf_counter() - t0)


def time_matrix_baseline(sim: Simulator, seconds: float) -> float:
    """Same plant, derivatives from the matrix form (calm water, no environment)."""
    hy, jet, B = sim.dyn.hy, sim.jet, sim.dyn.hy.B_m
    x, dt = np.zeros(6), sim.dt_s

    def f(x):
        psi, nu = x[2], x[3:]
        tp, ts = jet.thrust_N(0.9, nu[0] + nu[2] * B / 2), jet.thrust_N(0.8, nu[0] - nu[2] * B / 2)
        c, s = np.cos(psi), np.sin(psi)
        eta_dot = np.array([nu[0] * c - nu[1] * s, nu[0] * s + nu[1] * c, nu[2]])
        return np.concatenate([eta_dot, nu_dot(hy, nu, np.array([tp + ts, 0.0, (tp - ts) * B / 2]))])

    n = int(seconds / dt)
    t0 = time.perf_counter()
    for _ in range(n):
        k1 = f(x); k2 = f(x + 0.5 * dt * k1); k3 = f(x + 0.5 * dt * k2); k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return seconds / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="simulated seconds per case")
    a = ap.parse_args()
    t0 = time.perf_counter()
    Simulator(env=Environment(TRIALS_WIND, TRIALS_CURRENT, TowSpec(0.0))).step()   # the kernels' first
    # calls: loaded from numba's cache (or compiled)
    first_s = time.perf_counter() - t0
    calm = time_plant(Simulator(), a.seconds)
    full = time_plant(Simulator(env=Environment(TRIALS_WIND, TRIALS_CURRENT, TowSpec(0.0))), a.seconds)
    base = time_matrix_baseline(Simulator(), min(a.seconds, 60.0))
    print(f"first step in this process:        {first_s:8.2f} s (kernel load or compile, once)")
    print(f"plant, calm water:                 {calm:8.0f} simulated s per wall s")
    print(f"plant, wind + gusts, current, tow: {full:8.0f} simulated s per wall s")
    print(f"baseline (numpy matrix form):      {base:8.0f} simulated s per wall s")
    print(f"ratio compiled kernel / baseline:  {calm / base:8.1f}x")


if __name__ == "__main__":
    main()
