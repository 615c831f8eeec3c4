"""Software-in-the-loop HAL: the simulator behind the very bytes the real drivers read.

``SitlHal`` owns a ``sim.simulator.Simulator`` (or an external physics with its members,
:class:`Physics`, e.g. ``hal.remote_physics``) and runs it in lockstep with the autopilot:
its :class:`SimClock` advances the simulation inside ``sleep_until`` in the simulator's
fixed physics steps.  Before stepping it decodes the Maestro Set Target
bytes the autopilot wrote into jet commands; after every step it emits what the
sensors would have sent by then:

| stream   | protocol                           | rate  | driver                |
|----------|------------------------------------|-------|-----------------------|
| xsens    | XBus MTData2, GNSS fields at 4 Hz  | 100 Hz| ``XsensImuGps``       |
| compass  | NMEA HDT, 0.1 deg                  | 10 Hz | ``NmeaCompass``       |
| rc       | SBUS, 8E2                          | 70 Hz | ``SbusRcInput``       |
| motors   | Maestro compact Set Target (input) |   -   | ``MaestroMotorOutput``|
| gps      | NMEA RMC+VTG+GGA (optional)        | 4 Hz  | ``NmeaGps``           |
| motors   | Maestro Get Position answers (opt.)| 10 Hz | ``MaestroPowerMonitor``|

The battery monitor is there when the simulator models the packs (``Simulator(power=...)``):
the simulated Maestro's analog inputs (``power_config``, default ``hal.power``'s) answer the
driver's Get Position requests on the motors line with the ADC values of the banks' voltage
and current (``hal.sitl_sensors.PowerSensor``), and the bundle's ``power`` reads them.

Transports: ``"pipe"`` (in-process byte pipes; fast, deterministic) or ``"pty"`` (real
pseudo-terminals; drivers hold pyserial ports on the slaves; every lockstep round
waits until the kernel has delivered all bytes, so results match the pipe transport).

The Maestro channels other than the jets' are the payload outputs (``MaestroAuxOutput`` on the
same link): when the release servo's channel is driven to the release pulse or beyond, the
simulator's payload is dropped (full -> lightship), as DO_SET_SERVO releases the AUV on the
boat; ``events`` records it.

The sensor error models are in ``hal.sitl_sensors``; ``faults`` inject (kinds and their
effects listed there): sensor faults (gps-loss, gps-glitch, compass-freeze, imu-stale,
imu-filter-invalid),
bad values on a good link (nan-imu: inertial frames with a NaN rate of turn and a good
checksum; nmea-empty: NMEA sentences with the empty fields real receivers send), and USB
adapters that vanish and come back (imu-, compass-, gps-, rc-, motors-unplug): the link's
device goes away (the driver's port fails as a real unplugged adapter's does: EIO on the
pty, an OSError on the pipe; reopening fails) and returns at the fault's end, when the
driver's :class:`~hal.serialio.ReconnectingPort` opens it again.  An ESC whose Maestro is
unplugged loses its signal and stops its jet.  rc-loss: the receiver sends failsafe frames.
Line noise (corrupt-xsens, -compass, -rc, -gps, -motors): the bytes a sensor sends, or the
Maestro receives, are corrupted at ``CORRUPT_BYTE_RATE``.  loop-stall: the wake-up of the
loop's next tick comes DURATION_S late (the simulator and sensors go on meanwhile).  Fault
starts and ends are recorded in ``events`` as ``{"t": .., "kind": "fault", "detail": ..}``.

The simulated Maestro has CRC enabled (``hal.maestro``), as docs/on-the-water.md asks of the real one.
``jet_pulses`` / ``jet_pulses_out_of_range`` count the jet pulses the simulated Maestro
received, and those outside ``motor_limits`` off..max (what would reach the ESCs).

``record_dir`` (usv-sitl ``--record-sensors DIR``) writes every byte the simulated
sensors send to ``DIR/<link>.log`` (xsens, compass, rc, gps): byte logs to replay.

The XSENS's accelerometer has the seeded bias of ``hal.sitl_sensors`` (``accel_bias_m_s2``:
that bias instead, opt-in), the one the simple accelerometer calibration finds.  The hull is
level (the plant has 3 DOF); ``imu_attitude_deg`` (roll, pitch; opt-in) makes it sit at a static
heel and trim as the XSENS sees it (a list, a load to one side, a trailer): its roll and pitch
read so, gravity and the yaw rate appear in the tilted axes (``hal.sitl_sensors.level_to_body``).

Sensor latency (the simulator's ``plant.sensor_latency_s``, docs/scenarios.md "Plant
uncertainty"): each GPS epoch and compass sentence is sampled on schedule but delivered
that much later, so the drivers stamp it on arrival as a late receiver makes them do.
GPS error scale (``plant.gps_error_scale``, ``--plant gps-error-scale=K``): the GPS model's
position (Gauss-Markov and white) and velocity errors times K; 0 is an ideal receiver (the
same random draws are made, so every other noise keeps its sequence).  IMU noise scale
(``plant.imu_noise_scale``, ``--plant imu-noise-scale=K``): the XSENS's gyro and accelerometer
white noise times K (their biases, the quantisation and the attitude noise kept; the same
draws are made); 0 is a noiseless gyro and accelerometer, as ArduPilot's SITL IMU is at its
defaults.
"""
from __future__ import annotations

