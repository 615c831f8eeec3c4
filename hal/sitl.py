"""Software-in-the-loop HAL: the simulator behind the very bytes the real drivers read.

``SitlHal`` owns a ``sim.simulator.Simulator`` and runs it in lockstep with the
autopilot: its :class:`SimClock` advances the simulation inside ``sleep_until`` in the
simulator's fixed physics steps.  Before stepping it decodes the Maestro Set Target
bytes the autopilot wrote into jet commands; after every step it emits what the
sensors would have sent by then:

| stream   | protocol                           | rate  | driver                |
|----------|------------------------------------|-------|-----------------------|
| xsens    | XBus MTData2, GNSS fields at 4 Hz  | 100 Hz| ``XsensImuGps``       |
| compass  | NMEA HDT, 0.1 deg                  | 10 Hz | ``NmeaCompass``       |
| rc       | SBUS, 8E2                          | 70 Hz | ``SbusRcInput``       |
| motors   | Maestro compact Set Target (input) |   -   | ``MaestroMotorOutput``|
| gps      | NMEA RMC+VTG+GGA (optional)        | 4 Hz  | ``NmeaGps``           |

Transports: ``"pipe"`` (in-process byte pipes; fast, deterministic) or ``"pty"`` (real
pseudo-terminals; drivers hold pyserial ports on the slaves; every lockstep round
waits until the kernel has delivered all bytes, so results match the pipe transport).

The sensor error models are in ``hal.sitl_sensors``; ``faults`` inject (kinds and their
effects listed there): sensor faults (gps-loss, gps-glitch, compass-freeze, imu-stale,
imu-filter-invalid),
bad values on a good link (nan-imu: inertial frames with a NaN rate of turn and a good
checksum; nmea-empty: NMEA sentences with the empty fields real receivers send), and USB
adapters that vanish and come back (imu-, compass-, gps-, rc-, motors-unplug): the link's
device goes away (the driver's port fails as a real unplugged adapter's does: EIO on the
pty, an OSError on the pipe; reopening fails) and returns at the fault's end, when the
driver's :class:`~hal.serialio.ReconnectingPort` opens it again.  An ESC whose Maestro is
unplugged loses its signal and stops its jet.  Fault starts and ends are recorded in
``events`` as ``{"t": .., "kind": "fault", "detail": ..}``.

``record_dir`` (usv-sitl ``--record-sensors DIR``) writes every byte the simulated
sensors send to ``DIR/<link>.log`` (xsens, compass, rc, gps): byte logs to replay.
"""
from __future__ import annotations

import datetime
import errno
import math
import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, BinaryIO

import numpy as np

from hal.geodesy import LocalFrame
from hal.interfaces import Clock, HalBundle
from hal.maestro import MaestroDecoder, MaestroMotorOutput, PulseLimits
from hal.nmea import NmeaCompass, NmeaGps, encode_gps_epoch, encode_hdt
from hal.sbus import SERIAL_SETTINGS, RcChannelMap, SbusRcInput, encode_sbus
from hal.serialio import PtyLink, ReconnectingPort, pipe_pair
from hal.sitl_sensors import UNPLUG_FAULTS, Fault, SensorErrors, SensorModel, parse_fault
from hal.xsens import (FLOAT64, STATUS_FILTER_VALID, STATUS_GNSS_FIX, DataId, XbusDevice,
                       XsensImuGps, encode_mtdata2, encode_mtdata2_elements)
from sim.simulator import Simulator, TrueState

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


class Link:
    """One serial line and its USB adapter.

    ``device`` is the simulated sensor's end, ``driver`` the :class:`ReconnectingPort` the
    autopilot's driver holds; ``pty`` is set for the pseudo-terminal transport.
    ``unplug()`` takes the adapter away (the driver's end fails as a real one does, the
    device's bytes go nowhere, reopening fails); ``replug()`` brings a new one (a new pty
    or pipe), whose bytes reach the driver once it has opened it again (until then they
    are lost, as on a port nobody has open).  ``on_device(link)`` is called whenever
    ``device`` changes."""

    def __init__(self, transport: str, name: str, clock: Clock, log: BinaryIO | None = None) -> None:
        self.transport, self.name, self.log = transport, name, log
        self.on_device = None
        self.plugged = True
        self.pty: PtyLink | None = None
        self.device: Any = _Nowhere()
        self._fresh = self._plug_in()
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
        self._set_device(device if self.log is None else _Tee(device, self.log))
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


