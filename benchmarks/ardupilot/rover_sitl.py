"""ArduPilot Rover's SITL flying our plant: the process, its JSON physics and a ground station.

One thread drives everything: a ``trials.physics_server.PhysicsServer`` (our plant) answers
ardurover's servo datagrams, and a pymavlink ground station on another UDP port reads its
telemetry and sends commands.  The loop (``pump``) waits on both sockets and answers the
physics first; ardurover blocks for each physics reply (lockstep), so while a MAVLink message
is handled no time passes for either side, and every message is stamped with the plant time
at which it arrived (``Rover.t_s``).

The binary is given (``--ardurover PATH`` / ``USV_ARDUROVER``); ArduPilot's own SITL defaults
``rover.parm`` are taken from its directory, then the parameter files given, then the
harness's own (``HARNESS``: telemetry rates and the SITL sensor settings of the run, written
into the scratch directory).  ardurover runs in a scratch directory in its own process group,
on free ports (never the ground-station ports 14550/14540), and is stopped by its PID: SIGTERM,
then SIGKILL after ``STOP_GRACE_S``.  In lockstep ardurover sits in its wait for the next physics
reply, resending its servos, and does not act on SIGTERM until a reply comes; once the harness
has stopped answering none will, and nothing of its scratch directory is kept.

ardurover reads its MAVLink port on a timer of wall time, while its clock runs as fast as the
physics answers (hundreds of times real time): a message sent to it could wait a long stretch of
its clock before it is read (a mission item after its request has been resent).  So after each
message it is sent, the loop waits ``SEND_SETTLE_S`` of wall time before the next physics reply
(ardurover blocked meanwhile, its clock stopped), and it reads the message at once.
"""
from __future__ import annotations

import math
import os
import select
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink import mavutil

from autopilot.navigation.items import MissionItem

ML = mavutil.mavlink
RESERVED_PORTS = (14550, 14540)         # a developer's ground station listens there
GCS_SYSID = 255                          # ArduPilot's default MAV_GCS_SYSID (RC override, commands)

# Rover's custom mode numbers (Rover/mode.h)
MANUAL, ACRO, STEERING, HOLD, LOITER, AUTO, RTL, GUIDED = 0, 1, 3, 4, 5, 10, 11, 15
MODE_NAMES = {MANUAL: "MANUAL", ACRO: "ACRO", STEERING: "STEERING", HOLD: "HOLD", LOITER: "LOITER",
              AUTO: "AUTO", RTL: "RTL", GUIDED: "GUIDED"}

# Telemetry the harness reads (stream rates of serial 0, Hz), and PID_TUNING of the axes asked for
SEND_SETTLE_S = 0.002           # wall time after each message sent (module docstring)
STOP_GRACE_S = 0.5              # wall time SIGTERM is given before SIGKILL (module docstring)
HARNESS = {"MAV1_EXT_STAT": 10, "MAV1_EXTRA1": 10, "MAV1_POSITION": 10, "MAV1_RAW_CTRL": 10,
           "MAV1_RC_CHAN": 2, "MAV1_RAW_SENS": 25, "MAV1_EXTRA2": 10, "MAV1_EXTRA3": 2, "MAV1_PARAMS": 50}


class RoverError(RuntimeError):
    """ardurover did not do what the harness waited for (with what it said last)."""


def free_udp_port() -> int:
    """A free UDP port on 127.0.0.1 (never one of RESERVED_PORTS)."""
    while True:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        if port not in RESERVED_PORTS:
            return port


def rover_defaults(binary: str | os.PathLike) -> Path:
    """ArduPilot's SITL Rover defaults next to the binary; ValueError naming what is missing."""
    b = Path(binary)
    if not (b.is_file() and os.access(b, os.X_OK)):
        raise ValueError(f"{binary}: not an executable file (an ArduPilot Rover SITL binary, ardurover)")
    defaults = b.parent / "rover.parm"
    if not defaults.is_file():
        raise ValueError(f"no rover.parm (ArduPilot's SITL Rover defaults) next to {binary}")
    return defaults


