"""The autopilot: one ``tick()`` from sensor measurements to motor commands.

Per tick:  poll the HAL (IMU/GPS, compass, fallback GPS, RC)  ->  EKF predict and updates
->  failsafe checks  ->  geofence  ->  mode logic  ->  navigation (AUTO, RTL, LOITER, GUIDED
to a position: speed and heading setpoints from ``autopilot.navigation``)  ->  controller
(allocation inside it), RC or GCS stick mixing (MANUAL) or the open-loop manoeuvre (TEST)  ->
NaN/inf guard  ->  ``hal.motors.write(cmd, armed)``.  Disarmed, every output is at its off
pulse.  Every speed setpoint, from any source, is clamped to SPEED_MAX at every tick.

The ground link and the programs change the vehicle only through the command methods
(``arm``, ``disarm``, ``set_mode``, ``set_speed``, ``set_heading``, ``manual_input``,
``gcs_heartbeat``; navigation: ``upload_mission``, ``upload_fence``, ``upload_rally``,
``set_mission_current``, ``start_mission``, ``go_to``, ``set_home``, ``set_servo``,
``set_relay``), each returning ``(accepted, reason)``.  Every mode change, failsafe, health
change, arming, mission and fence event is an :class:`Event` in ``events`` (and in the
control log).

AUTO flies the stored mission and is refused, with the reason, when there is none that can be
flown (no home yet, no items).  The RC switch keeps working without one: its AUTO position
selects AUTO when the mission can be flown and LOITER where the boat is otherwise, with an
event saying why (a boat whose operator flips to "auto" should not drift off, nor be left in
MANUAL with the sticks centred).
"""
from __future__ import annotations

import collections
import math
from typing import Any, Callable, Sequence

from autopilot import control, failsafe
from autopilot.config import AutopilotConfig
from autopilot.control.base import ControlInput, Controller
from autopilot.control.signals import clamp
from autopilot.errors import ConfigError
from autopilot.estimation import EkfParams, NavigationEkf
from autopilot.gains import GainBinding
from autopilot.logs import ControlLog, Event
from autopilot.loop import LoopStats
from autopilot.modes import OpenLoopManoeuvre, mix_differential
from autopilot.navigation.items import MissionItem
from autopilot.navigation.navigator import NAV_MODES, Navigator
from autopilot.params import (FENCE_ACTION_HOLD, FENCE_ACTION_LOITER, FENCE_ACTION_REPORT,
                              FENCE_ACTION_RTL, RC_CHANNELS, SPEED_SETPOINTS, ParamRegistry,
                              default_registry)
from autopilot.status import Estimate, FenceStatus, Mode, SensorHealth, VehicleStatus
from hal.geodesy import LocalFrame
from hal.interfaces import MOTORS_OFF, HalBundle, ImuSample, MotorCommand, RcFrame
from hal.sbus import RcCalibration, RcChannelMap

GCS_STICK_TIMEOUT_S = 1.0    # ground-station sticks older than this count as centred
RC_SWITCH_DEBOUNCE_S = 0.2   # a new mode-switch position counts once held this long (Rover's)
MAX_EVENTS = 10_000          # events kept in memory (all go to the control log)
LOG_FIELDS = (
    "t_s", "mode", "armed", "failsafes",
    "true_north_m", "true_east_m", "true_psi_rad", "true_u_m_s", "true_v_m_s", "true_r_rad_s",
    "est_north_m", "est_east_m", "est_psi_rad", "est_u_m_s", "est_v_m_s", "est_r_rad_s",
    "est_pos_sigma_m", "u_d_m_s", "psi_d_rad", "cmd_port", "cmd_stbd", "tau_x_N", "tau_z_Nm",
    "saturated", "loop_cost_us", "loop_overruns",
)
_NAN6 = (math.nan,) * 6
RC_PARAMS = frozenset(("RCMAP_THROTTLE", "RCMAP_STEER", "MODE_CH", *(
    f"RC{ch}_{suffix}" for ch in range(1, RC_CHANNELS + 1) for suffix in ("MIN", "TRIM", "MAX", "DZ"))))
FENCE_GIVE_UP_M = 100.0      # further outside than this a breach means HOLD (Rover)
FENCE_BREACH_BOUNDARY = 3    # MAVLink FENCE_BREACH


