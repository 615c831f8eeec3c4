"""What the vehicle reports of each tick: its status (read by the ground link and the trials)
and a control-log row.

The status values are taken at the end of every tick (cheap: by value) and the
:class:`~autopilot.status.VehicleStatus` is built from them only when it is read, so a
lockstep trial that reads only the estimate does not pay for it.  The control log's columns
are the fixed ``LOG_FIELDS`` and the controller's diagnostics; the true state columns are the
estimator's reference (the simulator's truth in SITL, NaN on the vehicle).
"""
from __future__ import annotations

import math
from typing import Any

from autopilot.battery_monitor import BatteryMonitor
from autopilot.control.base import ControlInput, Controller
from autopilot.estimation.estimator import Estimator
from autopilot.failsafe import FailsafeMonitor
from autopilot.fence_monitor import FenceMonitor
from autopilot.logs import ControlLog
from autopilot.modes import ModeNumber
from autopilot.rc import PilotInput
from autopilot.status import Estimate, SensorHealth, VehicleStatus

LOG_FIELDS = (
    "t_s", "mode", "armed", "failsafes",
    "true_north_m", "true_east_m", "true_psi_rad", "true_u_m_s", "true_v_m_s", "true_r_rad_s",
    "est_north_m", "est_east_m", "est_psi_rad", "est_u_m_s", "est_v_m_s", "est_r_rad_s",
    "est_pos_sigma_m", "u_d_m_s", "psi_d_rad", "cmd_port", "cmd_stbd", "tau_x_N", "tau_z_Nm",
    "saturated", "loop_cost_us", "loop_overruns",
)
_NAN6 = (math.nan,) * 6


def log_fields(controller: Controller) -> tuple[str, ...]:
    """Control-log columns: the fixed ones plus the controller's diagnostics (adaptive estimates).

    The diagnostic names are found by one probe step of the controller, which is then reset.
    """
    probe = controller.update(ControlInput(0.0, 0.02, 0.5, 0.0, 0.0, 0.0, 0.5, 0.0))
    controller.reset()
    return LOG_FIELDS + tuple(f"diag_{name}" for name in probe.diagnostics)


class StatusRecorder:
    """The last tick's status and control-log row of an autopilot ``ap``.  The parts that live
    as long as it are kept here by their types (a compiled build reads them directly, not
    through the untyped ``ap``: core imports this module, not the other way round)."""

    def __init__(self, ap: Any, log: ControlLog | None) -> None:
        self.ap = ap
        self.log = log
        self.monitor: FailsafeMonitor = ap.monitor
        self.pilot: PilotInput = ap.pilot
        self.estimator: Estimator = ap.estimator
        self.fence: FenceMonitor = ap.fence
        self.battery: BatteryMonitor = ap.battery
        self.pulses_of = ap.hal.motors          # its ``last_pulses_us`` where the backend has them
        self.diagnostics: dict[str, float] = {}
        self._diag_names = tuple(name[len("diag_"):] for name in log.fields[len(LOG_FIELDS):]) \
            if log is not None else ()
        self._parts: tuple = ()
        self._status: VehicleStatus | None = None

    def take(self, now: float) -> None:
        """Take the tick's status values (the mutable ones by value)."""
        ap, m, est, nav = self.ap, self.monitor, self.estimator, self.ap.nav
        active, armed, output, setpoint = ap.active, ap.armed, ap._output, ap.setpoint
        port, stbd = (output[0], output[1]) if armed else (0.0, 0.0)
        frame = self.pilot.frame
        self._parts = (
            now, active.number, armed, est.estimate, setpoint.u_d_m_s, setpoint.psi_d_rad,
            port, stbd, getattr(self.pulses_of, "last_pulses_us", (0, 0)),
            frame.channels if frame is not None else (),
            m.rc_present(now), ap._motors_ok, m.active_names(), self.diagnostics,
            nav.home, nav.status_parts(active.flies_mission), self.fence.status,
            est.last_fix, self.battery.status)
        self._status = None

    @property
    def estimate(self) -> Estimate | None:
        """The navigation solution of the last tick (``status.estimate``)."""
        return self._parts[3]

    @property
    def saturated(self) -> bool:
        """The controller's allocation gave something up at the last tick (a jet at 0 or 1)."""
        return self.ap._output[4]

    @property
    def status(self) -> VehicleStatus:
        if self._status is None:
            self._status = self._build(*self._parts)
        return self._status

    def _build(self, now, mode, armed, estimate, u_d, psi_d, port, stbd, pwm, rc, rc_present,
               motors_ok, failsafes, diagnostics, home, nav, fence, gps, batteries) -> VehicleStatus:
        """``failsafes``: the active failsafes of that tick (the health bits are made of them)."""
        health = SensorHealth(imu="imu" not in failsafes, gps="gps" not in failsafes,
                              compass="compass" not in failsafes, rc=rc_present,
                              motors=motors_ok and "motors" not in failsafes,
                              ahrs="ahrs" not in failsafes)
        return VehicleStatus(
            t_s=now, mode=ModeNumber(mode), armed=armed, estimate=estimate, u_d_m_s=u_d, psi_d_rad=psi_d,
            motor_port=port, motor_stbd=stbd, pwm_us=pwm, rc_channels=rc, health=health,
            failsafes=failsafes, controller=self.ap.controller.name, diagnostics=diagnostics,
            home=home, nav=self.ap.nav.status_of(nav), fence=fence, gps=gps, batteries=batteries)

    def write_log_row(self) -> None:
        """One control-log row of the last tick (its status values; the log task runs right
        after the tick)."""
        if self.log is None:
            return
        ap = self.ap
        now, mode, armed, e, u_d, psi_d = self._parts[:6]      # the last tick's
        truth = self.estimator.reference()
        true6 = truth if truth is not None else _NAN6
        est7 = ((e.north_m, e.east_m, e.psi_rad, e.u_m_s, e.v_m_s, e.r_rad_s, e.pos_sigma_m)
                if e is not None else _NAN6 + (math.nan,))
        stats = ap.loop_stats
        cost = stats.cost_s.last * 1e6 if stats is not None else math.nan
        overruns = stats.overruns if stats is not None else 0
        port, stbd, tau_x, tau_z, saturated = ap._output
        diag = self.diagnostics
        self.log.write((now, float(mode), float(armed), float(self.monitor.bits),
                        *true6, *est7, u_d, psi_d, port, stbd, tau_x, tau_z,
                        float(saturated), cost, float(overruns),
                        *[diag.get(k, math.nan) for k in self._diag_names]))