def write_parm(path: Path, params: dict[str, float], header: str = "") -> Path:
    lines = [f"# {line}" for line in header.splitlines()] + [f"{k} {v:g}" for k, v in params.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def read_parm(path: str | os.PathLike) -> dict[str, float]:
    """NAME VALUE lines of an ArduPilot parameter file (comments and blanks skipped)."""
    out = {}
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, value = line.replace(",", " ").split()[:2]
            out[name] = float(value)
    return out


@dataclass
class Telemetry:
    """What the ground station heard, each stamped with the plant time of its arrival."""

    texts: list[tuple[float, str]] = field(default_factory=list)
    reached: list[tuple[float, int]] = field(default_factory=list)    # MISSION_ITEM_REACHED
    current: list[tuple[float, int]] = field(default_factory=list)    # MISSION_CURRENT changes
    modes: list[tuple[float, int]] = field(default_factory=list)      # HEARTBEAT custom_mode changes
    pid: list[tuple[float, int, float, float]] = field(default_factory=list)  # axis, desired, achieved
    nav: list[tuple[float, float, float]] = field(default_factory=list)  # nav_bearing, xtrack_error
    servo: list[tuple[float, int, int]] = field(default_factory=list)  # SERVO_OUTPUT_RAW 1 and 3
    imu: list[tuple[float, float, float]] = field(default_factory=list)   # gz rad/s, ay m/s^2
    hud: list[tuple[float, float, float]] = field(default_factory=list)   # groundspeed, throttle %
    positions: list[tuple[float, int, int]] = field(default_factory=list)  # its estimate: lat, lon 1e-7 deg


class Rover:
    """ardurover with its physics and ground station (module docstring).  A context manager."""

    def __init__(self, binary: str, server, parm_files: list[str | os.PathLike],
                 params: dict[str, float] | None = None, speedup: float = 100.0,
                 workdir: str | None = None, log_messages: bool = False) -> None:
        self.server = server
        self._tmp = None if workdir else tempfile.TemporaryDirectory(prefix="ardurover-")
        self.dir = Path(workdir or self._tmp.name)
        self.dir.mkdir(parents=True, exist_ok=True)
        harness = write_parm(self.dir / "harness.parm", {**HARNESS, **(params or {})},
                             "written by the peer benchmark: telemetry rates and this run's settings")
        defaults = [rover_defaults(binary).resolve(), *(Path(f).resolve() for f in parm_files), harness.resolve()]
        self.params_given: dict[str, float] = {}
        for f in defaults:
            self.params_given.update(read_parm(f))
        mav_port = free_udp_port()
        self.mav = mavutil.mavlink_connection(f"udpin:127.0.0.1:{mav_port}", source_system=GCS_SYSID,
                                              source_component=190)
        self.cmd = [str(binary), "--model", "JSON:127.0.0.1", "--sim-port-out", str(server.address[1]),
                    "--sim-port-in", str(free_udp_port()), "--defaults", ",".join(map(str, defaults)),
                    "--serial0", f"udpclient:127.0.0.1:{mav_port}", "--serial1", "none:1",
                    "--serial2", "none:2", "--rc-in-port", str(free_udp_port()),
                    "--irlock-port", str(free_udp_port()), "-w", "--speedup", f"{speedup:g}",
                    "--home", server.home_arg()]
        self._log = open(self.dir / "ardurover.log", "w")
        self.proc = subprocess.Popen(self.cmd, cwd=self.dir, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)          # its own process group
        self.tm = Telemetry()
        self.log_messages = log_messages
        self.mode: int | None = None
        self.armed = False
        self.params: dict[str, float] = {}
        self.acks: list = []
        self.version = None
        self._mission_seq: int | None = None
        self._mission_requests: list = []
        self._mission_ack: int | None = None
        self.position_ne: tuple[float, float] | None = None      # its estimate, from GLOBAL_POSITION_INT

    # --------------------------------------------------------------------- lifetime
    def __enter__(self) -> Rover:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=STOP_GRACE_S)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
            except ProcessLookupError:
                pass
        self.mav.close()
        self._log.close()
        if self._tmp is not None:
            self._tmp.cleanup()

    @property
    def t_s(self) -> float:
        """Plant time now (s; 0 while moored): the stamp of what is heard."""
        return self.server.t_s

    @property
    def clock_s(self) -> float:
        """ardurover's clock now (s, from its first physics reply; runs while moored too)."""
        return self.server.t_s + self.server.clock_offset_s

    def said(self, n: int = 8) -> list[str]:
        return [f"{t:.1f}: {text}" for t, text in self.tm.texts[-n:]]

    # --------------------------------------------------------------------- the loop
    def pump(self, until: Callable[[], bool] | None = None, clock_s: float | None = None,
             what: str = "", wall_s: float = 900.0) -> bool:
        """Serve the physics and read MAVLink until ``until()`` (True), ardurover's clock at
        ``clock_s`` (False; with ``what``: a RoverError), or ``wall_s`` (a guard: RoverError)."""
        sock, msock = self.server.sock, self.mav.port
        wall_end = time.monotonic() + wall_s
        while True:
            if until is not None and until():
                return True
            if clock_s is not None and self.clock_s >= clock_s:
                if what:
                    raise RoverError(f"{what}: not by its clock {clock_s:.0f} s; ArduPilot said {self.said()}")
                return False
            if time.monotonic() > wall_end:
                raise RoverError(f"{what or 'pump'}: not within {wall_s:.0f} s of wall time; "
                                 f"ArduPilot said {self.said()}")
            if self.proc.poll() is not None:
                raise RoverError(f"ardurover exited ({self.proc.returncode}); see {self.dir}/ardurover.log")
            ready, _, _ = select.select([sock, msock], [], [], 0.5)
            if sock in ready:
                try:
                    data, addr = sock.recvfrom(65536)
                except (ConnectionResetError, ConnectionRefusedError):
                    data = None
                if data:
                    reply = self.server.handle(data, addr)
                    if reply is not None:
                        sock.sendto(reply, addr)
            if msock in ready:
                while (msg := self.mav.recv_msg()) is not None:
                    self._on(msg)

    def settle(self) -> None:
        """After a message sent: let ardurover read it before its clock goes on."""
        time.sleep(SEND_SETTLE_S)

    def run_for(self, seconds: float) -> None:
        """Serve ``seconds`` of ardurover's clock."""
        self.pump(clock_s=self.clock_s + seconds)

    def _on(self, msg) -> None:
        kind = msg.get_type()
        t = self.t_s
        if kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.type != ML.MAV_TYPE_GCS:
            if msg.custom_mode != self.mode:
                self.mode = msg.custom_mode
                self.tm.modes.append((t, msg.custom_mode))
            self.armed = bool(msg.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "STATUSTEXT":
            self.tm.texts.append((t, msg.text))
            if self.log_messages:
                print(f"  ardupilot {t:7.1f}: {msg.text}", flush=True)
        elif kind == "MISSION_ITEM_REACHED":
            if not self.tm.reached or self.tm.reached[-1][1] != msg.seq:
                self.tm.reached.append((t, msg.seq))
        elif kind == "MISSION_CURRENT":
            if not self.tm.current or self.tm.current[-1][1] != msg.seq:
                self.tm.current.append((t, msg.seq))
        elif kind == "PID_TUNING":
            self.tm.pid.append((t, msg.axis, msg.desired, msg.achieved))
        elif kind == "NAV_CONTROLLER_OUTPUT":
            self.tm.nav.append((t, msg.nav_bearing, msg.xtrack_error))
        elif kind == "SERVO_OUTPUT_RAW":
            self.tm.servo.append((t, msg.servo1_raw, msg.servo3_raw))
        elif kind == "PARAM_VALUE":
            self.params[msg.param_id] = msg.param_value
        elif kind == "AUTOPILOT_VERSION":
            self.version = msg
        elif kind == "COMMAND_ACK":
            self.acks.append(msg)
        elif kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
            self._mission_requests.append(msg.seq)
        elif kind == "MISSION_ACK":
            self._mission_ack = msg.type
        elif kind == "GLOBAL_POSITION_INT":
            self.position_ne = (msg.lat, msg.lon)
            self.tm.positions.append((t, msg.lat, msg.lon))
        elif kind in ("RAW_IMU", "SCALED_IMU"):            # ArduPilot: gyro mrad/s, acceleration mG (body FRD)
            self.tm.imu.append((t, msg.zgyro * 1e-3, msg.yacc * 9.80665e-3))
        elif kind == "VFR_HUD":
            self.tm.hud.append((t, msg.groundspeed, msg.throttle))

    # --------------------------------------------------------------------- commands
    def boot(self, budget_s: float = 120.0) -> None:
        """Wait for "ArduPilot Ready" (its clock, s)."""
        self.pump(lambda: any("ArduPilot Ready" in text for _, text in self.tm.texts),
                  clock_s=self.clock_s + budget_s, what="ArduPilot Ready", wall_s=300.0)

    def command(self, command: int, *params: float, wall_s: float = 30.0) -> int:
        """COMMAND_LONG; the result of its COMMAND_ACK."""
        self.acks.clear()
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.mav.command_long_send(1, 1, command, 0, *p)
        self.settle()
        self.pump(lambda: any(a.command == command for a in self.acks), what=f"COMMAND_ACK of {command}",
                  wall_s=wall_s)
        return next(a.result for a in self.acks if a.command == command)

    def firmware(self) -> str:
        """Its version and git commit (AUTOPILOT_VERSION), e.g. "4.7.0-dev (git 90700977)"."""
        self.version = None
        self.command(ML.MAV_CMD_REQUEST_MESSAGE, 148)
        self.pump(lambda: self.version is not None, what="AUTOPILOT_VERSION", wall_s=30.0)
        v = self.version.flight_sw_version
        kind = {0: "-dev", 64: "-alpha", 128: "-beta", 192: "-rc", 255: ""}.get(v & 0xFF, "")
        git = bytes(self.version.flight_custom_version).split(b"\0")[0].decode(errors="replace")
        return f"{v >> 24}.{(v >> 16) & 0xFF}.{(v >> 8) & 0xFF}{kind} (git {git})"

    def set_param(self, name: str, value: float) -> None:
        """PARAM_SET, confirmed by its PARAM_VALUE."""
        self.params.pop(name, None)
        self.mav.mav.param_set_send(1, 1, name.encode(), float(value), ML.MAV_PARAM_TYPE_REAL32)
        self.settle()
        self.pump(lambda: name in self.params and math.isclose(self.params[name], value, rel_tol=1e-6,
                                                              abs_tol=1e-6),
                  what=f"PARAM_VALUE of {name}", wall_s=30.0)

    def get_param(self, name: str) -> float:
        self.params.pop(name, None)
        self.mav.mav.param_request_read_send(1, 1, name.encode(), -1)
        self.settle()
        self.pump(lambda: name in self.params, what=f"PARAM_VALUE of {name}", wall_s=30.0)
        return self.params[name]

    def set_mode(self, mode: int, budget_s: float = 120.0) -> None:
        """Ask for a mode until the HEARTBEAT shows it (AUTO is refused until the EKF has a
        position), for at most ``budget_s`` of its clock."""
        deadline = self.clock_s + budget_s
        while self.mode != mode:
            if self.clock_s > deadline:
                raise RoverError(f"mode {MODE_NAMES.get(mode, mode)} refused; ArduPilot said {self.said()}")
            self.mav.mav.set_mode_send(1, ML.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
            self.settle()
            self.pump(lambda: self.mode == mode, clock_s=self.clock_s + 1.0, wall_s=60.0)

    def arm(self, budget_s: float = 300.0) -> None:
        """Arm, retried while refused (IMU settling, EKF aligning), for at most ``budget_s``."""
        deadline = self.clock_s + budget_s
        while self.clock_s < deadline:
            if self.command(ML.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) == ML.MAV_RESULT_ACCEPTED:
                self.pump(lambda: self.armed, what="HEARTBEAT armed", wall_s=60.0)
                return
            self.run_for(0.5)
        raise RoverError(f"never armed; ArduPilot said {self.said()}")

    def disarm(self) -> None:
        self.command(ML.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 21196.0)       # forced
        self.pump(lambda: not self.armed, what="disarmed", wall_s=60.0)

    def wait_navigation(self, budget_s: float = 300.0, failsafe_s: float = 10.0) -> None:
        """Until its EKF uses the GPS ("AHRS: EKF3 active") and its EKF failsafe of the boot
        has cleared (for at most ``failsafe_s`` more): AUTO, LOITER and RTL accepted."""
        self.pump(lambda: any("AHRS: EKF3 active" in text for _, text in self.tm.texts),
                  clock_s=self.clock_s + budget_s, what="EKF3 active (using GPS)", wall_s=300.0)
        self.pump(lambda: any("EKF failsafe cleared" in text for _, text in self.tm.texts),
                  clock_s=self.clock_s + failsafe_s, wall_s=60.0)

    def ready(self) -> None:
        """Booted, armed and navigating (the plant still moored, if it is)."""
        self.boot()
        self.arm()
        self.wait_navigation()

    def rc_override(self, steering_us: int = 0, throttle_us: int = 0, ch7_us: int = 0) -> None:
        """RC_CHANNELS_OVERRIDE of channel 1 (steering), 3 (throttle) and 7 (an auxiliary
        switch); 0 releases a channel."""
        self.mav.mav.rc_channels_override_send(1, 1, steering_us, 0, throttle_us, 0, 0, 0, ch7_us, 0)
        self.settle()

    def drive(self, seconds: float, steering: float = 0.0, throttle: float = 0.0, ch7_us: int = 0,
              every_s: float = 0.25) -> None:
        """Hold the sticks for ``seconds`` of its clock: ``steering`` -1..1 (right positive),
        ``throttle`` -1..1 (RC1/RC3 1000..2000 us about 1500), as a pilot would."""
        end = self.clock_s + seconds
        while self.clock_s < end - 1e-9:
            self.rc_override(int(round(1500 + 500 * steering)), int(round(1500 + 500 * throttle)), ch7_us)
            self.pump(clock_s=min(end, self.clock_s + every_s), wall_s=60.0)

    def message_rate(self, message_id: int, hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: ``message_id`` at ``hz``."""
        self.command(ML.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, 1e6 / hz)

    def upload(self, items: list[MissionItem]) -> None:
        """The MAVLink mission protocol: MISSION_COUNT, MISSION_REQUEST(_INT), MISSION_ITEM_INT,
        MISSION_ACK (items as our trials build them: item 0 home).  A request repeated before
        ardurover has read the answer (see the module docstring) is not answered twice, and
        the INVALID_SEQUENCE it sends for a late duplicate is not the transaction's end."""
        self._mission_requests.clear()
        self._mission_ack = None
        mav = self.mav.mav
        mav.mission_count_send(1, 1, len(items), ML.MAV_MISSION_TYPE_MISSION)
        self.settle()
        answered: dict[int, float] = {}           # seq -> wall time of the answer
        while True:
            self.pump(lambda: bool(self._mission_requests) or self._mission_ack is not None,
                      what="MISSION_REQUEST", wall_s=60.0)
            if self._mission_ack is not None and self._mission_ack != ML.MAV_MISSION_INVALID_SEQUENCE:
                break
            self._mission_ack = None
            while self._mission_requests:
                seq = self._mission_requests.pop(0)
                if seq in answered and time.monotonic() - answered[seq] < 1.0:
                    continue
                i = items[seq]
                mav.mission_item_int_send(1, 1, seq, i.frame, i.command, 0, i.autocontinue, i.param1,
                                          i.param2, i.param3, i.param4, i.x, i.y, i.z,
                                          ML.MAV_MISSION_TYPE_MISSION)
                answered[seq] = time.monotonic()
                self.settle()
        if self._mission_ack != ML.MAV_MISSION_ACCEPTED:
            raise RoverError(f"mission refused (MISSION_ACK {self._mission_ack}); ArduPilot said {self.said()}")