import datetime
import errno
import math
import os
import struct
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, BinaryIO, Protocol

import numpy as np

from hal.geodesy import LocalFrame
from hal.interfaces import Clock, HalBundle
from hal.maestro import (DEFAULT_DEVICE_NUMBER, MaestroAuxOutput, MaestroDecoder, MaestroInputs,
                         MaestroMotorOutput, PulseLimits)
from hal.nmea import NmeaCompass, NmeaGps, encode_gps_epoch, encode_hdt
from hal.sbus import SERIAL_SETTINGS, RcChannelMap, SbusRcInput, encode_sbus_us
from hal.power import MaestroPowerConfig, MaestroPowerMonitor
from hal.pty import PtyLink
from hal.serialio import ReconnectingPort, pipe_pair
from hal.sitl_sensors import (CORRUPT_BYTE_RATE, CORRUPT_FAULTS, UNPLUG_FAULTS, Fault, LineNoise,
                               PowerSensor, SensorErrors, SensorModel, level_to_body, parse_fault)
from hal.xsens import (FLOAT64, STATUS_FILTER_VALID, STATUS_GNSS_FIX, DataId, XbusDevice,
                       XsensImuGps, encode_mtdata2, encode_mtdata2_elements)
from sim.simulator import TrueState

ORIGIN_DANIA_BEACH = (26.0585, -80.1140)   # ICW off Dania Beach, FL (deg N, deg E)
UTC_START = datetime.datetime(2013, 6, 1, 14, 0, 0)   # NMEA time of t = 0 (UTC)
G_M_S2 = 9.80665
STATUS_SELFTEST = 1 << 0
TRANSPORTS = ("pipe", "pty")
LINK_BAUD = {"xsens": 115200, "compass": 4800, "gps": 9600, "motors": 115200}


class _Nowhere:
    """The device end of an unplugged line: what the sensor sends goes nowhere."""

    in_waiting = 0

    def read(self, size: int = 1) -> bytes:
        return b""

    def write(self, data: bytes) -> int:
        return len(data)


class _Tee:
    """A device end that also writes what the sensor sends to a log file."""

    def __init__(self, end: Any, log: BinaryIO) -> None:
        self.end, self.log = end, log

    @property
    def in_waiting(self) -> int:
        return self.end.in_waiting

    def read(self, size: int = 1) -> bytes:
        return self.end.read(size)

    def write(self, data: bytes) -> int:
        self.log.write(data)
        return self.end.write(data)


class _Noisy:
    """A device end on a noisy line: what the device sends (``sends``: a sensor) or
    receives (the Maestro) passes through ``noise``."""

    def __init__(self, end: Any, noise: LineNoise, sends: bool) -> None:
        self.end, self.noise, self.sends = end, noise, sends

    @property
    def in_waiting(self) -> int:
        return self.end.in_waiting

    def read(self, size: int = 1) -> bytes:
        data = self.end.read(size)
        return data if self.sends else self.noise.apply(data)

    def write(self, data: bytes) -> int:
        return self.end.write(self.noise.apply(data) if self.sends else data)


class _AnsweringEnd:
    """The Maestro's end of the motors line with input channels: what it receives also goes
    to ``inputs`` (``hal.maestro.MaestroInputs``), whose answers it sends back at once."""

    def __init__(self, end: Any, inputs: MaestroInputs) -> None:
        self.end, self.inputs = end, inputs

    @property
    def in_waiting(self) -> int:
        return self.end.in_waiting

    def read(self, size: int = 1) -> bytes:
        data = self.end.read(size)
        if data:
            answer = self.inputs.feed(data)
            if answer:
                self.end.write(answer)
        return data

    def write(self, data: bytes) -> int:
        return self.end.write(data)


