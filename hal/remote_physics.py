"""An external physics behind the SITL: ArduPilot's JSON protocol (``hal.sim_json``) over UDP.

:class:`JsonPhysics` has the members ``hal.sitl.SitlHal`` steps and reads (``hal.sitl.Physics``,
those of ``sim.simulator.Simulator``), so the same byte-level sensor emulation and noise
models (XBus, NMEA, SBUS) feed the real drivers whether the plant is in process or any JSON
physics (``usv-sim physics``, Gazebo's ArduPilot plugin, ...): ``usv-sitl --physics
json:HOST:PORT``.

Lockstep, one exchange per physics step (``step``): the jet commands go out as PWM in a
servo datagram (16 channels, magic 18458; frame_rate = 1/dt, frame_count +1 per step), the
state line that comes back becomes the plant state x = [N, E, psi, u, v, r]
(``hal.sim_json.planar_motion``) and the time ``t_s`` = the reply's timestamp less the first
reply's (the physics' clock, from 0 here).  The first exchange happens on construction (so
the initial state is known; it steps the physics once at zero thrust).

* PWM: a jet command c > 0 is ``PulseLimits.pulse_us(c)`` (the Maestro's mapping, idle..max,
  rounded to the protocol's whole microseconds), c = 0 is the off pulse; port jet on
  SERVO1, starboard on SERVO3 (ArduPilot's skid-steering outputs, ``channels``); the
  payload release servo (``release``) holds its release pulse once ``change_payload`` is
  called (SitlHal does so when the autopilot opens the release); other channels are 0
  (ArduPilot sends 0 on channels it does not drive).
* Silence: the same datagram (same frame_count) is sent again every ``resend_s`` (ArduPilot
  resends after about 1 s); after ``timeout_s`` without an answer :class:`PhysicsLinkError`
  is raised, naming the address and what came back, after sending the off pulses to every
  jet (outputs safe).
* Replies: the first good reply after the datagram is its answer (replies still queued from
  earlier exchanges, answers to resends, are discarded first: ``stale_replies``); a
  malformed line is counted (``bad_replies``, ``last_error``) and skipped.  A reply whose
  timestamp repeats the last one is a step in which no time passed (the protocol allows
  it): ``step`` exchanges again until the physics' time advances, and raises
  PhysicsLinkError if it stays put for ``timeout_s``.  A timestamp earlier than the last one
  means the physics restarted (``physics_restarts``): as ArduPilot does, no time passes and
  the clock goes on from there.
"""
from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass

from hal.maestro import PulseLimits
from hal.sim_json import PhysicsState, SimJsonError, StateLines, pack_servo, parse_state, planar_motion
from hal.sitl import TrueState

SCHEME = "json"
DEFAULT_CHANNELS = (1, 3)          # ArduPilot servo numbers of the port and starboard jets


class PhysicsLinkError(ConnectionError):
    """The external physics does not answer (or answers nothing usable) in time."""


@dataclass(frozen=True, slots=True)
class _NoVariation:
    """The SITL's own sensor timing: the external physics brings its own plant."""

    sensor_latency_s: float = 0.0
    gps_error_scale: float = 1.0
    imu_noise_scale: float = 1.0


def parse_physics(spec: str) -> tuple[str, int]:
    """``json:HOST:PORT`` -> (HOST, PORT); ValueError naming what is wrong."""
    scheme, _, rest = spec.partition(":")
    host, _, port_text = rest.rpartition(":")
    if scheme != SCHEME or not host or not port_text:
        raise ValueError(f"physics {spec!r}: expected json:HOST:PORT, e.g. json:127.0.0.1:9002")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"physics {spec!r}: port {port_text!r} is not a number") from None
    if not 1 <= port <= 65535:
        raise ValueError(f"physics {spec!r}: port {port} outside 1..65535")
    return host, port


