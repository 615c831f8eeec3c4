"""The model the fit adjusts is the simulator itself: one model for the plant and the fit.

A parameter vector becomes a vessel description (``vessel.Vehicle``, the loader's own type)
and an environment (the water current, a nuisance of the session), and each logged manoeuvre
is replayed through ``sim.simulator.Simulator`` - the same RK4 kernel of eqs. (3)-(17), the
same waterjet and motor-lag model - from the measured state, under the logged jet commands.

Parameterisation (the physical coefficients of the condition being fitted; the vessel file
stores some of them as the Table III factors that produce them):

==============  ====================  ===================================================
name            unit                  meaning (vessel-file key written)
==============  ====================  ===================================================
X_u             N/(m/s)               Table II linear drag, both hulls (conditions.C.X_u)
X_uu            N/(m/s)^2             Table II quadratic drag (conditions.C.X_uu)
T_jet_N         N                     bollard thrust of one jet at command 1 (2x: bollard_pull_total_N)
k1              N/(m/s)               thrust fall-off, linear in the inflow speed (advance_loss_linear_N_per_m_s)
k2              N/(m/s)^2             thrust fall-off, quadratic (advance_loss_quadratic_N_per_m2_s2)
motor_tau_s     s                     first-order lag of motor and jet (motor_time_constant_s)
N_r             N m s/rad per m/s     yaw damping, linear: N_r(U) = N_r U (f_N_r)
N_rr            N m s^2/rad^2         yaw damping, quadratic N_|r|r (f_N_rr)
I_z             kg m^2                rigid-body yaw inertia (inertia.yaw_radius_of_gyration_m = sqrt(I_z / m))
Y_v             N s/m per m/s         sway damping, Y_v(v) = Y_v |v| (f_Y_v)
N_v             N s per m/s           yaw moment of sway, N_v(U) = N_v U (f_N_v)
current_n/_e    m/s                   water current toward north / east  } nuisances of the session:
wind_n/_e       m/s                   mean wind toward north / east      } not written to the file
==============  ====================  ===================================================

The wind loads are the simulator's (``sim.environment.Wind``: the vessel file's windage
coefficients), its mean only: gusts are noise to the fit.

The yaw moment arm of the jets is the hull separation B/2 (measured, not fitted), so with the
thrust known from the surge tests the yaw tests fix the yaw inertia (I_z - N_rdot: the added
inertia N_rdot stays at its Table III value) and the damping.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from sim.environment import CurrentSpec, Environment, WindSpec
from sim.simulator import Simulator
from sim.thrust import WaterjetTruth
from vessel import Vehicle, hydro_for

MAX_STEP_S = 0.02       # integration step of the replay (the log period divided to at most this)


@dataclass(frozen=True, slots=True)
class Parameter:
    name: str
    unit: str
    group: str          # drag | thrust | lag | yaw | sway | current
    scale: float        # typical size: the fit moves in units of it
    lo: float
    hi: float


PARAMETERS = {p.name: p for p in (
    Parameter("X_u", "N/(m/s)", "drag", 20.0, -200.0, 500.0),
    Parameter("X_uu", "N/(m/s)^2", "drag", 5.0, -100.0, 200.0),
    Parameter("T_jet_N", "N", "thrust", 50.0, 1.0, 5000.0),
    Parameter("k1", "N/(m/s)", "thrust", 5.0, -100.0, 500.0),
    Parameter("k2", "N/(m/s)^2", "thrust", 2.0, -100.0, 500.0),
    Parameter("motor_tau_s", "s", "lag", 0.1, 0.0, 3.0),
    Parameter("N_r", "N m s/rad per m/s", "yaw", 10.0, -5000.0, 0.0),
    Parameter("N_rr", "N m s^2/rad^2", "yaw", 500.0, -1e5, 0.0),
    Parameter("I_z", "kg m^2", "yaw", 100.0, 1.0, 1e5),
    Parameter("Y_v", "N s/m per m/s", "sway", 100.0, -1e5, 0.0),
    Parameter("N_v", "N s per m/s", "sway", 10.0, -1e4, 1e4),
    Parameter("current_n", "m/s", "current", 0.1, -2.0, 2.0),
    Parameter("current_e", "m/s", "current", 0.1, -2.0, 2.0),
    Parameter("wind_n", "m/s", "wind", 2.0, -25.0, 25.0),
    Parameter("wind_e", "m/s", "wind", 2.0, -25.0, 25.0),
)}
GROUPS = {g: tuple(n for n, p in PARAMETERS.items() if p.group == g)
          for g in ("drag", "thrust", "lag", "yaw", "sway", "current", "wind")}
VESSEL_GROUPS = ("drag", "thrust", "lag", "yaw", "sway")
FACTOR_OF = {"N_r": ("f_N_r", "Nr_k"), "N_rr": ("f_N_rr", "N_rr"), "Y_v": ("f_Y_v", "Yv_k"),
             "N_v": ("f_N_v", "Nv_k")}     # fitted coefficient -> (Table III factor, Hydro field)


def parameter_values(vehicle: Vehicle, condition: str, env: Environment | None = None) -> dict[str, float]:
    """Every fit parameter as the simulator computes it for ``vehicle`` in ``condition``."""
    hy = hydro_for(vehicle, condition)
    cur = env.current if env is not None else None
    wind = env.wind if env is not None else None
    cn, ce = ((cur.speed_m_s * math.cos(math.radians(cur.toward_deg)),
               cur.speed_m_s * math.sin(math.radians(cur.toward_deg))) if cur else (0.0, 0.0))
    wn, we = ((-wind.speed_m_s * math.cos(math.radians(wind.from_deg)),
               -wind.speed_m_s * math.sin(math.radians(wind.from_deg))) if wind else (0.0, 0.0))
    return {"X_u": hy.X_u, "X_uu": hy.X_uu, "T_jet_N": 0.5 * vehicle.T_max_N,
            "k1": vehicle.k1_jet_N_per_m_s, "k2": vehicle.k2_jet_N_per_m2_s2,
            "motor_tau_s": vehicle.motor_tau_s, "N_r": hy.Nr_k, "N_rr": hy.N_rr, "I_z": hy.I_z_kgm2,
            "Y_v": hy.Yv_k, "N_v": hy.Nv_k, "current_n": cn, "current_e": ce,
            "wind_n": wn, "wind_e": we}


def factor_units(vehicle: Vehicle, condition: str) -> dict[str, float]:
    """Each factored coefficient's value per unit of its Table III factor, for this condition."""
    unit = hydro_for(dataclasses.replace(vehicle, factors=dict.fromkeys(vehicle.factors, 1.0)), condition)
    return {name: getattr(unit, field) for name, (_, field) in FACTOR_OF.items()}