class SimClock(Clock):
    """Simulated time; ``sleep_until`` advances the simulator (and sensors) to ``t_s``."""

    def __init__(self, hal: SitlHal) -> None:
        self._hal = hal

    def now(self) -> float:
        return self._hal.t_s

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
    def __init__(self, simulator: Simulator, seed: int = 0, transport: str = "pipe",
                 faults: Sequence[Fault | str] = (), origin: tuple[float, float] = ORIGIN_DANIA_BEACH,
                 sensors: SensorModel | None = None, nmea_gps: bool = False,
                 rc_map: RcChannelMap | None = None, motor_limits: PulseLimits | None = None,
                 record_dir: str | None = None) -> None:
        if transport not in TRANSPORTS:
            raise ValueError(f"transport {transport!r} unknown; use one of {', '.join(TRANSPORTS)}")
        self.sim = simulator
        self.transport = transport
        self.faults = [parse_fault(f) if isinstance(f, str) else f for f in faults]
        if not nmea_gps and any(f.kind == "gps-unplug" for f in self.faults):
            raise ValueError("fault gps-unplug needs the NMEA GPS (nmea_gps=True, usv-sitl --nmea-gps)")
        self.frame = LocalFrame(*origin)
        self.model = sensors or SensorModel()
        self.errors = SensorErrors(self.model, np.random.default_rng(seed))
        self.rc_map = rc_map or RcChannelMap()
        self.motor_limits = motor_limits or PulseLimits()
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
        self.links = {name: Link(transport, name, self.clock, self._logs.get(name)) for name in names}
        self.xsens_device = XbusDevice(self.links["xsens"].device)
        self._motor_decoder = MaestroDecoder(self.links["motors"].device)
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
                                          max_us=lim.max_us, off_us=lim.off_us),
                rc=SbusRcInput(L["rc"].driver, self.clock),
                gps=NmeaGps(L["gps"].driver, self.clock) if "gps" in L else None)
        return self._bundle

    def set_rc(self, throttle: float = 0.0, steering: float = 0.0, auto: bool = True) -> None:
        """Transmitter sticks (-1..1) and the RC/AUTO switch as the receiver will send them."""
        channels = self.rc_map.channels_for(throttle, steering, auto)
        self._rc_frames = {"ok": encode_sbus(channels),
                           "failsafe": encode_sbus(channels, frame_lost=True, failsafe=True)}

    def set_rc_signal(self, signal: str) -> None:
        """"ok", "failsafe" (receiver sends frames flagged lost + failsafe) or "cut" (no frames)."""
        if signal not in ("ok", "failsafe", "cut"):
            raise ValueError(f"RC signal {signal!r} unknown; use ok, failsafe or cut")
        self.rc_signal = signal

    def advance_to(self, t_s: float) -> None:
        """Lockstep: apply the motor bytes, then step the simulator to ``t_s``."""
        self._sync()
        self._apply_motor_bytes()
        sim = self.sim
        while sim.t_s < t_s - 1e-9:
            sim.step()
            self._emit(sim.t_s)
        self._t = max(self._t, t_s, sim.t_s)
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
        cmd = list(self.sim.cmd)
        channels = self.bundle.motors.channels
        for _raw, target in self._motor_decoder.poll():
            if target.channel in channels:
                cmd[channels.index(target.channel)] = self.motor_limits.command(target.pulse_us)
        self.sim.set_command(cmd[0], cmd[1])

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
        if link.name == "xsens":
            self.xsens_device.attach(link.device)    # powered again: measures with its stored setup
        elif link.name == "motors":
            self._motor_decoder.stream = link.device

    def _emit(self, t_s: float) -> None:
        if self._active:
            self._update_faults(t_s)
        self.xsens_device.service()
        k = self._kinematics(t_s)
        if self._gps.due(t_s):
            self._gps_sample(t_s, k)
        if self._imu.due(t_s):
            self._imu_frame(t_s, k)
        if self._compass.due(t_s):
            self._compass_sentence(k.psi_rad)
        if self._rc.due(t_s) and self.rc_signal != "cut":
            self.links["rc"].device.write(self._rc_frames[self.rc_signal])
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
        self._pending_gnss = (lat, lon, alt, v_n, v_e) if fix else None
        if "gps" in self.links:
            utc = UTC_START + datetime.timedelta(seconds=round(t_s, 2))
            empty = self._fault("nmea-empty")
            self._nmea_epochs += 1
            self.links["gps"].device.write(encode_gps_epoch(
                utc, lat, lon, alt, v_n, v_e, fix=fix, empty_course=empty,
                empty_sats=empty and self._nmea_epochs % 4 == 0))
            self.frames_sent["gps"] += 1

    def _imu_frame(self, t_s: float, s: Kinematics) -> None:
        if not self.xsens_device.measuring:
            return
        self._packet_counter += 1
        status = STATUS_SELFTEST if self._fault("imu-filter-invalid") else STATUS_SELFTEST | STATUS_FILTER_VALID
        if not self._fault("gps-loss"):
            status |= STATUS_GNSS_FIX
        gnss, self._pending_gnss = self._pending_gnss, None
        stf = int(round(t_s * 10000.0))
        if self._fault("imu-stale"):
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
            e = self.errors
            p, q, r = e.gyro(0.0, 0.0, s.r_rad_s)                        # body FRD
            fx, fy, fz = e.accel(s.u_dot_m_s2 - s.r_rad_s * s.v_m_s,     # specific force FRD
                                 s.v_dot_m_s2 + s.r_rad_s * s.u_m_s, -G_M_S2)
            roll, pitch, heading = e.attitude_deg(0.0, 0.0, math.degrees(s.psi_rad))
            euler_enu = (roll, -pitch, (90.0 - heading + 180.0) % 360.0 - 180.0)
            if self._fault("nan-imu"):
                r = math.nan
            frame = encode_mtdata2(self._packet_counter, stf, euler_enu, (p, -q, -r), (fx, -fy, -fz),
                                   status, None if gnss is None else gnss[:2],
                                   0.0 if gnss is None else gnss[2],
                                   (0.0, 0.0, 0.0) if gnss is None else (gnss[4], gnss[3], 0.0))
        self.links["xsens"].device.write(frame)
        self.frames_sent["xsens"] += 1

    def _compass_sentence(self, psi_rad: float) -> None:
        if self._frozen_heading_deg is not None:
            heading = self._frozen_heading_deg
        else:
            heading = self._last_heading_deg = self.errors.compass_deg(psi_rad)
        if self._fault("nmea-empty") and self.frames_sent["compass"] % 2:
            heading = None                       # an empty heading field
        self.links["compass"].device.write(encode_hdt(heading))
        self.frames_sent["compass"] += 1
