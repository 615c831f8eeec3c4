"""``usv-sitl``: the autopilot on the simulated vehicle (byte-level sensors), no arguments needed.

Runs in real time by default (the simulated clock paced against the wall clock),
``--speedup N`` times faster, or ``--fast`` (as fast as the computer can).  The vehicle
starts at rest, disarmed, in HOLD, with the RC transmitter's switch at AUTO.  A ground station
(MAVLink: missions, fences and rally points uploaded, AUTO, RTL, LOITER, GUIDED) flies it, or
the command line: ``--arm --mode guided --speed 1.0 --heading 150`` holds a speed and heading,
``--mission FILE --arm --mode auto`` flies a mission file (QGC WPL 110 ``.waypoints`` or a
QGroundControl ``.plan``, its fence and rally points included; AUTO is the mission and is
refused without one), ``--mode rtl`` / ``--mode loiter`` return home / keep station.
``--physics json:HOST:PORT``: the plant is an external physics speaking ArduPilot's SITL JSON
protocol (``usv-sim physics``, Gazebo; docs/external-physics.md), the sensors the same.
``--battery`` models the two battery banks (``--battery-capacity AH`` per bank, ``--battery-soc``
their charge at the start): the simulated Maestro's analog inputs read them, BATT_MONITOR and
BATT2_MONITOR are set to 4 and BATT_CAPACITY / BATT2_CAPACITY to the simulated capacity at the
start, and the battery failsafes and the thrust scaling act (docs/battery.md).

MAVLink endpoints: ``--mavlink`` options if any (``--no-mavlink``: none), else the
``--config`` file's ``[mavlink].endpoints`` if it sets them, else ``DEFAULT_ENDPOINTS``
(udpout to 127.0.0.1:14550 and :14540, where QGroundControl / MAVProxy and MAVSDK listen).

Parameters set while it runs (a ground station's PARAM_SET) are kept in the SITL's own state
file, ``STATE_FILE`` in ``--state-dir`` (default :func:`default_state_dir`), as ArduPilot's
SITL keeps its eeprom.bin, and loaded at the next start over the defaults and the config
file's ``[params].values``; ``--wipe`` (``-w``) starts from those again.  The config's
``[params].file`` (the vehicle's own) is never read nor written by the SITL.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import signal
import sys
import time
import tomllib
from typing import Sequence

from apps.sitl_estimator import simulator_estimator
from apps.stack import Stack, build_stack
from ground import link as ground_link
from ground import mission_file
from autopilot.config import AutopilotConfig, ControlConfig, LogConfig, load_config
from autopilot.errors import ConfigError
from autopilot.modes import MODE_CLASSES, ModeNumber
from hal.interfaces import Clock
from hal.realtime import MonotonicClock
from hal.remote_physics import JsonPhysics, PhysicsLinkError, parse_physics
from hal.sitl import SitlHal
from hal.sitl_sensors import FAULT_KINDS, Fault
from sim.battery import PowerSpec
from sim.environment import TRIALS_CURRENT, TRIALS_WIND, Environment
from sim.simulator import Simulator

ARM_RETRY_S = 0.5
FEEDBACKS = ("estimate", "truth")    # what navigation and control fly on (truth: debugging)
ARM_GIVE_UP_S = 30.0
STATE_FILE = "params.parm"      # in the state directory: the parameters set in SITL


def default_state_dir() -> str:
    """Per user, as XDG asks of state that outlives a run: ``$XDG_STATE_HOME/usv-sitl``
    (default ``~/.local/state/usv-sitl``).  Not the working directory: the SITL is one simulated
    vehicle whichever directory it is started from, and a repository checkout stays clean."""
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return os.path.join(base, "usv-sitl")


class PacedClock(Clock):
    """The simulated clock, held back so simulated time runs at most ``speedup`` x the wall clock.

    The pace starts at the first ``sleep_until`` (the loop's first tick), so simulated time
    since then is never ahead of the wall clock.  A tick that starts late on the wall clock (the
    one before it overran) does not catch up: the pace's origin moves by the lateness
    (``slip_s``), so the simulated clock runs slower and every tick still advances it by one
    control period -- a simulated plant can wait for its controller, a real one cannot (the
    vehicle's ``MonotonicClock`` and ``FixedRateLoop`` skip deadlines instead).
    ``achieved_speedup()`` is the simulated time per wall second since the pace started.
    ``lateness_s`` (if a list) receives, per wake-up, how late it came on the wall clock.
    """

    def __init__(self, sim_clock: Clock, speedup: float, lateness_s: list | None = None) -> None:
        self.sim_clock = sim_clock
        self.speedup = speedup
        self.wall = MonotonicClock()
        self.lateness_s = lateness_s
        self.slip_s = 0.0                 # wall seconds given up to late ticks
        self._t0_sim = sim_clock.now()
        self._t0_wall: float | None = None
        self._start = (0.0, 0.0)          # (sim, wall) when the pace started

    realtime = True

    def now(self) -> float:
        return self.sim_clock.now()

    def wall_late_s(self, t_s: float) -> float:
        if self._t0_wall is None:
            return 0.0
        return self.wall.now() - (self._t0_wall + (t_s - self._t0_sim) / self.speedup)

    def achieved_speedup(self) -> float:
        """Simulated seconds per wall second since the pace started (nan before)."""
        if self._t0_wall is None:
            return math.nan
        wall_s = self.wall.now() - self._start[1]
        return (self.sim_clock.now() - self._start[0]) / wall_s if wall_s > 0.0 else math.nan

    def sleep_until(self, t_s: float) -> None:
        if self._t0_wall is None:
            self._t0_sim, self._t0_wall = self.sim_clock.now(), self.wall.now()
            self._start = (self._t0_sim, self._t0_wall)
        self.sim_clock.sleep_until(t_s)
        wall_due = self._t0_wall + (t_s - self._t0_sim) / self.speedup
        late = self.wall.now() - wall_due
        if late > 0.0:                    # late already: slow the simulated clock, never burst
            self._t0_wall += late
            self.slip_s += late
        else:
            self.wall.sleep_until(wall_due)
            late = self.wall.now() - wall_due
        if self.lateness_s is not None:
            self.lateness_s.append(late)


def build_sitl_stack(config: AutopilotConfig | None = None, *, seed: int = 0,
                     condition: str = "lightship", env: Environment | None = None,
                     u0_m_s: float = 0.0, psi0_rad: float = 0.0, faults: Sequence[Fault | str] = (),
                     transport: str = "pipe", feedback: str = "estimate",
                     speedup: float | None = None,
                     lateness_s: list | None = None,
                     simulator: Simulator | None = None, nmea_gps: bool = False,
                     record_dir: str | None = None,
                     physics: str | None = None,
                     power: PowerSpec | None = None) -> tuple[Stack, SitlHal]:
    """The full autopilot stack on a SitlHal; ``speedup`` None = lockstep, as fast as possible.

    ``condition`` is the simulated vehicle's true displacement; the controller is tuned to
    ``config.vehicle.condition`` (lightship) and is told nothing else.  A ready
    ``simulator`` (the scenarios build theirs) replaces condition/env/u0/psi0.
    ``nmea_gps`` adds the stand-alone NMEA GPS; ``record_dir`` records the sensors' bytes.
    ``physics`` ("json:HOST:PORT"): the plant is that external JSON physics
    (``hal.remote_physics``; it owns condition/env/u0/psi0; PhysicsLinkError if it never answers).
    ``power``: the battery banks modelled (``simulator``: its own); with packs the battery
    monitor parameters are those of the simulated boat (``battery_values``).
    """
    config = config or AutopilotConfig(log=LogConfig(enabled=False))
    release = (config.aux.release_servo - 1, config.aux.release_pulse_us)
    remote = JsonPhysics(*parse_physics(physics), release=release) if physics else None
    sim = remote or simulator or Simulator(condition=condition, env=env, seed=seed, u0_m_s=u0_m_s,
                                           psi0_rad=psi0_rad, power=power)
    sitl = SitlHal(sim, seed=seed, transport=transport, faults=list(faults), nmea_gps=nmea_gps,
                   record_dir=record_dir, release=release)
    hal = sitl.bundle
    if speedup is not None:
        hal = dataclasses.replace(hal, clock=PacedClock(hal.clock, speedup, lateness_s))
    if feedback not in FEEDBACKS:
        raise ConfigError(f"feedback {feedback!r}: one of {', '.join(FEEDBACKS)}")
    estimator = simulator_estimator(None, hal.clock.now(), config.estimation.origin_deg,
                                    sitl, feedback == "truth")
    stack = build_stack(config, hal, estimator=estimator, cost_timer=time.perf_counter)
    if sim.power is not None:       # the simulated boat's monitor and packs
        stack.params.set_many(battery_values(sim.power.spec))
    stack.on_close(sitl.close)
    if remote is not None:
        stack.on_close(remote.close)          # jets off at the physics, its socket closed
    return stack, sitl


def battery_values(spec: PowerSpec) -> dict[str, float]:
    """The parameters of a simulated boat whose packs are modelled: both banks monitored on the
    Maestro's analog inputs (voltage and current), their capacity the simulated one, the thrust
    scaling's reference the voltage at which the simulated jets give the vessel file's thrust."""
    capacity_mah = float(round(spec.capacity_Ah * 1000.0))
    return {"BATT_MONITOR": 4, "BATT2_MONITOR": 4, "BATT_CAPACITY": capacity_mah,
            "BATT2_CAPACITY": capacity_mah, "MOT_BAT_VOLT_REF": spec.reference_v}


def power_spec(capacity_Ah: float | None, soc: float | None) -> PowerSpec:
    """The simulated banks: ``capacity_Ah`` per bank (None: the default packs'), both at
    state of charge ``soc`` at the start (None: full)."""
    spec = PowerSpec()
    if capacity_Ah is not None:
        spec = dataclasses.replace(spec, pack_capacity_Ah=capacity_Ah / spec.packs_in_parallel)
    if soc is not None:
        spec = dataclasses.replace(spec, soc0=(soc, soc))
    return spec


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="usv-sitl", description=__doc__.splitlines()[0])
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--speedup", type=float, default=1.0, metavar="N",
                      help="simulated seconds per wall second (default 1: real time)")
    pace.add_argument("--fast", action="store_true", help="as fast as possible (lockstep)")
    parser.add_argument("--duration", type=float, default=math.inf, metavar="S",
                        help="stop after S simulated seconds (default: run until Ctrl-C)")
    parser.add_argument("--config", help='configuration file (its [sensors] are ignored: "sitl"; '
                        'its [params].file too: the SITL keeps its own, see --state-dir)')
    parser.add_argument("--controller", help="controller name (see usv-sim list)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated sensors and environment")
    parser.add_argument("--condition", choices=("slick", "lightship", "full"),
                        help="true displacement of the simulated vehicle (default lightship)")
    parser.add_argument("--calm", action="store_true", help="no wind and no current")
    parser.add_argument("--physics", metavar="json:HOST:PORT",
                        help="the plant is an external physics speaking ArduPilot's JSON protocol "
                             "(e.g. usv-sim physics, Gazebo); it owns condition, wind and current")
    parser.add_argument("--transport", choices=("pipe", "pty"), default="pipe",
                        help="sensor byte links: in-process pipes or pseudo-terminals")
    parser.add_argument("--fault", action="append", default=[], metavar="KIND@T[:DURATION_S]",
                        help=f"inject a fault ({', '.join(FAULT_KINDS)}; see hal/sitl_sensors.py)")
    parser.add_argument("--battery", action="store_true",
                        help="model the two battery banks (their monitor, failsafes, thrust scaling)")
    parser.add_argument("--battery-capacity", type=float, metavar="AH",
                        help="capacity of each bank, Ah (implies --battery; default 8 x 5 Ah)")
    parser.add_argument("--battery-soc", type=float, metavar="FRACTION",
                        help="the banks' state of charge at the start, 0..1 (implies --battery; "
                             "default 1)")
    parser.add_argument("--no-voltage-scaling", action="store_true",
                        help="no thrust scaling by the pack voltage (MOT_BAT_VOLT_MAX 0)")
    parser.add_argument("--nmea-gps", action="store_true",
                        help="add the stand-alone NMEA GPS (RMC, VTG, GGA at 4 Hz)")
    parser.add_argument("--record-sensors", metavar="DIR",
                        help="write the bytes every simulated sensor sends to DIR/<link>.log")
    parser.add_argument("--log-dir", help="write the control log here")
    parser.add_argument("--mission", metavar="FILE", help="upload this mission file (QGC WPL 110 "
                        ".waypoints / .plan: mission, fence, rally points) before arming")
    parser.add_argument("--arm", action="store_true", help="arm once the pre-arm checks pass")
    parser.add_argument("--mode", choices=[m.name.lower() for m in ModeNumber], help="mode after arming")
    parser.add_argument("--speed", type=float, metavar="M_S", help="speed setpoint")
    parser.add_argument("--heading", type=float, metavar="DEG", help="heading setpoint")
    parser.add_argument("--mavlink", action="append", metavar="ENDPOINT",
                        help="MAVLink endpoint (repeatable), e.g. udpin:0.0.0.0:14551; replaces "
                             "the --config file's [mavlink].endpoints; without either: "
                             "udpout:127.0.0.1:14550 and udpout:127.0.0.1:14540")
    parser.add_argument("--no-mavlink", action="store_true", help="no MAVLink link")
    parser.add_argument("--state-dir", metavar="DIR", default=None,
                        help=f"keep the parameters set in SITL in DIR/{STATE_FILE} "
                             "(default: $XDG_STATE_HOME/usv-sitl, i.e. ~/.local/state/usv-sitl)")
    parser.add_argument("-w", "--wipe", action="store_true",
                        help="start from the default parameters (deletes the state file)")
    parser.add_argument("--status-every", type=float, default=5.0, metavar="S",
                        help="print a status line every S simulated seconds (0: never)")
    return parser


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = make_parser()
    args = parser.parse_args(argv)
    if not (args.speedup > 0 and math.isfinite(args.speedup)):
        parser.error(f"--speedup {args.speedup}: must be a positive number")
    if not args.duration > 0:
        parser.error(f"--duration {args.duration}: must be positive")
    if args.battery_capacity is not None and not (0.01 <= args.battery_capacity <= 10000.0):
        parser.error(f"--battery-capacity {args.battery_capacity:g}: outside 0.01..10000 Ah")
    if args.battery_soc is not None and not (0.0 <= args.battery_soc <= 1.0):
        parser.error(f"--battery-soc {args.battery_soc:g}: outside 0..1")
    args.battery = args.battery or args.battery_capacity is not None or args.battery_soc is not None
    if args.battery and args.physics is not None:
        parser.error("--battery: the external physics (--physics) models no packs")
    if args.physics is not None:
        try:
            parse_physics(args.physics)
        except ValueError as exc:
            parser.error(str(exc))
        if args.calm or args.condition:
            parser.error("--calm/--condition: the external physics (--physics) owns the plant; "
                         "give them to it (usv-sim physics --calm ...)")
    return args


def state_file(args: argparse.Namespace) -> str:
    return os.path.join(args.state_dir or default_state_dir(), STATE_FILE)


def sitl_config(args: argparse.Namespace) -> AutopilotConfig:
    """The configuration the SITL runs: the file's (if any) with the command line's changes,
    and the parameters persisted in the state file instead of the file's ``[params].file``."""
    config = load_config(args.config) if args.config else AutopilotConfig(log=LogConfig(enabled=False))
    config = dataclasses.replace(config, params=dataclasses.replace(config.params, file=state_file(args)))
    if args.controller:
        config = dataclasses.replace(config, control=ControlConfig(args.controller, {}))
    if args.log_dir:
        config = dataclasses.replace(config, log=dataclasses.replace(config.log, enabled=True,
                                                                     dir=args.log_dir))
    return dataclasses.replace(config, sensors=dataclasses.replace(config.sensors, sitl=True))


def mavlink_endpoints(args: argparse.Namespace) -> list[str] | None:
    """``--mavlink`` if given, None for the config file's ``[mavlink].endpoints`` if it sets
    them, else the defaults (module docstring)."""
    if args.mavlink:
        return list(args.mavlink)
    if args.config:
        with open(args.config, "rb") as f:         # load_config has validated it already
            if "endpoints" in tomllib.load(f).get("mavlink", {}):
                return None
    return list(ground_link.DEFAULT_ENDPOINTS)


def prepare_state(args: argparse.Namespace) -> str:
    """Make the state directory; with ``--wipe`` delete the state file.  The error text, or ""."""
    path = state_file(args)
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        if args.wipe and os.path.exists(path):
            os.remove(path)
    except OSError as exc:
        return f"--state-dir {os.path.dirname(path)}: {exc.strerror}"
    return ""


def upload_plan(stack: Stack, path: str) -> str:
    """Upload a mission file's fence, rally points and mission; the error text, or ""."""
    try:
        plan = mission_file.load(path)
    except mission_file.MissionFileError as exc:
        return f"--mission {path}: {exc}"
    ap = stack.autopilot
    for name, items, upload in (("fence", plan.fence, ap.nav.upload_fence),
                                ("rally points", plan.rally, ap.nav.upload_rally),
                                ("mission", plan.mission, ap.upload_mission)):
        if items:
            ok, reason = upload(items)
            if not ok:
                return f"--mission {path}: {name} refused: {reason}"
    return ""


class Operator:
    """The command-line operator: arms when it can, then selects the mode and setpoints."""

    def __init__(self, stack: Stack, args: argparse.Namespace) -> None:
        self.stack, self.args = stack, args
        self.done = not args.arm

    def step(self) -> None:
        ap, args = self.stack.autopilot, self.args
        if self.done or ap.status.t_s < ARM_RETRY_S:
            return
        accepted, reason = ap.arm()
        if not accepted:
            if ap.status.t_s > ARM_GIVE_UP_S:
                print(f"usv-sitl: cannot arm: {reason}", file=sys.stderr)
                self.done = True
            return
        if args.mode:
            ok, why = ap.set_mode(ModeNumber[args.mode.upper()])
            if not ok:
                print(f"usv-sitl: mode {args.mode}: {why}", file=sys.stderr)
        for given, command in ((args.speed, ap.set_speed), (args.heading, ap.set_heading)):
            if given is not None:          # setpoints after the mode that takes them (GUIDED)
                ok, why = command(given if command == ap.set_speed else math.radians(given))
                if not ok:
                    print(f"usv-sitl: {why}", file=sys.stderr)
        self.done = True


def pace_text(stack: Stack) -> str:
    """The speedup achieved so far against the one asked for (paced runs), e.g. ``9.6x/10x``."""
    clock = stack.hal.clock
    if not isinstance(clock, PacedClock):
        return "fast"
    return f"{clock.achieved_speedup():.1f}x/{clock.speedup:g}x"


def status_line(stack: Stack, truth) -> str:
    """One line of state; ``loop=`` is the median/p99 tick cost over the last 4096 ticks,
    ``pace=`` the speedup achieved since the start against the one asked for."""
    s = stack.autopilot.status
    cost = stack.loop.stats.cost_s
    return (f"t={s.t_s:7.1f}s {s.mode.name:6} {'ARMED' if s.armed else 'disarmed':8} "
            f"u={truth.u_m_s:5.2f}m/s psi={math.degrees(truth.psi_rad) % 360:6.1f}deg "
            f"jets={s.motor_port:4.2f}/{s.motor_stbd:4.2f} "
            f"failsafes={','.join(s.failsafes) or '-'} "
            + "".join(f"batt{b.bank}={b.voltage_v:5.2f}V/{b.remaining_pct}% " for b in s.batteries) +
            f"loop={cost.percentile(50) * 1e6:.0f}/{cost.percentile(99) * 1e6:.0f}us "
            f"pace={pace_text(stack)}")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    env = None if args.calm else Environment(wind=TRIALS_WIND, current=TRIALS_CURRENT)
    try:
        config = sitl_config(args)
        endpoints = mavlink_endpoints(args)
    except (ConfigError, ValueError) as exc:
        print(f"usv-sitl: {exc}", file=sys.stderr)
        return 2
    error = prepare_state(args)
    if error:
        print(f"usv-sitl: {error}", file=sys.stderr)
        return 2
    try:
        stack, sitl = build_sitl_stack(
            config, seed=args.seed, condition=args.condition or "lightship", env=env,
            faults=args.fault, transport=args.transport,
            speedup=None if args.fast else args.speedup, nmea_gps=args.nmea_gps,
            record_dir=args.record_sensors, physics=args.physics,
            power=power_spec(args.battery_capacity, args.battery_soc) if args.battery else None)
        if args.no_voltage_scaling:
            stack.params.set("MOT_BAT_VOLT_MAX", 0.0)
    except (ConfigError, ValueError, PhysicsLinkError) as exc:
        if "[params].file" in str(exc):           # the state file cannot be loaded
            print(f"usv-sitl: the state file {config.params.file} cannot be loaded: "
                  f"{str(exc).split('[params].file: ', 1)[-1]}; start from the default "
                  f"parameters with --wipe (-w), which deletes it", file=sys.stderr)
        else:
            print(f"usv-sitl: {exc}", file=sys.stderr)
        return 2
    if not args.no_mavlink:
        try:
            ground_link.attach(stack, endpoints)
        except (ConfigError, ValueError) as exc:
            stack.close()
            print(f"usv-sitl: {exc}", file=sys.stderr)
            return 2
    if args.mission:
        error = upload_plan(stack, args.mission)
        if error:
            stack.close()
            print(f"usv-sitl: {error}", file=sys.stderr)
            return 2
    operator = Operator(stack, args)
    stack.add_task(10.0, operator.step, "operator")
    if args.status_every > 0:
        stack.add_task(min(1.0 / args.status_every, stack.loop.rate_hz),
                       lambda: print(status_line(stack, sitl.truth), flush=True), "status")
    wall0 = time.perf_counter()
    status = 0

    def stop(_signum, _frame):          # Ctrl-C, SIGTERM: end after this tick (a flag the loop
        stack.loop.stop()               # reads, not an exception some library could swallow)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    try:
        stack.run(args.duration)
    except PhysicsLinkError as exc:       # the jets are off at the physics already
        print(f"usv-sitl: {exc}", file=sys.stderr)
        status = 1
    finally:
        stack.close()
    wall_s = time.perf_counter() - wall0
    t_s = stack.autopilot.status.t_s
    clock = stack.hal.clock
    pace = (f"{clock.speedup:g}x asked, {clock.slip_s:.2f} s wall given to late ticks"
            if isinstance(clock, PacedClock) else "as fast as possible")
    print(f"usv-sitl: {t_s:.1f} s simulated in {wall_s:.2f} s wall "
          f"({t_s / wall_s if wall_s > 0 else math.inf:.1f}x achieved, {pace}), "
          f"{stack.loop.stats.ticks} ticks, "
          f"{stack.loop.stats.overruns} overruns, {len(stack.autopilot.events)} events", flush=True)
    for event in stack.autopilot.events:
        print(f"  {event.t_s:8.2f} {event.kind:8} {event.detail}")
    return status


if __name__ == "__main__":
    sys.exit(main())