class JsonPhysics:
    """The plant of a JSON physics at ``host``:``port``, stepped ``dt_s`` per exchange."""

    def __init__(self, host: str, port: int, dt_s: float = 0.01, *,
                 motor_limits: PulseLimits | None = None,
                 channels: tuple[int, int] = DEFAULT_CHANNELS,
                 release: tuple[int, int] | None = (8, 1900), resend_s: float = 1.0,
                 timeout_s: float = 10.0) -> None:
        rate = round(1.0 / dt_s) if dt_s > 0.0 else 0
        if not 1 <= rate <= 0xFFFF:
            raise ValueError(f"JSON physics: step {dt_s} s gives frame_rate {rate} Hz outside 1..65535")
        for servo in channels + ((release[0] + 1,) if release is not None else ()):
            if not 1 <= servo <= 16:
                raise ValueError(f"JSON physics: servo {servo} outside the datagram's 1..16")
        if channels[0] == channels[1]:
            raise ValueError(f"JSON physics: both jets on servo {channels[0]}")
        self.address = (host, port)
        self.rate_hz = rate
        self.dt_s = 1.0 / rate
        self.limits = motor_limits or PulseLimits()
        self.channels = channels
        self.release = release                  # (0-based PWM index, pulse that opens it)
        self.resend_s, self.timeout_s = resend_s, timeout_s
        self.plant = _NoVariation()
        self.condition = "external"             # what the autopilot believes is aboard
        self.power = None                       # the packs are the external physics' (not modelled)
        self.cmd = [0.0, 0.0]
        self.applied = self.cmd                 # what was sent (the physics' own lag is its own)
        self.t_s = 0.0
        self.frame_count = 0
        self.resends = self.stale_replies = self.bad_replies = self.physics_restarts = 0
        self.last_error = ""
        self._pwm = [0] * 16
        self._set_jets()
        self._lines = StateLines()
        self._x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._accel = (0.0, 0.0, 0.0)
        self._r_dot = 0.0
        self._t0 = 0.0                           # physics time of our t_s = 0
        self._last_timestamp: float | None = None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.connect(self.address)      # replies from that address only
            self.sock.setblocking(False)
            self._take(self._exchange())
        except BaseException:
            self.sock.close()
            raise

    # ------------------------------------------------------------------ Physics members
    @property
    def x(self) -> tuple[float, float, float, float, float, float]:
        return self._x

    @property
    def state(self) -> TrueState:
        """The physics' state as the simulator's truth; accelerations from its specific force,
        thrust unknown (NaN), the jets at what was sent."""
        n, e, psi, u, v, r = self._x
        fx, fy, _ = self._accel
        return TrueState(self.t_s, n, e, psi, u, v, r, fx + r * v, fy - r * u, self._r_dot,
                         self.cmd[0], self.cmd[1], math.nan, math.nan, self.condition, 0.0)

    def set_command(self, port: float, stbd: float) -> None:
        """Jet commands, clipped to [0, 1]; NaN counts as 0 (as the simulator's)."""
        self.cmd[0] = min(1.0, max(0.0, port)) if port == port else 0.0
        self.cmd[1] = min(1.0, max(0.0, stbd)) if stbd == stbd else 0.0
        self._set_jets()

    def change_payload(self, condition: str) -> None:
        """The release opened: its servo channel carries the release pulse from now on."""
        self.condition = condition
        if self.release is not None:
            self._pwm[self.release[0]] = self.release[1]

    def step(self) -> None:
        """Lockstep exchanges (the PWM out, the physics' state after its step back) until the
        physics' time has advanced: one, unless the physics answers a frame without stepping."""
        t_last = self.t_s
        stuck_since = None
        while True:
            self.frame_count += 1
            self._take(self._exchange())
            if self.t_s > t_last:
                return
            now = time.monotonic()
            stuck_since = now if stuck_since is None else stuck_since
            if now - stuck_since > self.timeout_s:
                self.close()
                raise PhysicsLinkError(
                    f"JSON physics at {self.address[0]}:{self.address[1]}: its time stays at "
                    f"{self._last_timestamp} s for {self.timeout_s:g} s (frame {self.frame_count}); jets off")

    def close(self) -> None:
        """Off pulses to the jets (best effort), then the socket closed."""
        if self.sock.fileno() < 0:
            return
        self.cmd[0] = self.cmd[1] = 0.0
        self._set_jets()
        try:
            self.sock.send(pack_servo(self.rate_hz, self.frame_count + 1, self._pwm))
        except OSError:
            pass
        self.sock.close()

    # ------------------------------------------------------------------ internals
    def _set_jets(self) -> None:
        lim = self.limits
        for servo, c in zip(self.channels, self.cmd):
            self._pwm[servo - 1] = int(round(lim.pulse_us(c))) if c > 0.0 else lim.off_us

    def _drain(self) -> None:
        """Discard replies still queued from an earlier exchange (answers to resends)."""
        while True:
            try:
                self.sock.recv(65536)
            except (BlockingIOError, ConnectionRefusedError):
                return
            self.stale_replies += 1

    def _exchange(self) -> PhysicsState:
        """Send this frame's datagram (again every ``resend_s`` of silence); its answer."""
        packet = pack_servo(self.rate_hz, self.frame_count, self._pwm)
        self._drain()
        now = time.monotonic()
        give_up, resend = now + self.timeout_s, now + self.resend_s
        self._send(packet)
        while True:
            ready, _, _ = select.select([self.sock], [], [], max(0.0, min(resend, give_up) - now))
            state = self._receive() if ready else None
            if state is not None:
                return state
            now = time.monotonic()
            if now >= give_up:
                self.close()
                seen = f"; last: {self.last_error}" if self.last_error else ""
                raise PhysicsLinkError(
                    f"JSON physics at {self.address[0]}:{self.address[1]}: no usable reply to frame "
                    f"{self.frame_count} in {self.timeout_s:g} s ({self.resends} resends, "
                    f"{self.bad_replies} bad replies{seen}); jets off")
            if now >= resend:
                self.resends += 1
                resend = now + self.resend_s
                self._send(packet)

    def _send(self, packet: bytes) -> None:
        try:
            self.sock.send(packet)
        except ConnectionRefusedError:      # an earlier datagram found nobody listening yet
            self.sock.send(packet)

    def _receive(self) -> PhysicsState | None:
        """What came, if it completes a good state line."""
        try:
            data = self.sock.recv(65536)
        except BlockingIOError:
            return None
        except ConnectionRefusedError:       # nobody listens at the address (yet)
            self.last_error = "connection refused (no physics listening)"
            return None
        line = self._lines.feed(data)
        if line is None:
            return None
        try:
            return parse_state(line)
        except SimJsonError as exc:
            self.bad_replies += 1
            self.last_error = str(exc)
            return None

    def _take(self, s: PhysicsState) -> None:
        """The physics' state becomes ours; time from its timestamp (module docstring)."""
        last = self._last_timestamp
        if last is None:
            self._t0 = s.timestamp_s
        elif s.timestamp_s < last:           # the physics restarted: no time passes here
            self.physics_restarts += 1
            self._t0 = s.timestamp_s - self.t_s
        t_s = s.timestamp_s - self._t0
        x = planar_motion(s)
        dt = t_s - self.t_s
        self._r_dot = (x[5] - self._x[5]) / dt if dt > 0.0 else self._r_dot
        self._last_timestamp = s.timestamp_s
        self.t_s = t_s
        self._x = x
        self._accel = s.accel_body_m_s2