POWER_SEED_KEY = 1000     # the battery monitor's generator: (seed, POWER_SEED_KEY)


class Link:
    """One serial line and its USB adapter.

    ``device`` is the simulated sensor's end, ``driver`` the :class:`ReconnectingPort` the
    autopilot's driver holds; ``pty`` is set for the pseudo-terminal transport.
    ``unplug()`` takes the adapter away (the driver's end fails as a real one does, the
    device's bytes go nowhere, reopening fails); ``replug()`` brings a new one (a new pty
    or pipe), whose bytes reach the driver once it has opened it again (until then they
    are lost, as on a port nobody has open).  ``on_device(link)`` is called whenever
    ``device`` changes.  ``noise`` (if given) corrupts the line's bytes while active."""

    def __init__(self, transport: str, name: str, clock: Clock, log: BinaryIO | None = None,
                 noise: LineNoise | None = None) -> None:
        self.transport, self.name, self.log, self.noise = transport, name, log, noise
        self.on_device: Callable[[Link], None] | None = None
        self.plugged = True
        self.pty: PtyLink | None = None
        self.device: Any = _Nowhere()
        self._fresh: tuple[Any, Any, PtyLink | None] | None = self._plug_in()   # not yet opened
        self.driver = ReconnectingPort(self._open_driver_end, clock, f"sitl {name}",
                                       port=self._open_driver_end())

    def _plug_in(self) -> tuple[Any, Any, PtyLink | None]:
        if self.transport == "pipe":
            driver_end, device = pipe_pair()
            return driver_end, device, None
        settings = SERIAL_SETTINGS if self.name == "rc" else {"baudrate": LINK_BAUD[self.name]}
        pty = PtyLink(**settings)
        return pty.port, pty.device, pty

    def _open_driver_end(self) -> Any:
        if not self.plugged or self._fresh is None:
            raise FileNotFoundError(errno.ENOENT, f"no {self.name} device (unplugged)")
        (self._driver_end, device, self.pty), self._fresh = self._fresh, None
        if self.log is not None:
            device = _Tee(device, self.log)
        if self.noise is not None:
            device = _Noisy(device, self.noise, sends=self.name != "motors")
        self._set_device(device)
        return self._driver_end

    def _set_device(self, device: Any) -> None:
        self.device = device
        if self.on_device is not None:
            self.on_device(self)

    def unplug(self) -> None:
        self.plugged = False
        if self.pty is not None:
            self.pty.device.close()      # the driver's port now fails with EIO, as a real one
            self.pty = None
        else:
            self._driver_end.close()
        self._set_device(_Nowhere())

    def replug(self) -> None:
        self.plugged = True
        self._fresh = self._plug_in()

    def close(self) -> None:
        self.driver.close()
        for pty in (self.pty, self._fresh[2] if self._fresh else None):
            if pty is not None:
                pty.close()
        self.pty = self._fresh = None


@dataclass(slots=True)
class Kinematics:
    """True motion at one physics step, as the sensors sample it."""

    t_s: float
    north_m: float
    east_m: float
    psi_rad: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float
    u_dot_m_s2: float
    v_dot_m_s2: float


class _SensorTiming(Protocol):
    @property
    def sensor_latency_s(self) -> float: ...

    @property
    def gps_error_scale(self) -> float: ...

    @property
    def imu_noise_scale(self) -> float: ...


# the plant's sensor scales (``--plant gps-error-scale``, ``imu-noise-scale``) -> what each scales
NOISE_SCALES = {"gps_error_scale": ("gps_markov_sigma_m", "gps_white_sigma_m", "gps_vel_sigma_m_s"),
                "imu_noise_scale": ("gyro_noise_deg_s", "accel_noise_m_s2")}


def scaled_sensors(model: SensorModel, plant: _SensorTiming) -> SensorModel:
    """``model`` with each of the plant's sensor scales applied to the errors it scales."""
    for scale, names in NOISE_SCALES.items():
        k = getattr(plant, scale)
        if k != 1.0:
            model = replace(model, **{name: k * getattr(model, name) for name in names})
    return model


