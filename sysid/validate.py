"""`usv-sysid validate`: identify the simulated boat and compare the fit with the simulator.

1. Fly the identification plan (``PLAN``) on the simulated WAM-V through the whole stack, on
   the estimate, each manoeuvre its own flight from rest with its own control log (or .tlog),
   in the trials' default environment unless told otherwise.  The .tlog path flies and fits
   the same plan as the control log: the straight runs alone do not separate the bollard
   thrust from its fall-off with speed (``sysid.fit.STRAIGHT_RUNS_NOTE``), the one-jet turns do.
2. Fit exactly as ``usv-sysid LOGS...`` does, from a start well away from the truth
   (``START_FACTORS``: the fit is not started at the answer).  What is not fitted (the sway
   terms) is held at the vessel file's value, as ``usv-sysid`` holds it: held 50 % off, the
   sway terms biased the yaw inertia 15 % low and the motor lag and bollard thrust high.
3. Compare with the simulator's own values of the same parameters (``sysid.model
   .parameter_values`` of the packaged vessel file, the current and the mean wind): the
   steady speeds at throttles 0.6-1.0 and the bollard thrust of the fitted surge model
   against the simulator's (the equilibria of both models, calm water).
4. Write the fitted vessel file and fly two manoeuvres that were not fitted (``HOLDOUT``: a
   zig-zag at 0.8 throttle and 10 s per side, an acceleration test at 0.7) on a simulator of
   the fitted file and on the simulator itself, same seed and environment: peak yaw rate and
   time to 90 % of the steady speed, from the simulators' true states.
"""
from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from sim.environment import TRIALS_CURRENT, TRIALS_WIND, Environment
from sysid import data as sdata
from sysid import fit as sfit
from sysid import vesselfile
from sysid.flights import Flight, fly
from sysid.model import GROUPS as MODEL_GROUPS
from sysid.model import parameter_values, steady_speed_m_s
from vessel import DEFAULT_VEHICLE_FILE, Vehicle, load_vehicle

PLAN = (   # each surge test on reciprocal headings of a north-south lane, then the yaw tests
    *(Flight("accel", thr, heading_deg=hdg, tail_s=20.0)
      for thr in (0.4, 0.6, 0.8, 1.0) for hdg in (0.0, 180.0)),
    Flight("coast", 1.0, heading_deg=0.0),
    Flight("coast", 1.0, heading_deg=180.0),
    Flight("zigzag", 1.0, tail_s=10.0),
    Flight("turn", 0.5, tail_s=10.0),
    Flight("turn", 1.0, turn_dir=-1, tail_s=10.0),
)
HOLDOUT_ZIGZAG = Flight("zigzag", 0.8, duration_s=60.0, zz_half_s=10.0)
HOLDOUT_ACCEL = Flight("accel", 0.7, duration_s=60.0, heading_deg=90.0)
STEADY_THROTTLES = (0.6, 0.7, 0.8, 0.9, 1.0)
# The fit starts here, relative to the truth (additive for the nuisances): the paper's eq. (1)
# jets without fall-off (k1 = k2 = 0), a 0.5 s motor lag, the drag and yaw terms 20-60 % off.
START_FACTORS = {"X_u": 0.8, "X_uu": 0.5, "T_jet_N": 0.8, "k1": 0.0, "k2": 0.0, "N_r": 2.0,
                 "N_rr": 0.6, "I_z": 1.4, "Y_v": 1.5, "N_v": 0.5}
START_VALUES = {"motor_tau_s": 0.5, "current_n": 0.0, "current_e": 0.0, "wind_n": 0.0, "wind_e": 0.0}
GROUPS = {"drag", "thrust", "lag", "yaw", "current", "wind"}


@dataclass(frozen=True, slots=True)
class Setup:
    seed: int = 0
    condition: str = "lightship"
    env: Environment = Environment(wind=TRIALS_WIND, current=TRIALS_CURRENT)
    source: str = "log"                  # "log" (control logs) | "tlog" (MAVLink telemetry logs)
    keep: str | None = None              # keep the logs and the fitted file here


def _pct(fitted: float, true: float) -> float:
    return 100.0 * (fitted - true) / true


