"""Fly a scenario with the whole autopilot: the one control path of the vehicle.

The simulator feeds byte-level sensors (XBus, NMEA, SBUS) to the real drivers through
``hal.sitl.SitlHal``; the autopilot loop (EKF, failsafes, mode logic, controller,
allocation) runs on the simulated clock and drives the jets through the Maestro PWM
bytes, exactly as ``usv-sitl`` and the vehicle do.  The scenario is the operator: it arms
the boat, then either selects GUIDED and streams the speed/heading setpoints (closed-loop
trials; the controller flies on the EKF estimate, or with ``feedback="truth"`` on the
simulator's state), starts the autopilot's open-loop TEST manoeuvre (acceleration and
zig-zag tests, as on the water), or -- with neither -- only arms it and leaves the modes to
the caller (the navigation scenarios upload a mission and select AUTO, RTL or LOITER).

Pre-roll: the trials start at rest or under way.  Before scenario time 0 the stack runs for
``PREROLL_REST_S`` (at rest: power-up, EKF convergence, arming, HOLD) or
``PREROLL_UNDER_WAY_S`` (the autopilot itself brings the boat up to speed on the desired
heading, as in the field).  The scenario's events and faults are shifted by the pre-roll so
they happen at their scenario times; reported times are scenario times.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

from apps.sitl_main import build_sitl_stack
from autopilot.config import AutopilotConfig, ControlConfig, LogConfig, LoopConfig, VehicleConfig
from autopilot.modes.guided import Guided
from autopilot.modes.test import Test
from hal.geodesy import wrap_pi
from hal.sitl import Physics
from hal.sitl_sensors import Fault, parse_fault
from sim.environment import Environment, PayloadEvent
from sim.simulator import Simulator

PREROLL_REST_S = 1.0
PREROLL_UNDER_WAY_S = 40.0
ARM_STEP_S = 0.1


@dataclass(frozen=True, slots=True)
class Manoeuvre:
    """An open-loop TEST manoeuvre: the autopilot's TEST_* parameters."""

    kind: int              # autopilot.modes.test.TEST_ACCELERATION | TEST_ZIGZAG
    throttle: float
    duration_s: float
    half_period_s: float = 7.0


def preroll_s(under_way: bool) -> float:
    return PREROLL_UNDER_WAY_S if under_way else PREROLL_REST_S


def shifted_environment(env: Environment, offset_s: float) -> Environment:
    """The scenario's events at simulator time = scenario time + offset."""
    tow = replace(env.tow, attach_t_s=env.tow.attach_t_s + offset_s) if env.tow else None
    events = tuple(PayloadEvent(e.t_s + offset_s, e.condition) for e in env.payload_events)
    return replace(env, tow=tow, payload_events=events)


def _shift_fault(text: str, offset_s: float) -> Fault:
    f = parse_fault(text)
    return Fault(f.kind, f.t_s + offset_s, f.duration_s)