class Physics(Protocol):
    """What ``SitlHal`` steps and reads: ``sim.simulator.Simulator`` in process, or an
    external physics with the same members (``hal.remote_physics.JsonPhysics``)."""

    t_s: float
    cmd: list[float]           # jet commands (port, starboard) 0..1
    applied: list[float]       # after the motor lag (the trials record it)
    condition: str
    power: Any                 # the battery banks (sim.battery), or None: not modelled

    @property
    def x(self) -> tuple[float, float, float, float, float, float]: ...

    @property
    def state(self) -> TrueState: ...

    @property
    def plant(self) -> _SensorTiming: ...

    def step(self) -> None: ...

    def set_command(self, port: float, stbd: float) -> None: ...

    def change_payload(self, condition: str) -> None: ...


class SimClock(Clock):
    """Simulated time; ``sleep_until`` advances the simulator (and sensors) to ``t_s``."""

    def __init__(self, hal: SitlHal) -> None:
        self._hal = hal

    def now(self) -> float:
        return self._hal._t

    def sleep_until(self, t_s: float) -> None:
        self._hal.advance_to(t_s)


class _Schedule:
    """Next emission time of a periodic sensor (a step is due when sim time reaches it)."""

    __slots__ = ("period_s", "next_s")

    def __init__(self, rate_hz: float) -> None:
        self.period_s = 1.0 / rate_hz
        self.next_s = self.period_s

    def due(self, t_s: float) -> bool:
        if t_s + 1e-9 < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s <= t_s:          # faster than the physics step: once per step, no bursts
            self.next_s = t_s + self.period_s
        return True