def boat_length_m(config: AutopilotConfig) -> float:
    """Overall length of the configured vessel (the unit of NAV_LOOKAHEAD)."""
    import vessel
    try:
        return vessel.load_vehicle(config.vehicle.vessel_file).L_oa_m
    except (TypeError, ValueError, OSError) as exc:
        raise ConfigError(f"{config.path}: [vehicle].vessel_file: {exc}".replace("\n", " ")) from None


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
    """Vehicle logic of one process.  ``truth`` (SITL only) returns the simulator's state."""

    def __init__(self, config: AutopilotConfig, hal: HalBundle, params: ParamRegistry | None = None,
                 *, controller: Controller | None = None, log: ControlLog | None = None,
                 truth: Callable[[], Any] | None = None, feedback: str = "estimate",
                 ekf_params: EkfParams | None = None,
                 truth_position: Callable[[], tuple[float, float]] | None = None) -> None:
        if feedback not in ("estimate", "truth") or (feedback == "truth" and (
                truth is None or truth_position is None)):
            raise ConfigError(f"feedback {feedback!r}: 'estimate', or 'truth' with truth sources "
                              f"of the state and the position")
        self.config = config
        self.hal = hal
        self.params = params if params is not None else default_registry()
        self.controller = controller if controller is not None else build_controller(config)
        self.gains = GainBinding(self, self.params)
        self.log = log
        self._diag_names = tuple(name[len("diag_"):] for name in log.fields[len(LOG_FIELDS):]) \
            if log is not None else ()
        self.truth = truth
        self.truth_position = truth_position
        self.feedback = feedback
        self.ekf_params = ekf_params or EkfParams()
        self.events: collections.deque[Event] = collections.deque(maxlen=MAX_EVENTS)
        now = hal.clock.now()
        self.monitor = failsafe.FailsafeMonitor(self.params, now)
        self.nav = Navigator(self.params, boat_length_m(config), self._event)
        self.nav.actions = self
        self._nav_state = (now, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._nav_state_ok = False
        self._fence = FenceStatus(False, False, False, 0, 0, math.nan)
        self._fence_clearance = math.inf
        self._fence_detail = ""
        self.ekf: NavigationEkf | None = None
        self.frame: LocalFrame | None = None
        est = config.estimation
        if est.origin_lat_deg is not None and est.origin_lon_deg is not None:   # both or neither
            self._start_ekf(LocalFrame(est.origin_lat_deg, est.origin_lon_deg))
        self.mode = Mode.HOLD
        self.armed = False
        self.u_d_m_s = 0.0
        self.psi_d_rad = 0.0
        self._pending_speed: float | None = None
        self._pending_heading: float | None = None
        self._test: OpenLoopManoeuvre | None = None
        self._gcs_sticks = (0.0, 0.0, -math.inf)     # throttle, steering, t_s
        self._rc_frame: RcFrame | None = None        # latest valid frame
        self._rc_switch: Mode | None = None
        self._rc_switch_moved: tuple[Mode, float] | None = None   # new position, since t_s
        self._rc_map: RcChannelMap | None = None
        self._rc_map_good = RcChannelMap()
        self._rc_params_ok = True
        self.params.on_change(self._param_changed)
        self.last_tick_s: float | None = None
        self._last_control_s = now
        self._estimate: Estimate | None = None
        self._estimate_ok = False
        self._output = (0.0, 0.0, 0.0, 0.0, False)   # port, stbd, tau_x, tau_z, saturated
        self._diagnostics: dict[str, float] = {}
        self._motors_ok = True
        self.loop_stats: LoopStats | None = None   # set by the program: the FixedRateLoop's LoopStats
        self._status: VehicleStatus | None = None
        self._make_status(now)
        for note in self.params.migrated:
            self._event("param", f"migrated {note}", now)
        self._clamp_speed_setpoints()     # a file may have lowered SPEED_MAX under them

    # ================================================================= commands
    def arm(self, force: bool = False) -> tuple[bool, str]:
        if self.armed:
            return True, "already armed"
        if not force and self.params.get_bool("ARMING_CHECK"):
            reason = self.prearm_failure()
            if reason:
                self._event("arming", f"arming refused: {reason}")
                return False, reason
        self.armed = True
        self.controller.reset()
        self._event("arming", "armed (forced)" if force else "armed")
        if not self.nav.home_locked and self._nav_state_ok:    # Rover: home is where it armed
            self.nav.set_home_deg(*self.nav.to_deg(*self._nav_state[1:3]), locked=False)
        return True, "armed"

    @property
    def saturated(self) -> bool:
        """The controller's allocation gave something up at the last tick (a jet at 0 or 1)."""
        return self._output[4]

    def prearm_failure(self) -> str:
        """Why the vehicle may not arm now ("" = all checks pass)."""
        now = self.hal.clock.now()
        m = self.monitor
        for name in ("imu", "compass", "ekf", "loop", "nan", "task", "motors", "ahrs"):
            if m.active[name]:
                return f"failsafe {name} active"
        if self.ekf is None or not self.ekf.converged:
            return "EKF not converged"
        if self.params.get_bool("ARMING_RC_REQ") and not m.rc_present(now):
            return "RC not present"
        self.rc_map()
        if not self._rc_params_ok:
            return "RC parameters invalid (RCMAP_*, MODE_CH, RCn_MIN/TRIM/MAX/DZ)"
        if self._fence.enabled and self._fence_clearance < 0.0:
            return f"outside the fence ({self._fence_detail})"
        return ""

    def disarm(self) -> tuple[bool, str]:
        if self.armed:
            self.armed = False
            self._event("arming", "disarmed")
        return True, "disarmed"

    def set_mode(self, mode: Mode | int, reason: str = "command") -> tuple[bool, str]:
        try:
            mode = Mode(mode)
        except ValueError:
            return False, f"unknown mode {mode!r}"
        if mode in NAV_MODES and self._estimate_unusable():
            return False, f"{mode.name} needs a healthy EKF"
        blocked = failsafe.mode_blockers(mode, self.monitor.active)
        if blocked:
            return False, f"{mode.name} refused: failsafe {', '.join(blocked)} active"
        if mode in (Mode.AUTO, Mode.RTL, Mode.LOITER) and not self._nav_state_ok:
            return False, f"{mode.name} needs a position"
        if mode == Mode.AUTO:
            why = self.nav.mission_flyable()
            if why:
                return False, f"AUTO refused: {why}"
        if mode == Mode.RTL and self.nav.home is None:
            return False, "RTL refused: no home position yet"
        now = self.hal.clock.now()
        if mode == Mode.GUIDED:
            self.nav.set_guided_target(None, None, None, None)    # go_to sets its own after this
            self.u_d_m_s = self._pending_speed if self._pending_speed is not None else 0.0
            self.psi_d_rad = (self._pending_heading if self._pending_heading is not None
                              else self._estimate.psi_rad if self._estimate is not None
                              else self._nav_state[3])
            self._pending_speed = self._pending_heading = None
        if mode in NAV_MODES:
            self.controller.reset()
        test = None
        if mode == Mode.TEST:
            p = self.params
            test = self._test = OpenLoopManoeuvre(p.get_int("TEST_TYPE"), p.get("TEST_THR"),
                                                  p.get("TEST_DURATION"), p.get("TEST_ZZ_HALF"), now,
                                                  p.get("TEST_COAST"), p.get_int("TEST_TURN_DIR"))
        if mode != self.mode:
            self._event("mode", f"{self.mode.name} -> {mode.name} ({reason})", now)
            self.nav.leave(self.mode)
            self.mode = mode
            if mode in NAV_MODES:
                self.nav.enter(mode, self._nav_state)
        if test is not None:
            self._event("test", test.describe(), now)
        return True, mode.name

    def set_speed(self, u_d_m_s: float) -> tuple[bool, str]:
        limit = self.params.get("SPEED_MAX")
        if not (math.isfinite(u_d_m_s) and 0.0 <= u_d_m_s <= limit):
            return False, f"speed {u_d_m_s!r} m/s outside 0..{limit:g}"
        u = float(u_d_m_s)
        if self.mode == Mode.GUIDED and self.nav.guided_target is not None:
            self.nav.guided_speed = u if u > 0.0 else None
        elif self.mode == Mode.GUIDED:
            self.u_d_m_s = u
        elif self.mode == Mode.AUTO:
            self.nav.executor.speed_m_s = u if u > 0.0 else None    # DO_CHANGE_SPEED as a command
        else:
            self._pending_speed = u
        return True, f"speed {u_d_m_s:.2f} m/s"

    def set_heading(self, psi_d_rad: float) -> tuple[bool, str]:
        if not math.isfinite(psi_d_rad):
            return False, f"heading {psi_d_rad!r} is not finite"
        if self.mode in (Mode.AUTO, Mode.RTL, Mode.LOITER):
            return False, f"{self.mode.name} steers by its navigation; use GUIDED for a heading"
        psi = psi_d_rad % (2.0 * math.pi)
        if self.mode == Mode.GUIDED:
            if self.nav.guided_target is not None:      # a heading setpoint replaces the target
                self.nav.set_guided_target(None, None, None, None)
                self.u_d_m_s = 0.0
            self.psi_d_rad = psi
        else:
            self._pending_heading = psi
        return True, f"heading {math.degrees(psi):.1f} deg"

    # ---------------------------------------------------------------- navigation commands
    def upload_mission(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        """A complete mission (item 0 home); validated as a whole, swapped in atomically."""
        return self._uploaded("mission", "mission", self.nav.upload_mission(items))

    def _uploaded(self, kind: str, what: str, result: tuple[bool, str]) -> tuple[bool, str]:
        """The event of an upload's verdict; the verdict."""
        ok, reason = result
        self._event(kind, reason if ok else f"{what} refused: {reason}")
        return result

    @property
    def mission_items(self) -> tuple[MissionItem, ...]:
        return self.nav.executor.mission.items

    def upload_fence(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        return self._uploaded("fence", "fence", self.nav.upload_fence(items))

    @property
    def fence_items(self) -> tuple[MissionItem, ...]:
        return self.nav.fence.items

    def upload_rally(self, items: Sequence[MissionItem]) -> tuple[bool, str]:
        return self._uploaded("mission", "rally points", self.nav.upload_rally(items))

    @property
    def rally_items(self) -> tuple[MissionItem, ...]:
        return self.nav.rally.items

    def set_mission_current(self, seq: int) -> tuple[bool, str]:
        n = len(self.nav.executor.mission)
        if not (isinstance(seq, int) and 0 <= seq < n) or n <= 1:
            return False, f"mission item {seq!r} outside 0..{n - 1}" if n > 1 else "no mission"
        self.nav.executor.set_current(seq)
        self._event("mission", f"current item {max(1, seq)}")
        return True, f"current item {max(1, seq)}"

    def start_mission(self, first: int | None = None) -> tuple[bool, str]:
        """MAV_CMD_MISSION_START: AUTO from ``first`` (default the first item)."""
        n = len(self.nav.executor.mission)
        if first is not None and not (isinstance(first, int) and 0 <= first < n):
            return False, f"first item {first!r} outside 0..{n - 1}"
        why = self.nav.mission_flyable()
        if why:
            return False, f"mission cannot be flown: {why}"
        if self._estimate_unusable():
            return False, "AUTO needs a healthy EKF"
        self.nav.executor.start(first)
        if self.mode != Mode.AUTO:
            return self.set_mode(Mode.AUTO, "mission start")
        self.nav.enter(Mode.AUTO, self._nav_state)
        return True, "mission started"

    def go_to(self, lat_deg: float, lon_deg: float, speed_m_s: float | None = None) -> tuple[bool, str]:
        """GUIDED position target: go there on the path-following guidance, then keep station."""
        if not _is_lat_lon(lat_deg, lon_deg):
            return False, f"target ({lat_deg!r}, {lon_deg!r}) is not a latitude/longitude"
        limit = self.params.get("SPEED_MAX")
        if speed_m_s is not None and not (math.isfinite(speed_m_s) and 0.0 <= speed_m_s <= limit):
            return False, f"speed {speed_m_s!r} m/s outside 0..{limit:g}"
        if self.nav.frame is None:
            return False, "no position yet"
        if self._fence.enabled and self.nav.fence_present:
            clearance, which = self.nav.fence_clearance(*self.nav.to_ne(lat_deg, lon_deg))
            if clearance < self.params.get("FENCE_MARGIN"):
                return False, f"target outside the fence or within FENCE_MARGIN of it ({which})"
        reply = True, f"going to {lat_deg:.7f}, {lon_deg:.7f}"
        if self.mode == Mode.GUIDED and self.nav.guided_target == (lat_deg, lon_deg):
            self.nav.guided_speed = speed_m_s or self.nav.guided_speed    # streamed: no restart
            return reply
        if self.mode != Mode.GUIDED:
            ok, why = self.set_mode(Mode.GUIDED, "go to")
            if not ok:
                return False, why
        self.nav.set_guided_target(lat_deg, lon_deg, speed_m_s or None, self._nav_state)
        return reply

    def set_home(self, lat_deg: float | None, lon_deg: float | None) -> tuple[bool, str]:
        """MAV_CMD_DO_SET_HOME (None, None: the present position).  Arming no longer moves it."""
        if lat_deg is None or lon_deg is None:
            if not self._nav_state_ok:
                return False, "no position yet"
            lat_deg, lon_deg = self.nav.to_deg(*self._nav_state[1:3])
        elif not _is_lat_lon(lat_deg, lon_deg):
            return False, f"home ({lat_deg!r}, {lon_deg!r}) is not a latitude/longitude"
        self.nav.set_home_deg(lat_deg, lon_deg, locked=True)
        self._event("mission", f"home set to {lat_deg:.7f}, {lon_deg:.7f}")
        return True, "home set"

    def set_servo(self, servo: int, pulse_us: int) -> tuple[bool, str]:
        """MAV_CMD_DO_SET_SERVO (also the mission item): an aux output of the HAL."""
        return self._aux(lambda aux: aux.set_servo(int(servo), int(pulse_us)),
                         f"servo {servo} at {pulse_us} us")

    def set_relay(self, relay: int, on: bool) -> tuple[bool, str]:
        """MAV_CMD_DO_SET_RELAY (also the mission item)."""
        return self._aux(lambda aux: aux.set_relay(int(relay), bool(on)),
                         f"relay {relay} {'on' if on else 'off'}")

    def _aux(self, write: Callable, done: str) -> tuple[bool, str]:
        if self.hal.aux is None:
            return False, "no aux outputs on this vehicle"
        try:
            write(self.hal.aux)
        except (ValueError, TypeError, OSError) as exc:
            return False, str(exc)
        return True, done

    def manual_input(self, throttle: float, steering: float, source: str = "gcs") -> tuple[bool, str]:
        """Ground-station sticks (-1..1); RC sticks, when present, take precedence."""
        if not (math.isfinite(throttle) and math.isfinite(steering)):
            return False, "stick values must be finite"
        self._gcs_sticks = (clamp(throttle, -1.0, 1.0), clamp(steering, -1.0, 1.0),
                            self.hal.clock.now())
        return True, f"sticks from {source}"

    def gcs_heartbeat(self) -> tuple[bool, str]:
        self.monitor.gcs_heartbeat(self.hal.clock.now())
        return True, "heartbeat"

    def on_task_error(self, task_name: str, exc: BaseException) -> None:
        """FixedRateLoop hook: a task raised; report it and make the outputs safe."""
        now = self.hal.clock.now()
        self.monitor.fault(now, "task", f"task {task_name} raised {type(exc).__name__}: {exc}")
        self._event("error", f"task {task_name}: {type(exc).__name__}: {exc}", now)
        self._output = (0.0, 0.0, 0.0, 0.0, False)
        self._write_motors(MOTORS_OFF)

    # ================================================================= the tick
    def tick(self) -> None:
        """One loop tick; ``status`` then holds its outcome."""
        now = self.hal.clock.now()
        last = self.last_tick_s
        stalled = last is not None and now - last > self.params.view["FS_LOOP_TIMEOUT"]
        if stalled and last is not None:
            self.monitor.fault(now, "loop", f"loop stalled {now - last:.2f} s")
        self.last_tick_s = now
        self._poll_and_estimate(now)
        self._apply_failsafes(now)
        port, stbd = self._command(now)
        if stalled:
            self._write_motors(MOTORS_OFF, armed=False)   # motors off, whatever the mode
        else:
            self._write_motors(MotorCommand(port, stbd))
        self._make_status(now)

    def _poll_and_estimate(self, now: float) -> None:
        hal, m = self.hal, self.monitor
        imu_samples, fixes = hal.imu_gps.poll()
        headings = hal.compass.poll()
        if hal.gps is not None:
            fixes = fixes + hal.gps.poll()
        for frame in hal.rc.poll():
            m.rc_frame(frame.t_s, not frame.frame_lost, frame.failsafe)
            if not frame.frame_lost and not frame.failsafe and len(frame.channels) >= 16:
                self._rc_frame = frame
        imu = _latest_valid(imu_samples)      # only valid samples are fresh: a sensor that sends
        if imu is not None:                   # nothing but NaN goes stale like a silent one
            m.last_imu_s = imu.t_s
            if imu.orientation_ok:
                m.last_attitude_s = imu.t_s
        headings = [h for h in headings if h.valid] if headings else headings   # most ticks: none
        if headings:
            m.last_compass_s = headings[-1].t_s
        good_fixes = [fix for fix in fixes if fix.valid] if fixes else fixes   # in range for LocalFrame
        if good_fixes:
            m.last_gps_s = good_fixes[-1].t_s
            if self.ekf is None:
                first = good_fixes[0]
                self._start_ekf(LocalFrame(first.lat_deg, first.lon_deg))
                self._event("health", f"EKF origin at first fix {first.lat_deg:.6f}, "
                            f"{first.lon_deg:.6f}", now)
        ekf = self.ekf
        if ekf is None:
            return
        if imu is not None:   # the latest sample holds over the tick (IMU rate >= loop rate)
            ekf.predict(imu.t_s, imu)
        else:
            ekf.predict(now, None)
        for fix in good_fixes:
            ekf.update_gps(fix)
        for heading in headings:
            ekf.update_compass(heading)
        self._estimate = est = ekf.estimate()
        self._estimate_ok = est.healthy and _finite_estimate(est)   # est.healthy: ekf.healthy now
        # the EKF failsafe watches a filter that has converged once (start-up is not a fault)
        self.monitor.ekf_healthy = self._estimate_ok or not ekf.converged
        self._update_nav_state(now)

    def _start_ekf(self, frame: LocalFrame) -> None:
        self.frame = frame
        self.ekf = NavigationEkf(frame, self.ekf_params)
        self.nav.set_frame(frame)
        if self.nav.home is None:        # home starts at the origin; arming moves it (Rover)
            self.nav.set_home_deg(frame.lat0_deg, frame.lon0_deg, locked=False)

    def _update_nav_state(self, now: float) -> None:
        """(t, north, east, psi, u, v, r, dt) the navigation flies on: the estimate, or with
        ``feedback="truth"`` the simulator's state (position included)."""
        dt = now - self._nav_state[0]
        if self.feedback == "truth":
            truth, position, frame = self.truth, self.truth_position, self.frame
            assert truth is not None and position is not None and frame is not None   # checked at start
            s = truth()
            n, e, _ = frame.to_ned(*position())
            self._nav_state = (now, n, e, s.psi_rad, s.u_m_s, s.v_m_s, s.r_rad_s, dt)
            self._nav_state_ok = True
            return
        est = self._estimate
        if est is None or not self._estimate_ok:
            self._nav_state_ok = False
            return
        self._nav_state = (now, est.north_m, est.east_m, est.psi_rad, est.u_m_s, est.v_m_s,
                           est.r_rad_s, dt)
        self._nav_state_ok = True

    def _check_fence(self, now: float) -> None:
        """Breach -> FENCE_ACTION in this same tick; clears FENCE_MARGIN back inside."""
        p, f = self.params, self._fence
        enabled = p.view["FENCE_ENABLE"] != 0.0
        present = self.nav.fence_present
        if not (enabled and present and self._nav_state_ok):
            if (f.enabled != enabled or f.present != present
                    or not enabled and (f.breached or f.breach_type)):   # else: unchanged
                self._fence = FenceStatus(enabled, present, f.breached and enabled,
                                          f.breach_count, f.breach_type if enabled else 0,
                                          f.breach_t_s)
            self._fence_clearance = math.inf
            return
        n, e = self._nav_state[1:3]
        breached, count, t_breach = f.breached, f.breach_count, f.breach_t_s
        if not breached:                     # every tick: containment only (cheap)
            if not (f.enabled and f.present):
                self._fence = FenceStatus(True, True, False, count, 0, t_breach)
            which = self.nav.fence_outside(n, e)
            self._fence_clearance = -1.0 if which else math.inf
            if which:
                clearance, which = self.nav.fence_clearance(n, e)
                self._fence_clearance = min(clearance, -1e-9)
                self._fence_detail = f"{-clearance:.1f} m outside {which}"
                count, t_breach = count + 1, now
                self._fence = FenceStatus(True, True, True, count, FENCE_BREACH_BOUNDARY, t_breach)
                self._fence_action(clearance, which, now)
            return
        clearance, which = self.nav.fence_clearance(n, e)      # breached: how far back inside
        self._fence_clearance, self._fence_detail = clearance, f"{-clearance:.1f} m outside {which}"
        if clearance >= p.get("FENCE_MARGIN"):
            breached = False
            self._event("fence", "fence breach cleared", now)
        self._fence = FenceStatus(True, True, breached, count,
                                  FENCE_BREACH_BOUNDARY if breached else 0, t_breach)

    def _fence_action(self, clearance: float, which: str, now: float) -> None:
        action = self.params.get_int("FENCE_ACTION")
        where = f"{-clearance:.1f} m outside {which}"
        if not self.armed or action == FENCE_ACTION_REPORT or self.mode == Mode.HOLD:
            self._event("fence", f"fence breach: {where}", now)
            return
        wanted = {FENCE_ACTION_RTL: Mode.RTL, FENCE_ACTION_HOLD: Mode.HOLD,
                  FENCE_ACTION_LOITER: Mode.LOITER}[action]
        if -clearance > FENCE_GIVE_UP_M:
            wanted = Mode.HOLD
        if self.mode == wanted:
            self._event("fence", f"fence breach: {where} (already {wanted.name})", now)
            return
        ok, why = self.set_mode(wanted, "fence breach")
        if not ok:
            self.set_mode(Mode.HOLD, "fence breach")
            wanted = Mode.HOLD
        self._event("fence", f"fence breach: {where} -> {wanted.name}", now)

    def _apply_failsafes(self, now: float) -> None:
        for tr in self.monitor.update(now):
            kind = "health" if tr.name in failsafe.HEALTH_ONLY else "failsafe"
            if not tr.active:
                self._event(kind, f"{tr.name} cleared", now)
                continue
            self._event(kind, f"{tr.name}: {tr.detail} -> {tr.action}", now)
            if not self.armed or tr.action == failsafe.NONE:
                continue
            if tr.action == failsafe.DISARM:
                self.disarm()
            elif self.mode != Mode.HOLD:
                self.set_mode(Mode.HOLD, f"failsafe {tr.name}")
        self._follow_rc_switch()
        self._check_fence(now)

    def rc_map(self) -> RcChannelMap:
        """Channel assignment and per-channel calibration from RCMAP_*/MODE_CH/RCn_*."""
        if self._rc_map is None:
            get = self.params.get_int
            try:
                calibration = tuple(
                    RcCalibration(*(get(f"RC{ch}_{suffix}") for suffix in ("MIN", "TRIM", "MAX", "DZ")))
                    for ch in range(1, RC_CHANNELS + 1))
                self._rc_map = RcChannelMap(get("RCMAP_THROTTLE"), get("RCMAP_STEER"),
                                            get("MODE_CH"), calibration)
                self._rc_params_ok = True
            except ValueError as exc:   # keep the previous assignment, say why
                self._event("param", f"RC parameters rejected: {exc}")
                self._rc_map = self._rc_map_good
                self._rc_params_ok = False
            self._rc_map_good = self._rc_map
        return self._rc_map

    def _param_changed(self, name: str, _value: float) -> None:
        if name in RC_PARAMS:
            self._rc_map = None
        if name == "SPEED_MAX":
            self._clamp_speed_setpoints()

    def _clamp_speed_setpoints(self) -> None:
        """SPEED_MAX (lowered): the speed setpoints held now are clamped to it -- GUIDED's,
        the one waiting for GUIDED, a go-to's, the mission's DO_CHANGE_SPEED -- and the
        setpoint parameters above it fly at it (they keep their values); one event says what
        (STATUSTEXT).  The tick clamps whatever else comes, from any source."""
        limit = self.params.get("SPEED_MAX")
        nav, notes = self.nav, []

        def clamped(what: str, u_m_s: float) -> float:
            if u_m_s <= limit:
                return u_m_s
            notes.append(f"{what} {u_m_s:.2f} -> {limit:.2f}")
            return limit

        def clamped_if_set(what: str, u_m_s: float | None) -> float | None:
            return None if u_m_s is None else clamped(what, u_m_s)
        if self.mode == Mode.GUIDED:
            self.u_d_m_s = clamped("GUIDED", self.u_d_m_s)
        self._pending_speed = clamped_if_set("next GUIDED", self._pending_speed)
        nav.guided_speed = clamped_if_set("go-to", nav.guided_speed)
        nav.executor.speed_m_s = clamped_if_set("DO_CHANGE_SPEED", nav.executor.speed_m_s)
        notes += [f"{name} {self.params.get(name):g} flies at {limit:g}"
                  for name in SPEED_SETPOINTS if self.params.get(name) > limit]
        if notes:
            self._event("param", f"SPEED_MAX {limit:g} m/s: {', '.join(notes)}")

    def _follow_rc_switch(self) -> None:
        """The RC/auto switch selects MANUAL or AUTO when it moves (and at the first frame),
        once the new position has held for RC_SWITCH_DEBOUNCE_S: SBUS has no checksum, and
        a channel value garbled in one frame must not change the mode."""
        frame = self._rc_frame
        if frame is None or not self.monitor.rc_present(self.hal.clock.now()):
            return
        position = Mode.AUTO if self.rc_map().auto_selected(frame) else Mode.MANUAL
        if position == self._rc_switch:
            self._rc_switch_moved = None
            return
        if self._rc_switch_moved is None or self._rc_switch_moved[0] != position:
            self._rc_switch_moved = (position, frame.t_s)
        if frame.t_s - self._rc_switch_moved[1] >= RC_SWITCH_DEBOUNCE_S - 1e-9:
            self._rc_switch_moved = None
            first = self._rc_switch is None
            self._rc_switch = position
            if not first or position == Mode.MANUAL:
                why = self.nav.mission_flyable() if position == Mode.AUTO else ""
                if why:
                    self._event("mode", f"RC switch AUTO: {why} -> LOITER where the boat is")
                    position = Mode.LOITER
                accepted, reason = self.set_mode(position, "RC switch")
                if not accepted:
                    self._event("mode", f"RC switch to {position.name} refused: {reason}")

    def _command(self, now: float) -> tuple[float, float]:
        """Jet commands of the current mode, with the NaN/inf guard."""
        dt_s = now - self._last_control_s
        self._last_control_s = now
        mode = self.mode
        self._diagnostics = {}
        self.nav.clear_output()
        if not self.armed or mode == Mode.HOLD:
            self._output = (0.0, 0.0, 0.0, 0.0, False)
            return 0.0, 0.0
        if mode == Mode.MANUAL:
            port, stbd = self._manual(now)
            self._output = (port, stbd, math.nan, math.nan, False)
        elif mode == Mode.TEST:
            cmd = self._test.command(now) if self._test is not None else None
            if cmd is None:
                self.set_mode(Mode.HOLD, "test finished")
                cmd = (0.0, 0.0)
            port, stbd = cmd
            self._output = (port, stbd, math.nan, math.nan, False)
        else:
            if self._estimate_unusable() or not self._nav_state_ok:   # no estimate: idle
                self._output = (0.0, 0.0, 0.0, 0.0, False)
                return 0.0, 0.0
            if mode != Mode.GUIDED or self.nav.guided_target is not None:
                setpoint = self.nav.update(mode, self._nav_state)
                if setpoint is None:          # AUTO done with MIS_DONE_BEHAVE = HOLD, RTL done
                    self._output = (0.0, 0.0, 0.0, 0.0, False)
                    return 0.0, 0.0
                self.u_d_m_s, self.psi_d_rad = setpoint
            if self.u_d_m_s > self.params.view["SPEED_MAX"]:     # any source (min() costs 0.2 us)
                self.u_d_m_s = self.params.view["SPEED_MAX"]
            u, v, r, psi, u_dot = self._feedback_state()
            out = self.controller.update(ControlInput(now, dt_s, u, v, r, psi,
                                                      self.u_d_m_s, self.psi_d_rad, u_dot))
            port, stbd = out.port, out.stbd
            self._output = (port, stbd, out.tau_x_N, out.tau_z_Nm, out.saturated)
            self._diagnostics = out.diagnostics
        if not (0.0 <= port <= 1.0 and 0.0 <= stbd <= 1.0):     # False for NaN too
            self.monitor.fault(now, "nan", f"bad command port={port!r} stbd={stbd!r}")
            self._output = (0.0, 0.0, 0.0, 0.0, False)
            return 0.0, 0.0
        return port, stbd

    def _manual(self, now: float) -> tuple[float, float]:
        p = self.params
        if self._rc_frame is not None and self.monitor.rc_present(now):
            rc_map = self.rc_map()        # each channel's dead zone applied there
            throttle = rc_map.throttle_of(self._rc_frame)
            steering = rc_map.steering_of(self._rc_frame)
        else:
            throttle, steering, t_s = self._gcs_sticks
            if now - t_s > GCS_STICK_TIMEOUT_S:
                throttle = steering = 0.0
        return mix_differential(throttle, steering, p.get("MAN_THR_MAX"))

    def _feedback_state(self) -> tuple[float, float, float, float, float]:
        """u, v, r, psi and the surge acceleration du/dt the controller flies on."""
        if self.feedback == "truth":
            assert self.truth is not None                 # the constructor checked
            s = self.truth()
            return s.u_m_s, s.v_m_s, s.r_rad_s, s.psi_rad, s.u_dot_m_s2
        e, ekf = self._estimate, self.ekf
        assert e is not None and ekf is not None          # the caller checked _estimate_unusable
        return e.u_m_s, e.v_m_s, e.r_rad_s, e.psi_rad, ekf.surge_acceleration()

    def _estimate_unusable(self) -> bool:
        if self.feedback == "truth":
            return False
        return self._estimate is None or not self._estimate_ok

    def _write_motors(self, cmd: MotorCommand, armed: bool | None = None) -> None:
        """Write the jets; a failed write is the "motors" failsafe (HOLD, health bit false)."""
        try:
            self.hal.motors.write(cmd, self.armed if armed is None else armed)
            self._motors_ok = True
        except (OSError, ValueError) as exc:
            self._motors_ok = False
            self.monitor.fault(self.hal.clock.now(), "motors", f"motor output failed: {exc}")

    # ================================================================= reporting
    def _event(self, kind: str, detail: str, t_s: float | None = None) -> None:
        event = Event(self.hal.clock.now() if t_s is None else t_s, kind, detail)
        self.events.append(event)
        if self.log is not None:
            self.log.event(event)

    @property
    def status(self) -> VehicleStatus:
        """The vehicle status of the last tick (built when first read: a lockstep trial that
        reads only the estimate does not pay for it)."""
        if self._status is None:
            self._status = self._build_status(*self._status_parts)
        return self._status

    @property
    def estimate(self) -> Estimate | None:
        """The navigation solution of the last tick (``status.estimate``)."""
        return self._status_parts[3]

    def _make_status(self, now: float) -> None:
        """Take the last tick's status values (the mutable ones by value); ``status`` builds
        the VehicleStatus from them when it is read."""
        m = self.monitor
        port, stbd = self._output[0], self._output[1]
        if not self.armed:
            port = stbd = 0.0
        self._status_parts = (
            now, self.mode, self.armed, self._estimate, self.u_d_m_s, self.psi_d_rad, port, stbd,
            getattr(self.hal.motors, "last_pulses_us", (0, 0)),
            self._rc_frame.channels if self._rc_frame is not None else (),
            m.rc_present(now), self._motors_ok, m.active_names(), self._diagnostics,
            self.nav.home, self.nav.status_parts(self.mode), self._fence)
        self._status = None

    def _build_status(self, now, mode, armed, estimate, u_d, psi_d, port, stbd, pwm, rc,
                      rc_present, motors_ok, failsafes, diagnostics, home, nav,
                      fence) -> VehicleStatus:
        """``failsafes``: the active failsafes of that tick (the health bits are made of them)."""
        health = SensorHealth(imu="imu" not in failsafes, gps="gps" not in failsafes,
                              compass="compass" not in failsafes, rc=rc_present,
                              motors=motors_ok and "motors" not in failsafes,
                              ahrs="ahrs" not in failsafes)
        return VehicleStatus(
            t_s=now, mode=mode, armed=armed, estimate=estimate, u_d_m_s=u_d, psi_d_rad=psi_d,
            motor_port=port, motor_stbd=stbd, pwm_us=pwm, rc_channels=rc, health=health,
            failsafes=failsafes, controller=self.controller.name, diagnostics=diagnostics,
            home=home, nav=self.nav.status_of(nav), fence=fence)

    def write_log_row(self) -> None:
        """One control-log row of the last tick (a loop task at the log rate)."""
        if self.log is None:
            return
        now = self._status_parts[0]          # the last tick's time
        truth = self.truth() if self.truth is not None else None
        true6 = ((truth.north_m, truth.east_m, truth.psi_rad, truth.u_m_s, truth.v_m_s,
                  truth.r_rad_s) if truth is not None else _NAN6)
        e = self._estimate
        est7 = ((e.north_m, e.east_m, e.psi_rad, e.u_m_s, e.v_m_s, e.r_rad_s, e.pos_sigma_m)
                if e is not None else _NAN6 + (math.nan,))
        stats = self.loop_stats
        cost = stats.cost_s.last * 1e6 if stats is not None else math.nan
        overruns = stats.overruns if stats is not None else 0
        port, stbd, tau_x, tau_z, saturated = self._output
        diag = self._diagnostics
        self.log.write((now, float(self.mode), float(self.armed), float(self.monitor.bits),
                        *true6, *est7, self.u_d_m_s, self.psi_d_rad, port, stbd, tau_x, tau_z,
                        float(saturated), cost, float(overruns),
                        *[diag.get(k, math.nan) for k in self._diag_names]))


def _latest_valid(samples: list[ImuSample]) -> ImuSample | None:
    """The newest sample whose ``valid`` holds, or None."""
    for sample in reversed(samples):
        if sample.valid:
            return sample
    return None


def _is_lat_lon(lat_deg: float, lon_deg: float) -> bool:
    return (math.isfinite(lat_deg) and math.isfinite(lon_deg)
            and -90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 180.0)


def _finite_estimate(e: Estimate) -> bool:
    return all(map(math.isfinite, (e.north_m, e.east_m, e.psi_rad, e.u_m_s, e.v_m_s, e.r_rad_s)))


def log_fields(controller: Controller) -> tuple[str, ...]:
    """Control-log columns: the fixed ones plus the controller's diagnostics (adaptive estimates).

    The diagnostic names are found by one probe step of the controller, which is then reset.
    """
    probe = controller.update(ControlInput(0.0, 0.02, 0.5, 0.0, 0.0, 0.0, 0.5, 0.0))
    controller.reset()
    return LOG_FIELDS + tuple(f"diag_{name}" for name in probe.diagnostics)