class StackPilot:
    """The autopilot stack flying the simulator; ``advance`` runs its loop to scenario time t.

    ``physics`` ("json:HOST:PORT", ``sim`` None): the plant is that external physics instead
    (``usv-sim physics`` serving the scenario's simulator, in lockstep over UDP)."""

    def __init__(self, sim: Simulator | None, offset_s: float, *, controller: str, gains: dict,
                 feedback: str, faults: tuple[str, ...], seed: int, under_way: bool, rate_hz: int,
                 setpoint: tuple[float, float] | None = None, manoeuvre: Manoeuvre | None = None,
                 params: dict[str, float] | None = None,
                 before_arm: Callable[[StackPilot], None] | None = None,
                 vessel_file: str | None = None, physics: str | None = None):
        self.offset_s = offset_s
        config = AutopilotConfig(log=LogConfig(enabled=False), control=ControlConfig(controller, dict(gains)),
                                 loop=LoopConfig(rate_hz), vehicle=VehicleConfig(vessel_file=vessel_file))
        shifted = [_shift_fault(f, offset_s) for f in faults]
        self._fault_names = {str(f): text for f, text in zip(shifted, faults)}   # sim time -> scenario time
        self.stack, self.sitl = build_sitl_stack(config, seed=seed, simulator=sim, faults=shifted,
                                                 feedback=feedback,   # gps-unplug: the NMEA GPS
                                                 nmea_gps=any(f.kind == "gps-unplug" for f in shifted),
                                                 physics=physics)
        self.sim: Physics = self.sitl.sim     # ``sim``, or the external physics of ``physics``
        self.ap = self.stack.autopilot
        self.closed_loop = manoeuvre is None and setpoint is not None
        self._setpoint = (math.nan, math.nan)
        self._pending: tuple[float, float] | None = None   # for the next entry into GUIDED
        self._err = {"psi2": 0.0, "u2": 0.0, "pos2": 0.0, "pos_max": 0.0, "n": 0}
        self.saturated = False
        if params:
            self.ap.params.set_many(params)
        if before_arm is not None:          # e.g. upload a fence and try arming outside it
            self.stack.loop.run(ARM_STEP_S)
            before_arm(self)
        self._arm()
        if setpoint is not None and self.closed_loop and under_way:
            self._command(*setpoint)
        self.stack.loop.run(self.offset_s)
        if manoeuvre is not None:
            self._start_test(manoeuvre)
        elif setpoint is not None and self.closed_loop and not under_way:
            self._command(*setpoint)

    def _arm(self) -> None:
        t = self.ap.status.t_s
        while True:
            t += ARM_STEP_S
            self.stack.loop.run(t)
            accepted, reason = self.ap.arm()
            if accepted:
                return
            if t >= self.offset_s - ARM_STEP_S:
                raise RuntimeError(f"scenario pre-roll: could not arm by t={t:.1f} s: {reason}")

    def _start_test(self, m: Manoeuvre) -> None:
        p = self.ap.params
        p.set_many({"TEST_TYPE": m.kind, "TEST_THR": m.throttle, "TEST_DURATION": m.duration_s,
                    "TEST_ZZ_HALF": m.half_period_s})
        self.ap.set_mode(Test.number, "scenario")

    def _command(self, u_d: float, psi_d: float) -> None:
        """Stream the setpoints: a new one goes to GUIDED, or waits for the next entry into
        GUIDED, which the scenario selects whenever no failsafe holds the boat."""
        if (u_d, psi_d) != self._setpoint:
            self._setpoint = (u_d, psi_d)
            if self.ap.mode == Guided.number:
                self._send(u_d, psi_d)
            else:
                self._pending = (u_d, psi_d)
        if self.ap.mode != Guided.number and not self.ap.status.failsafes:
            if self.ap.set_mode(Guided.number, "scenario")[0] and self._pending is not None:
                self._send(*self._pending)
                self._pending = None

    def _send(self, u_d: float, psi_d: float) -> None:
        self.ap.set_speed(u_d)
        self.ap.set_heading(psi_d)

    def advance(self, t_next: float, u_d: float = math.nan, psi_d: float = math.nan) -> None:
        """Run the loop to scenario time ``t_next`` (streaming the setpoints of a closed-loop
        trial)."""
        if self.closed_loop:
            self._command(u_d, psi_d)
        self.stack.loop.run(t_next + self.offset_s)
        self.saturated = self.ap.recorder.saturated
        self._accumulate()

    def _accumulate(self) -> None:
        e = self.ap.recorder.estimate
        if e is None:
            return
        true_n, true_e, true_psi, true_u, _, _ = self.sim.x     # the true state (sitl.truth's fields)
        n, east, _ = self.sitl.frame.to_ned(*e.lat_lon_deg, 0.0)
        d_pos = math.hypot(n - true_n, east - true_e)
        d_psi = wrap_pi(true_psi - e.psi_rad)
        a = self._err
        a["psi2"] += d_psi * d_psi
        a["u2"] += (true_u - e.u_m_s) ** 2
        a["pos2"] += d_pos * d_pos
        a["pos_max"] = max(a["pos_max"], d_pos)
        a["n"] += 1

    def finish(self) -> tuple[dict, list[dict]]:
        """The ``estimation`` block of docs/scenarios.md and the events, in scenario time."""
        a = self._err
        k = max(1, a["n"])
        estimation = {"heading_rms_deg": round(math.degrees(math.sqrt(a["psi2"] / k)), 4),
                      "speed_rms_mps": round(math.sqrt(a["u2"] / k), 4),
                      "position_rms_m": round(math.sqrt(a["pos2"] / k), 3),
                      "position_max_m": round(a["pos_max"], 3)}
        off = self.offset_s
        events = [{"t": round(ev.t_s - off, 3), "kind": ev.kind, "detail": ev.detail}
                  for ev in self.ap.events if ev.t_s >= off]
        for ev in self.sitl.events:
            detail = ev["detail"]
            for shifted, text in self._fault_names.items():
                detail = detail.replace(shifted, text)
            events.append(dict(ev, t=round(ev["t"] - off, 3), detail=detail))
        self.stack.close()
        return estimation, events