class SitlHal:
    def __init__(self, simulator: Physics, seed: int = 0, transport: str = "pipe",
                 faults: Sequence[Fault | str] = (), origin: tuple[float, float] = ORIGIN_DANIA_BEACH,
                 sensors: SensorModel | None = None, nmea_gps: bool = False,
                 rc_map: RcChannelMap | None = None, motor_limits: PulseLimits | None = None,
                 release: tuple[int, int] | None = (8, 1900), released_condition: str = "lightship",
                 record_dir: str | None = None, power_config: MaestroPowerConfig | None = None,
                 accel_bias_m_s2: tuple[float, float, float] | None = None,
                 imu_attitude_deg: tuple[float, float] | None = None) -> None:
        if transport not in TRANSPORTS:
            raise ValueError(f"transport {transport!r} unknown; use one of {', '.join(TRANSPORTS)}")
        self.sim = simulator
        self.transport = transport
        self.faults = [parse_fault(f) if isinstance(f, str) else f for f in faults]
        if not nmea_gps and any(f.kind == "gps-unplug" for f in self.faults):
            raise ValueError("fault gps-unplug needs the NMEA GPS (nmea_gps=True, usv-sitl --nmea-gps)")
        self.frame = LocalFrame(*origin)
        self.model = scaled_sensors(sensors or SensorModel(), simulator.plant)
        self.errors = SensorErrors(self.model, np.random.default_rng(seed), accel_bias_m_s2)
        if imu_attitude_deg is not None and not (len(imu_attitude_deg) == 2 and all(
                math.isfinite(a) and abs(a) < 90.0 for a in imu_attitude_deg)):
            raise ValueError(f"imu_attitude_deg={imu_attitude_deg!r}: roll and pitch, degrees within +-90")
        self.imu_attitude_deg = imu_attitude_deg
        self.rc_map = rc_map or RcChannelMap()
        self.motor_limits = motor_limits or PulseLimits()
        self.release = release                  # (Maestro channel, pulse that opens it)
        self.released_condition = released_condition
        self.payload_released_t_s: float | None = None
        self.events: list[dict] = []
        self.frames_sent = {"xsens": 0, "compass": 0, "rc": 0, "gps": 0}
        self.pty_sync_timeouts = 0
        self._t = simulator.t_s
        self.clock = SimClock(self)
        names = ("xsens", "compass", "rc", "motors") + (("gps",) if nmea_gps else ())
        self._logs = {}
        if record_dir is not None:
            os.makedirs(record_dir, exist_ok=True)
            self._logs = {name: open(os.path.join(record_dir, f"{name}.log"), "wb")
                          for name in names if name != "motors"}
        self._noise: dict[str, LineNoise] = {}
        for f in self.faults:
            name = CORRUPT_FAULTS.get(f.kind)
            if name is not None and name not in names:
                raise ValueError(f"fault {f.kind} needs the NMEA GPS (nmea_gps=True, usv-sitl --nmea-gps)")
            if name is not None and name not in self._noise:   # a generator per line, from the seed
                self._noise[name] = LineNoise(CORRUPT_BYTE_RATE,
                                              np.random.default_rng((seed, names.index(name))))
        self._stalls = sorted((f for f in self.faults if f.kind == "loop-stall"), key=lambda f: f.t_s)
        self.links = {name: Link(transport, name, self.clock, self._logs.get(name), self._noise.get(name))
                      for name in names}
        self.jet_pulses = self.jet_pulses_out_of_range = 0
        self.xsens_device = XbusDevice(self.links["xsens"].device)
        self.power_config = power_config or MaestroPowerConfig()
        self._maestro_inputs: MaestroInputs | None = None
        self._power_sensor: PowerSensor | None = None
        if simulator.power is not None:
            number = self.power_config.device_number
            self._power_sensor = PowerSensor(self.power_config.banks, self.model,
                                             np.random.default_rng((seed, POWER_SEED_KEY)))
            self._maestro_inputs = MaestroInputs(self._power_input, crc=True, device_number=(
                DEFAULT_DEVICE_NUMBER if number is None else number))
        self._motor_decoder = MaestroDecoder(self._maestro_end(self.links["motors"].device), crc=True)
        self._rc_device = self.links["rc"].device
        for link in self.links.values():
            link.on_device = self._device_changed
        self._ptys = tuple(link.pty for link in self.links.values() if link.pty is not None)
        self._nmea_epochs = 0
        m = self.model
        self._imu, self._gps = _Schedule(m.imu_rate_hz), _Schedule(m.gps_rate_hz)
        self._compass, self._rc = _Schedule(m.compass_rate_hz), _Schedule(m.rc_rate_hz)
        self._active = {f: False for f in self.faults}
        self._active_kinds: set[str] = set()
        self._frozen_heading_deg: float | None = None
        self._last_heading_deg = math.degrees(simulator.x[2])
        n, e, psi, u, v, r = simulator.x
        self._prev_kin = Kinematics(simulator.t_s, n, e, psi, u, v, r, 0.0, 0.0)
        self._packet_counter = 0
        self._pending_gnss: tuple | None = None
        self._gps_t_s = simulator.t_s
        self.sensor_latency_s = simulator.plant.sensor_latency_s
        self._late: deque[tuple[float, Callable, tuple]] = deque()    # (delivery time, fn, args)
        self.rc_signal = "ok"
        self.set_rc()
        self._bundle: HalBundle | None = None

    # ----------------------------------------------------------------- public API
    @property
    def t_s(self) -> float:
        return self._t

    @property
    def truth(self) -> TrueState:
        return self.sim.state

    def true_pose(self) -> tuple[float, float, float, float, float, float]:
        """The simulated boat's true (north, east, psi, u, v, r): the plant's state vector, without
        the accelerations and jet thrusts ``truth`` works out."""
        return self.sim.x

    def true_lat_lon(self) -> tuple[float, float]:
        """The simulated boat's true position, degrees (for ``--feedback truth`` navigation)."""
        lat, lon, _ = self.frame.to_geodetic(self.sim.x[0], self.sim.x[1])
        return lat, lon

    @property
    def bundle(self) -> HalBundle:
        """The drivers, on the driver ends of the links, all on the simulated clock."""
        if self._bundle is None:
            L = self.links
            lim = self.motor_limits
            self._bundle = HalBundle(
                clock=self.clock,
                imu_gps=XsensImuGps(L["xsens"].driver, self.clock),
                compass=NmeaCompass(L["compass"].driver, self.clock),
                motors=MaestroMotorOutput(L["motors"].driver, min_us=lim.min_us, idle_us=lim.idle_us,
                                          max_us=lim.max_us, off_us=lim.off_us, crc=True),
                aux=MaestroAuxOutput(L["motors"].driver, crc=True),
                rc=SbusRcInput(L["rc"].driver, self.clock),
                gps=NmeaGps(L["gps"].driver, self.clock) if "gps" in L else None,
                power=(MaestroPowerMonitor(L["motors"].driver, self.clock, self.power_config)
                       if self._maestro_inputs is not None else None))
        return self._bundle

    def set_rc(self, throttle: float = 0.0, steering: float = 0.0, auto: bool = True) -> None:
        """Transmitter sticks (-1..1) and the RC/AUTO switch as the receiver will send them."""
        channels = self.rc_map.channels_for(throttle, steering, auto)
        self._rc_frames = {"ok": encode_sbus_us(channels),
                           "failsafe": encode_sbus_us(channels, frame_lost=True, failsafe=True)}

    def set_rc_signal(self, signal: str) -> None:
        """"ok", "failsafe" (receiver sends frames flagged lost + failsafe) or "cut" (no frames)."""
        if signal not in ("ok", "failsafe", "cut"):
            raise ValueError(f"RC signal {signal!r} unknown; use ok, failsafe or cut")
        self.rc_signal = signal

    def advance_to(self, t_s: float) -> None:
        """Lockstep: apply the motor bytes, then step the simulator to ``t_s`` (later by a
        loop-stall's duration when one is due: the loop wakes that late)."""
        if self._stalls and t_s + 1e-9 >= self._stalls[0].t_s:
            stall = self._stalls.pop(0)
            assert stall.duration_s is not None      # Fault: a loop-stall has a duration
            t_s += stall.duration_s
        if self._ptys:
            self._sync()
        self._apply_motor_bytes()
        sim = self.sim
        first = True
        while sim.t_s < t_s - 1e-9:
            sim.step()
            self._emit(sim.t_s, first)
            first = False
        self._t = max(self._t, t_s, sim.t_s)
        if self._ptys:
            self._sync()

    def close(self) -> None:
        for link in self.links.values():
            link.close()
        for log in self._logs.values():
            log.close()

    # ----------------------------------------------------------------- internals
    def _sync(self) -> None:
        for pty in self._ptys:
            if not pty.sync():
                self.pty_sync_timeouts += 1

    def _apply_motor_bytes(self) -> None:
        received = self._motor_decoder.poll()
        if not received:
            return
        sim, lim = self.sim, self.motor_limits
        motors = self.bundle.motors
        assert isinstance(motors, MaestroMotorOutput)   # the SITL's bundle drives a Maestro
        port_channel, stbd_channel = motors.channels
        port, stbd = sim.cmd
        for _raw, target in received:
            channel, pulse_us = target.channel, target.pulse_us
            if channel == port_channel or channel == stbd_channel:
                self.jet_pulses += 1
                if not lim.off_us <= pulse_us <= lim.max_us:
                    self.jet_pulses_out_of_range += 1
                if channel == port_channel:
                    port = lim.command(pulse_us)
                else:
                    stbd = lim.command(pulse_us)
            elif self.release is not None and channel == self.release[0]:
                self._release(pulse_us)
        sim.set_command(port, stbd)

    def _release(self, pulse_us: float) -> None:
        release = self.release
        assert release is not None               # called for the release channel only
        if pulse_us < release[1] or self.payload_released_t_s is not None:
            return
        self.payload_released_t_s = t = self.sim.t_s
        before = self.sim.condition
        if before == self.released_condition:
            detail = f"release opened ({pulse_us:g} us), no payload aboard"
        else:
            self.sim.change_payload(self.released_condition)
            detail = f"payload released ({pulse_us:g} us on channel {release[0]}): " \
                     f"{before} -> {self.released_condition}"
        self.events.append({"t": round(t, 6), "kind": "payload", "detail": detail})

    def _fault(self, kind: str) -> bool:
        return kind in self._active_kinds

    def _update_faults(self, t_s: float) -> None:
        changed = False
        for f, was in self._active.items():
            now = f.active(t_s)
            if now != was:
                changed = True
                self._active[f] = now
                self._active_kinds = {g.kind for g, on in self._active.items() if on}
                self.events.append({"t": round(t_s, 6), "kind": "fault",
                                    "detail": f"{f.kind} {'started' if now else 'ended'} ({f})"})
                if f.kind == "compass-freeze":
                    self._frozen_heading_deg = self._last_heading_deg if now else None
        if changed:
            for kind, name in CORRUPT_FAULTS.items():
                if name in self._noise:
                    self._noise[name].active = kind in self._active_kinds
            for kind, name in UNPLUG_FAULTS.items():
                link = self.links.get(name)
                if link is not None and link.plugged == (kind in self._active_kinds):
                    self._set_plugged(link, not link.plugged)

    def _set_plugged(self, link: Link, plugged: bool) -> None:
        if plugged:
            link.replug()
        else:
            link.unplug()
            if link.name == "motors":
                self.sim.set_command(0.0, 0.0)       # the ESCs lose their signal and stop

    def _device_changed(self, link: Link) -> None:
        """A line's device end went away or (the driver having reopened it) came back."""
        self._ptys = tuple(k.pty for k in self.links.values() if k.pty is not None)
        if link.name == "rc":
            self._rc_device = link.device
        elif link.name == "xsens":
            self.xsens_device.attach(link.device)    # powered again: measures with its stored setup
        elif link.name == "motors":
            self._motor_decoder.stream = self._maestro_end(link.device)

    def _maestro_end(self, device: Any) -> Any:
        """The Maestro's end of the motors line (answering Get Position if it has inputs)."""
        return device if self._maestro_inputs is None else _AnsweringEnd(device, self._maestro_inputs)

    def _power_input(self, channel: int) -> int | None:
        """What the Maestro's input ``channel`` reads now (None: not an input)."""
        power, sensor = self.sim.power, self._power_sensor
        assert power is not None and sensor is not None   # inputs exist only with the packs modelled
        banks = power.state()
        return sensor.position(channel, tuple(b.voltage_v for b in banks),
                               tuple(b.current_a for b in banks))

    def _emit(self, t_s: float, first: bool) -> None:
        """What the sensors send after the physics step that reached ``t_s`` (``first``: the
        round's first step; only then can the MTi have host messages to answer, as the
        driver writes them during its tick, before the round)."""
        if self._active:
            self._update_faults(t_s)
        if first:
            self.xsens_device.service()
        k = self._kinematics(t_s)
        soon = t_s + 1e-9           # a schedule is due once sim time reaches it (_Schedule.due)
        if soon >= self._gps.next_s and self._gps.due(t_s):
            self._gps_sample(t_s, k)
        if self._late:
            self._deliver_due(t_s)
        if soon >= self._imu.next_s and self._imu.due(t_s):
            self._imu_frame(t_s, k)
        if soon >= self._compass.next_s and self._compass.due(t_s):
            self._compass_sentence(t_s, k.psi_rad)
        if soon >= self._rc.next_s and self._rc.due(t_s) and self.rc_signal != "cut":
            signal = "failsafe" if "rc-loss" in self._active_kinds else self.rc_signal
            self._rc_device.write(self._rc_frames[signal])
            self.frames_sent["rc"] += 1

    def _kinematics(self, t_s: float) -> Kinematics:
        """What the sensors see, from the simulator's state vector x = [N, E, psi, u, v, r].

        Reading ``Simulator.x`` rather than ``.state`` spares a fifth evaluation of the
        dynamics per step; the body accelerations come from a backward difference over
        the step (they lag by dt/2, 5 ms, far below what the accelerometer resolves)."""
        n, e, psi, u, v, r = self.sim.x
        prev, dt = self._prev_kin, t_s - self._prev_kin.t_s
        u_dot, v_dot = ((u - prev.u_m_s) / dt, (v - prev.v_m_s) / dt) if dt > 0.0 else (0.0, 0.0)
        k = self._prev_kin = Kinematics(t_s, n, e, psi, u, v, r, u_dot, v_dot)
        return k

    def _gps_sample(self, t_s: float, s: Kinematics) -> None:
        dn, de = self.errors.gps_position_error(t_s - self._gps_t_s)
        self._gps_t_s = t_s
        if self._fault("gps-glitch"):
            gn, ge = self.errors.glitch_offset()
            dn, de = dn + gn, de + ge
        c, si = math.cos(s.psi_rad), math.sin(s.psi_rad)
        v_n, v_e = self.errors.gps_velocity(s.u_m_s * c - s.v_m_s * si, s.u_m_s * si + s.v_m_s * c)
        lat, lon, alt = self.frame.to_geodetic(s.north_m + dn, s.east_m + de, 0.0)
        fix = not self._fault("gps-loss")
        nmea = None
        if "gps" in self.links:
            utc = UTC_START + datetime.timedelta(seconds=round(t_s, 2))
            empty = self._fault("nmea-empty")
            self._nmea_epochs += 1
            nmea = encode_gps_epoch(utc, lat, lon, alt, v_n, v_e, fix=fix, empty_course=empty,
                                    empty_sats=empty and self._nmea_epochs % 4 == 0)
        self._deliver(t_s, self._gps_epoch, (lat, lon, alt, v_n, v_e) if fix else None, nmea)

    def _gps_epoch(self, gnss: tuple | None, nmea: bytes | None) -> None:
        """A GPS epoch arrives: GNSS fields for the next XBus frame, NMEA bytes on the gps line."""
        self._pending_gnss = gnss
        if nmea is not None:
            self.links["gps"].device.write(nmea)
            self.frames_sent["gps"] += 1

    def _deliver(self, t_s: float, fn: Callable, *args) -> None:
        """Deliver a sample taken at ``t_s`` now, or ``sensor_latency_s`` later."""
        if self.sensor_latency_s > 0.0:
            self._late.append((t_s + self.sensor_latency_s, fn, args))
        else:
            fn(*args)

    def _deliver_due(self, t_s: float) -> None:
        """Deliver the late samples whose time has come."""
        late = self._late
        while late and late[0][0] <= t_s + 1e-9:
            _, fn, args = late.popleft()
            fn(*args)

    def _imu_frame(self, t_s: float, s: Kinematics) -> None:
        if not self.xsens_device.measuring:
            return
        self._packet_counter += 1
        faults = self._active_kinds
        status = STATUS_SELFTEST if "imu-filter-invalid" in faults else STATUS_SELFTEST | STATUS_FILTER_VALID
        if "gps-loss" not in faults:
            status |= STATUS_GNSS_FIX
        gnss, self._pending_gnss = self._pending_gnss, None
        stf = round(t_s * 10000.0)
        if "imu-stale" in faults:
            if gnss is None:
                return
            frame = encode_mtdata2_elements([
                (DataId.PACKET_COUNTER, struct.pack(">H", self._packet_counter & 0xFFFF)),
                (DataId.SAMPLE_TIME_FINE, struct.pack(">I", stf & 0xFFFFFFFF)),
                (DataId.STATUS_WORD, struct.pack(">I", status)),
                (DataId.LAT_LON | FLOAT64, struct.pack(">2d", gnss[0], gnss[1])),
                (DataId.ALTITUDE_ELLIPSOID | FLOAT64, struct.pack(">d", gnss[2])),
                (DataId.VELOCITY_XYZ, struct.pack(">3f", gnss[4], gnss[3], 0.0))])
        else:
            r_true, u, v = s.r_rad_s, s.u_m_s, s.v_m_s
            if self.imu_attitude_deg is None:
                p, q, r, fx, fy, fz, roll, pitch, heading = self.errors.imu(  # body FRD, specific force
                    r_true, s.u_dot_m_s2 - r_true * v, s.v_dot_m_s2 + r_true * u, -G_M_S2,
                    math.degrees(s.psi_rad))
            else:
                p, q, r, fx, fy, fz, roll, pitch, heading = self._tilted_imu(s)
            euler_enu = (roll, -pitch, (90.0 - heading + 180.0) % 360.0 - 180.0)
            if "nan-imu" in faults:
                r = math.nan
            frame = encode_mtdata2(self._packet_counter, stf, euler_enu, (p, -q, -r), (fx, -fy, -fz),
                                   status, None if gnss is None else gnss[:2],
                                   0.0 if gnss is None else gnss[2],
                                   (0.0, 0.0, 0.0) if gnss is None else (gnss[4], gnss[3], 0.0))
        self.xsens_device.stream.write(frame)       # the xsens line's device end
        self.frames_sent["xsens"] += 1

    def _tilted_imu(self, s: Kinematics) -> tuple[float, float, float, float, float, float, float,
                                                  float, float]:
        """``errors.imu`` of a hull at the static heel and trim ``imu_attitude_deg``."""
        assert self.imu_attitude_deg is not None
        roll_deg, pitch_deg = self.imu_attitude_deg
        phi, theta = math.radians(roll_deg), math.radians(pitch_deg)
        r_true = s.r_rad_s
        f = level_to_body(phi, theta, s.u_dot_m_s2 - r_true * s.v_m_s, s.v_dot_m_s2 + r_true * s.u_m_s,
                          -G_M_S2)
        w = level_to_body(phi, theta, 0.0, 0.0, r_true)
        p, q, r, fx, fy, fz, roll, pitch, heading = self.errors.imu(
            w[2], f[0], f[1], f[2], math.degrees(s.psi_rad), w[0], w[1])
        return p, q, r, fx, fy, fz, roll + roll_deg, pitch + pitch_deg, heading

    def _compass_sentence(self, t_s: float, psi_rad: float) -> None:
        heading: float | None
        if self._frozen_heading_deg is not None:
            heading = self._frozen_heading_deg
        else:
            heading = self._last_heading_deg = self.errors.compass_deg(psi_rad)
        if self._fault("nmea-empty") and self.frames_sent["compass"] % 2:
            heading = None                       # an empty heading field
        self._deliver(t_s, self._compass_write, encode_hdt(heading))

    def _compass_write(self, sentence: bytes) -> None:
        self.links["compass"].device.write(sentence)
        self.frames_sent["compass"] += 1