def fly_plan(flights, root: str, setup: Setup, vehicle: Vehicle | None = None) -> list[str]:
    """Each flight in its own directory (a control log, or a .tlog); the paths to read."""
    paths = []
    for i, flight in enumerate(flights):
        where = os.path.join(root, f"flight-{i:02d}-{flight.test}-{flight.throttle:g}")
        tlog = os.path.join(where, "flight.tlog") if setup.source == "tlog" else None
        fly(flight, where, seed=1000 * setup.seed + i, condition=setup.condition, env=setup.env,
            vehicle=vehicle, tlog=tlog)
        paths.append(tlog or where)
    return paths


def holdout_metrics(log_dir: str) -> dict:
    """Peak |r| (deg/s) and the time to 90 % of the steady speed (s) of a flight, true state."""
    rec = sdata.read_recordings([log_dir])[0]
    test = np.flatnonzero(rec.mode == 20)
    t, u, r = rec.t[test], rec.truth["u_m_s"][test], rec.truth["r_rad_s"][test]
    steady = u[t >= t[-1] - 20.0].mean()
    t90 = t[np.argmax(u >= 0.9 * steady)] - t[0]
    return {"peak_yaw_rate_deg_s": math.degrees(np.abs(r).max()), "t90_s": float(t90),
            "steady_speed_m_s": float(steady)}


def validate(setup: Setup, progress=lambda text: None) -> tuple[dict, sfit.FitResult]:
    """The JSON document of `usv-sysid validate` and the fit behind it."""
    truth_vehicle = load_vehicle()
    truth = parameter_values(truth_vehicle, setup.condition, setup.env)
    fitted = {n for g in GROUPS for n in MODEL_GROUPS[g]}
    start = {n: (START_VALUES[n] if n in START_VALUES else truth[n] * START_FACTORS.get(n, 1.0))
             if n in fitted else truth[n] for n in truth}
    with tempfile.TemporaryDirectory(prefix="usv-sysid-") as tmp:
        root = setup.keep or tmp
        progress(f"flying the identification plan ({setup.condition}, seed {setup.seed}) in {root}")
        paths = fly_plan(PLAN, root, setup)
        notes: list[str] = []
        segs = [s for rec in sdata.read_recordings(paths) for s in sdata.segments(rec, notes)]
        sdata.check_coverage(segs, GROUPS, notes)
        progress(f"fitting {len(segs)} manoeuvres")
        result = sfit.fit(segs, truth_vehicle, setup.condition, GROUPS, start, notes)
        out = os.path.join(root, f"fitted-{setup.condition}.toml")
        fitted_vehicle = vesselfile.write(out, str(DEFAULT_VEHICLE_FILE), result, truth_vehicle)
        parameters = {n: {"fitted": result.values[n], "true": truth[n], "stderr": result.stderr[n],
                          "interval": list(result.interval[n])} for n in result.free}
        steady = [abs(_pct(steady_speed_m_s(fitted_vehicle, setup.condition, c),
                           steady_speed_m_s(truth_vehicle, setup.condition, c)))
                  for c in STEADY_THROTTLES]
        bollard = _pct(0.5 * fitted_vehicle.T_max_N, 0.5 * truth_vehicle.T_max_N)
        progress("flying the held-out zig-zag and acceleration test on both simulators")
        held = {}
        for name, flight in (("zigzag", HOLDOUT_ZIGZAG), ("accel", HOLDOUT_ACCEL)):
            runs = {}
            for label, vehicle in (("fitted", fitted_vehicle), ("true", truth_vehicle)):
                where = os.path.join(root, f"holdout-{name}-{label}")
                fly(flight, where, seed=1000 * setup.seed + 99, condition=setup.condition,
                    env=setup.env, vehicle=vehicle)
                runs[label] = holdout_metrics(where)
            held[name] = runs
    doc = {
        "seed": setup.seed, "condition": setup.condition, "parameters": parameters,
        "steady_speed_error_pct_max": max(steady), "bollard_error_pct": bollard,
        "holdout": {
            "zigzag_peak_yaw_rate_error_pct": _pct(held["zigzag"]["fitted"]["peak_yaw_rate_deg_s"],
                                                   held["zigzag"]["true"]["peak_yaw_rate_deg_s"]),
            "accel_t90_error_pct": _pct(held["accel"]["fitted"]["t90_s"], held["accel"]["true"]["t90_s"]),
        },
    }
    return doc, result
