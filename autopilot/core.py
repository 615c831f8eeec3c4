"""The autopilot: one ``tick()`` from sensor measurements to motor commands.

    tick:  poll -> estimate -> monitors -> mode.update -> controller -> output guard -> write

* poll: the HAL's IMU/GPS, compass, fallback GPS and RC; only valid samples count; the
  accelerometer's calibration is applied to the IMU's (``autopilot.inputs.ImuInput``).
* estimate: the estimator (the EKF) and the state navigation flies on.
* monitors: failsafes (HOLD or disarm), the RC mode switch, the geofence, the batteries; each
  may ask for a mode with its reason.
* mode.update: the current mode (``autopilot/modes``, one object each) says what the jets do:
  a speed/heading setpoint, jet commands, or idle.  Disarmed, the jets are off.
* controller: the speed/heading controller (allocation inside it); every speed setpoint, from
  any source, is clamped to SPEED_MAX; its jet commands scaled by the packs' voltage.
* output guard: a NaN/inf or out-of-range jet command idles the jets (the "nan" failsafe).
* write: ``hal.motors.write(cmd, armed)``; a loop stalled past FS_LOOP_TIMEOUT writes off.

The ground link and the programs change the vehicle only through the command methods, each
returning ``(accepted, reason)``; a refused command changes nothing.  Mode changes go through
``set_mode``, which runs the generic checks every mode declares (as Rover's ``Mode::enter``),
then the mode's own; selecting the current mode changes nothing.  Every mode change, failsafe,
health change, arming, mission and fence event is an :class:`Event` in ``events`` (and in the
control log).
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

from autopilot import control, failsafe
from autopilot.arming import ArmingParameters, prearm_failure
from autopilot.aux_outputs import AuxOutputs
from autopilot.battery_monitor import BatteryMonitor
from autopilot.config import AutopilotConfig
from autopilot.control.base import ControlInput, Controller
from autopilot.errors import ConfigError
from autopilot.estimation.estimator import Estimator
from autopilot.events import EventLog
from autopilot.failsafe import FailsafeMonitor
from autopilot.fence_monitor import FenceMonitor
from autopilot.gains import GainBinding
from autopilot.inputs import ImuInput, poll_inputs
from autopilot.logs import ControlLog
from autopilot.loop import LoopStats
from autopilot.modes import MODE_CLASSES, ModeNumber
from autopilot.modes.auto import Auto
from autopilot.modes.base import JetDemand, Mode, ModeRequest, Setpoint, entry_problem
from autopilot.modes.guided import Guided
from autopilot.modes.hold import Hold
from autopilot.navigation.hull import HullTurn, hull_turn
from autopilot.navigation.items import MissionItem
from autopilot.navigation.navigator import NavState, Navigator
from autopilot.parameters import default_registry
from autopilot.params import ParamRegistry
from autopilot.rc import PilotInput, switch_request
from autopilot.reporting import StatusRecorder, log_fields  # noqa: F401  (log_fields: the programs')
from autopilot.speed_limit import SpeedParameters, clamped_speeds, speed_problem
from autopilot.status import Estimate, VehicleStatus
from hal.interfaces import MOTORS_OFF, HalBundle, ImuSample, MotorCommand

IDLE_OUTPUT = (0.0, 0.0, 0.0, 0.0, False)    # port, stbd, tau_x, tau_z, saturated


def boat_length_m(config: AutopilotConfig) -> float:
    """Overall length of the configured vessel (the unit of NAV_LOOKAHEAD)."""
    import vessel
    try:
        return vessel.load_vehicle(config.vehicle.vessel_file).L_oa_m
    except (TypeError, ValueError, OSError) as exc:
        raise ConfigError(f"{config.path}: [vehicle].vessel_file: {exc}".replace("\n", " ")) from None


def vessel_hull_turn(config: AutopilotConfig) -> HullTurn:
    """The hull in turns (``navigation.hull``: its sway and its surge) on the configured vessel's
    nominal model."""
    import vessel
    try:
        return hull_turn(vessel.hydro_for(vessel.load_vehicle(config.vehicle.vessel_file), config.vehicle.condition))
    except (TypeError, ValueError, OSError) as exc:
        raise ConfigError(f"{config.path}: [vehicle]: {exc}".replace("\n", " ")) from None


def build_controller(config: AutopilotConfig) -> Controller:
    """The configured controller on the nominal model of the configured condition."""
    import vessel
    from autopilot.control.model import ControlModel

    name = config.control.controller or control.DEFAULT_CONTROLLER
    if name not in control.CONTROLLERS:
        raise ConfigError(f"{config.path}: [control].controller: unknown {name!r} "
                          f"(known: {', '.join(control.CONTROLLERS)})")
    try:
        vehicle = vessel.load_vehicle(config.vehicle.vessel_file)
        model = ControlModel.from_vessel(vehicle, config.vehicle.condition)
        return control.make_controller(name, model=model, **config.control.gains)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{config.path}: [control]: {exc}".replace("\n", " ")) from None


class Autopilot:
    """Vehicle logic of one process; ``estimator`` None: the EKF (SITL may supply its own)."""

    def __init__(self, config: AutopilotConfig, hal: HalBundle, params: ParamRegistry | None = None,
                 *, controller: Controller | None = None, log: ControlLog | None = None,
                 estimator: Estimator | None = None) -> None:
        self.config, self.hal, self.log = config, hal, log
        self.params = params if params is not None else default_registry()
        self.controller = controller if controller is not None else build_controller(config)
        self.gains = GainBinding(self, self.params)
        now = hal.clock.now()
        self.events = EventLog(hal.clock, log)
        self._event = self.events.add
        self.monitor = FailsafeMonitor(self.params, now)
        self.aux = AuxOutputs(hal)
        self.nav = Navigator(self.params, boat_length_m(config), self._event, actions=self,
                             hull_turn=vessel_hull_turn(config))
        self.fence = FenceMonitor(self.params, self.nav)
        self.battery = BatteryMonitor(self.params, hal.power, self.monitor, self.disarm)
        self.pilot, self.imu = PilotInput(self.params, self._event), ImuInput(self.params, self._event)
        self.estimator = estimator or Estimator(None, now, config.estimation.origin_deg)
        if self.estimator.frame is not None:        # a configured origin
            self.nav.set_frame(self.estimator.frame)
        self.context = VehicleContext(self)
        self.modes: dict[int, Mode] = {cls.number: cls(self.params) for cls in MODE_CLASSES}
        self.active: Mode = self.modes[Hold.number]
        self.armed = False
        self._flown = Setpoint(0.0, 0.0)           # the last setpoint flown
        self.requested: ModeRequest | None = None     # a mode's own request this tick
        self.last_tick_s: float | None = None
        self._last_control_s = now
        self._output = IDLE_OUTPUT
        self._motors_ok = True
        self.loop_stats: LoopStats | None = None   # set by the program: the FixedRateLoop's LoopStats
        self.arming = self.params.view(ArmingParameters)
        self.params.bind(ArmingParameters, lambda p: setattr(self, "arming", p))
        self.speeds = self.params.view(SpeedParameters)
        self.params.bind(SpeedParameters, self._set_speeds)
        self.recorder = StatusRecorder(self, log)
        self.recorder.take(now)
        for note in self.params.migrated:
            self._event("param", f"migrated {note}", now)
        self._set_speeds(self.speeds, check=True)

    # ================================================================= commands
    def arm(self, force: bool = False) -> tuple[bool, str]:
        if self.armed:
            return True, "already armed"
        if not force and self.arming.ARMING_CHECK:
            reason = self.prearm_failure()
            if reason:
                self._event("arming", f"arming refused: {reason}")
                return False, reason
        self.armed = True
        self.controller.reset()
        self._event("arming", "armed (forced)" if force else "armed")
        self.nav.armed_at(self.estimator.nav_state())
        return True, "armed"

    def prearm_failure(self) -> str:
        """Why the vehicle may not arm now ("" = all checks pass)."""
        return prearm_failure(self.arming, self.monitor.active, self.estimator.converged,
                              self.monitor.rc_present(self.hal.clock.now()), self.pilot.params_valid(),
                              self.fence.prearm_problem(), self.battery.prearm_problem())

    def disarm(self) -> tuple[bool, str]:
        if self.armed:
            self.armed = False
            self._event("arming", "disarmed")
        return True, "disarmed"

    def set_mode(self, mode: int, reason: str = "command") -> tuple[bool, str]:
        try:
            new = self.modes.get(int(mode))
        except (TypeError, ValueError):
            new = None
        if new is None:
            return False, f"unknown mode {mode!r}"
        why = entry_problem(new, self.estimator.usable(), self.monitor.active,
                            self.estimator.nav_state() is not None)
        if why:
            return False, why
        if new is self.active:
            return True, new.name
        ok, why = new.enter(self.context)
        if not ok:
            return False, why
        if new.requires_estimate:
            self.controller.reset()
        self._event("mode", f"{self.active.name} -> {new.name} ({reason})")
        self.active.exit(self.context)
        self.active = new
        if new.describe():
            self._event(new.name.lower(), new.describe())
        return True, new.name

    def set_speed(self, u_d_m_s: float) -> tuple[bool, str]:
        why = speed_problem(u_d_m_s, self.speeds.SPEED_MAX)
        return (False, why) if why else self.active.set_speed(self.context, float(u_d_m_s))

    def set_heading(self, psi_d_rad: float) -> tuple[bool, str]:
        if not math.isfinite(psi_d_rad):
            return False, f"heading {psi_d_rad!r} is not finite"
        return self.active.set_heading(self.context, psi_d_rad)

    # ---------------------------------------------------------------- navigation commands
    def upload_mission(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        """A complete mission (item 0 home); validated as a whole, swapped in atomically, if
        the mode allows it now (refused: the old mission is kept)."""
        ok, why = self.active.mission_replaced(self.context, len(items))
        if not ok:
            self._event("mission", f"mission refused: {why}")
            return False, why
        return self.nav.upload_mission(items)

    def set_mission_current(self, seq: int) -> tuple[bool, str]:
        why = self.nav.executor.item_problem(seq, "mission item")
        if why:
            return False, why
        ok, why = self.active.set_mission_current(self.context, seq)
        if ok:
            self._event("mission", why)
        return ok, why

    def start_mission(self, first: int | None = None) -> tuple[bool, str]:
        """MAV_CMD_MISSION_START: AUTO from ``first`` (default the first item)."""
        why = self.nav.executor.item_problem(first, "first item") if first is not None else ""
        if why:
            return False, why
        why = self.nav.mission_flyable()
        if why:
            return False, f"mission cannot be flown: {why}"
        if not self.estimator.usable():
            return False, "AUTO needs a healthy EKF"
        ok, why = self.set_mode(Auto.number, "mission start")
        if not ok:
            return False, why
        self.nav.executor.start(first)
        self.modes[Auto.number].restart(self.context)    # type: ignore[attr-defined]
        return True, "mission started"

    def go_to(self, lat_deg: float, lon_deg: float, speed_m_s: float | None = None,
              change_mode: bool = True) -> tuple[bool, str]:
        """A position target: go there on the path-following guidance, then keep station
        (GUIDED; ``change_mode`` selects it first)."""
        why = self.nav.target_problem(lat_deg, lon_deg) or (
            speed_problem(speed_m_s, self.speeds.SPEED_MAX) if speed_m_s is not None else "")
        if why:
            return False, why
        if change_mode:
            ok, why = self.set_mode(Guided.number, "go to")
            if not ok:
                return False, why
        return self.active.go_to(self.context, lat_deg, lon_deg, speed_m_s)

    def set_home(self, lat_deg: float | None, lon_deg: float | None) -> tuple[bool, str]:
        """MAV_CMD_DO_SET_HOME (None, None: here); arming no longer moves it."""
        return self.nav.set_home_command(lat_deg, lon_deg, self.estimator.nav_state())

    def manual_input(self, throttle: float, steering: float, source: str = "gcs") -> tuple[bool, str]:
        """Ground-station sticks (-1..1); RC sticks, when present, take precedence."""
        return self.pilot.gcs_sticks(throttle, steering, self.hal.clock.now(), source)

    def gcs_heartbeat(self) -> tuple[bool, str]:
        return self.monitor.gcs_heartbeat(self.hal.clock.now())

    def on_task_error(self, task_name: str, exc: BaseException) -> None:
        """FixedRateLoop hook: a task raised; report it and make the outputs safe."""
        now = self.hal.clock.now()
        self.monitor.fault(now, "task", f"task {task_name} raised {type(exc).__name__}: {exc}")
        self._event("error", f"task {task_name}: {type(exc).__name__}: {exc}", now)
        self._output = IDLE_OUTPUT
        self._write_motors(MOTORS_OFF)

    # ================================================================= the tick
    def tick(self) -> None:
        """One loop tick; ``status`` then holds its outcome."""
        now = self.hal.clock.now()
        since = now - self.last_tick_s if self.last_tick_s is not None else 0.0
        self.last_tick_s = now
        stalled = since > self.monitor.p.FS_LOOP_TIMEOUT
        if stalled:
            self.monitor.fault(now, "loop", f"loop stalled {since:.2f} s")
        imu, fixes, headings = poll_inputs(self.hal, self.monitor, self.pilot, self.imu, now)
        self._estimate(now, imu, fixes, headings)
        self._monitors(now)
        demand = self._mode_demand(now)
        port, stbd = self._guard(*self._control(demand, now), now)
        self._write_motors(MOTORS_OFF if stalled else MotorCommand(port, stbd),
                           armed=False if stalled else None)
        self.events.flush(now)
        self.recorder.take(now)

    def _estimate(self, now: float, imu: ImuSample | None, fixes: list, headings: list) -> None:
        est = self.estimator
        if est.update(now, imu, fixes, headings) and est.frame is not None:   # it has started
            self.nav.set_frame(est.frame)
            self._event("health", f"EKF origin at first fix {fixes[0].lat_deg:.6f}, "
                        f"{fixes[0].lon_deg:.6f}", now)
        if est.ekf is not None:   # the EKF failsafe watches a filter that has converged once
            self.monitor.ekf_healthy = est.ok or not est.converged

    def _monitors(self, now: float) -> None:
        """Failsafes, the RC mode switch, the geofence and the batteries, in that order."""
        for tr in failsafe.report(self.monitor.update(now), self._event, now):
            if self.armed and tr.action == failsafe.DISARM:
                self.disarm()
            elif self.armed and not self.active.idle:
                self.set_mode(Hold.number, f"failsafe {tr.name}")
        self._apply(switch_request(self.pilot.switch_moved(self.monitor.rc_present(now)),
                                   self.nav.mission_flyable))
        self._apply(self.fence.update(now, self.estimator.nav_state(), self.armed, self.active,
                                      self._event))
        self._apply(self.battery.update(now, self.armed, self.active, self._event))

    def _apply(self, request: ModeRequest | None) -> None:
        """A monitor's mode request (module docstring of autopilot.modes.base)."""
        if request is None:
            return
        if request.note:
            self._event(request.kind, request.note)
        number, (ok, why) = request.number, self.set_mode(request.number, request.reason)
        if not ok and request.fallback is not None:
            number = request.fallback
            self.set_mode(number, request.reason)
        elif not ok:
            self._event(request.kind, f"{request.reason} to {ModeNumber(number).name} refused: {why}")
        if request.report:
            self._event(request.kind, request.report.format(mode=ModeNumber(number).name))

    def _mode_demand(self, now: float) -> JetDemand | Setpoint | None:
        """What the current mode asks of the jets (None: idle)."""
        self.nav.clear_output()
        mode, state = self.active, self.estimator.nav_state()
        self.nav.trail.record(now, state, self.armed)    # in every mode (Smart RTL's way home)
        if not self.armed or mode.requires_estimate and (state is None or not self.estimator.usable()):
            return None
        demand = mode.update(self.context, state)
        request, self.requested = self.requested, None     # a mode that ended itself (TEST)
        self._apply(request)
        return demand

    def _control(self, demand: JetDemand | Setpoint | None, now: float) -> tuple[float, float]:
        dt_s = now - self._last_control_s
        self._last_control_s = now
        self.recorder.diagnostics = {}
        if demand is None:
            self._output = IDLE_OUTPUT
            return 0.0, 0.0
        if isinstance(demand, JetDemand):
            self._output = (demand.port, demand.stbd, math.nan, math.nan, False)
            return demand.port, demand.stbd
        limit = self.speeds.SPEED_MAX          # a NaN speed flies at it too
        self._flown = sp = demand if demand.u_d_m_s <= limit else Setpoint(limit, demand.psi_d_rad)
        u, v, r, psi, u_dot = self.estimator.feedback()
        out = self.battery.compensate(self.controller.update(ControlInput(now, dt_s, u, v, r, psi, sp.u_d_m_s,
                                                                          sp.psi_d_rad, u_dot)))
        self._output = (out.port, out.stbd, out.tau_x_N, out.tau_z_Nm, out.saturated)
        self.recorder.diagnostics = out.diagnostics
        return out.port, out.stbd

    def _guard(self, port: float, stbd: float, now: float) -> tuple[float, float]:
        if 0.0 <= port <= 1.0 and 0.0 <= stbd <= 1.0:     # False for NaN too
            return port, stbd
        self.monitor.fault(now, "nan", f"bad command port={port!r} stbd={stbd!r}")
        self._output = IDLE_OUTPUT
        return 0.0, 0.0

    def _write_motors(self, cmd: MotorCommand, armed: bool | None = None) -> None:
        """Write the jets; a failed write is the "motors" failsafe (HOLD, health bit false)."""
        try:
            self.hal.motors.write(cmd, self.armed if armed is None else armed)
            self._motors_ok = True
        except (OSError, ValueError) as exc:
            self._motors_ok = False
            self.monitor.fault(self.hal.clock.now(), "motors", f"motor output failed: {exc}")

    def _set_speeds(self, p: SpeedParameters, check: bool = False) -> None:
        """SPEED_MAX lowered (or ``check``: a file may have lowered it under them): one event
        says what now flies at it; the tick clamps whatever else comes."""
        check, self.speeds = check or p.SPEED_MAX != self.speeds.SPEED_MAX, p
        notes = clamped_speeds(self.modes.values(), self.context, self.params, p.SPEED_MAX) if check else []
        if notes:
            self._event("param", f"SPEED_MAX {p.SPEED_MAX:g} m/s: {', '.join(notes)}")

    @property
    def setpoint(self) -> Setpoint:
        """The speed and heading setpoint: the one a ground station gave (GUIDED), else the
        last flown."""
        return self.active.held_setpoint() or self._flown

    @property
    def mode(self) -> ModeNumber:
        return ModeNumber(self.active.number)

    @property
    def status(self) -> VehicleStatus:
        """The vehicle status of the last tick (``recorder``: it and the control-log row)."""
        return self.recorder.status


class VehicleContext:
    """What the modes may use of the vehicle (``autopilot.modes.base.ModeContext``)."""

    def __init__(self, ap: Autopilot) -> None:
        self.ap = ap
        self.nav = ap.nav

    def now(self) -> float:
        return self.ap.hal.clock.now()

    def nav_state(self) -> NavState | None:
        return self.ap.estimator.nav_state()

    def heading_rad(self) -> float:
        e = self.ap.estimator.estimate
        return e.psi_rad if e is not None else self.ap.estimator.last_state().psi_rad

    def sticks(self, now: float) -> tuple[float, float]:
        return self.ap.pilot.sticks(now, self.ap.monitor.rc_present(now))

    def event(self, kind: str, detail: str) -> None:
        self.ap.events.add(kind, detail)

    def request_mode(self, number: int, reason: str) -> None:
        self.ap.requested = ModeRequest(number, reason)

    def speed_limit(self) -> float:
        return self.ap.speeds.SPEED_MAX