def vehicle_with(base: Vehicle, condition: str, values: dict[str, float]) -> Vehicle:
    """``base`` with the given fit parameters (any subset; currents are not vessel data)."""
    cond = dict(base.conditions[condition])
    factors = dict(base.factors)
    units = factor_units(base, condition)
    changes = {}
    for name, value in values.items():
        if name in ("X_u", "X_uu"):
            cond[name] = value
        elif name in FACTOR_OF:
            factors[FACTOR_OF[name][0]] = value / units[name]
        elif name == "T_jet_N":
            changes["T_max_N"] = 2.0 * value
        elif name == "k1":
            changes["k1_jet_N_per_m_s"] = value
        elif name == "k2":
            changes["k2_jet_N_per_m2_s2"] = value
        elif name == "motor_tau_s":
            changes["motor_tau_s"] = value
        elif name == "I_z":
            changes["yaw_gyradius_m"] = math.sqrt(value / cond["mass_kg"])
    conditions = dict(base.conditions, **{condition: cond})
    return dataclasses.replace(base, conditions=conditions, factors=factors, **changes)


def environment_with(values: dict[str, float]) -> Environment:
    """The session's water current and mean wind (no gusts) from their components."""
    cn, ce = values.get("current_n", 0.0), values.get("current_e", 0.0)
    wn, we = values.get("wind_n", 0.0), values.get("wind_e", 0.0)
    current, wind = math.hypot(cn, ce), math.hypot(wn, we)
    return Environment(
        current=CurrentSpec(current, math.degrees(math.atan2(ce, cn)) % 360.0) if current > 0.0 else None,
        wind=WindSpec(wind, math.degrees(math.atan2(-we, -wn)) % 360.0, gusts=False) if wind > 0.0 else None)


def lagged(commands: np.ndarray, tau_s: float, dt_s: float, before: float = 0.0) -> np.ndarray:
    """The motor lag of ``Simulator.step`` over a command series: what the jet runs at during
    each step (``before``: the settled command before the first)."""
    if tau_s <= 0.0:
        return np.asarray(commands, dtype=float)
    a = math.exp(-dt_s / tau_s)
    y, _ = lfilter([1.0 - a], [1.0, -a], commands, zi=[a * before])
    return y


@dataclass(frozen=True, slots=True)
class Window:
    """A stretch of one segment replayed from its measured first state."""

    seg_index: int
    i0: int             # indices into the segment's samples
    i1: int


def replay(vehicle: Vehicle, condition: str, env: Environment, dt_s: float, port: np.ndarray,
           stbd: np.ndarray, x0: tuple[float, float, float, float],
           applied0: tuple[float, float], forced: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """Simulate from x0 = (psi, u, v, r) under the commands (one per sample period ``dt_s``);
    returns the (len(port), 4) array of psi, u, v, r at the end of each period.

    ``forced`` = (psi, v, r) measured at the start of each period: the heading, sway and yaw
    rate are put back to them before each period, so only the surge speed is replayed (the
    surge row of the same kernel, driven by the boat's measured turning)."""
    n_sub = max(1, math.ceil(dt_s / MAX_STEP_S - 1e-9))
    sim = Simulator(vehicle, condition=condition, env=env, dt_s=dt_s / n_sub)
    sim.set_state(*x0, applied=applied0)
    out = np.empty((len(port), 4))
    step, command, place = sim.step, sim.set_command, sim.set_state
    psi_f, v_f, r_f = forced if forced is not None else (None, None, None)
    for k in range(len(port)):
        if forced is not None:
            place(psi_f[k], sim.x[3], v_f[k], r_f[k], applied=sim.applied)
        command(port[k], stbd[k])
        for _ in range(n_sub):
            step()
        x = sim.x
        out[k] = x[2], x[3], x[4], x[5]
    out[:, 0] = np.unwrap(out[:, 0])
    return out


def steady_speed_m_s(vehicle: Vehicle, condition: str, throttle: float) -> float:
    """Calm-water equilibrium of a straight run at ``throttle`` on both jets: 2 T(c, u) = D(u)."""
    hy = hydro_for(vehicle, condition)
    jet = WaterjetTruth(0.5 * vehicle.T_max_N, vehicle.k1_jet_N_per_m_s, vehicle.k2_jet_N_per_m2_s2)
    lo, hi = 0.0, 10.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 2.0 * jet.thrust_N(throttle, mid) > hy.surge_drag_N(mid) else (lo, mid)
    return 0.5 * (lo + hi)
