"""Hardware-abstraction interfaces: the only view of the hardware the autopilot has.

Every measurement is an immutable, timestamped value.  Timestamps are seconds on the
HAL clock (monotonic on the vehicle, simulated in SITL), taken when the driver decoded
the frame.  Angles are radians inside, north-east-down conventions (heading clockwise
from true north, yaw rate positive turning to starboard).

Backends poll without blocking: ``poll()`` returns whatever complete frames arrived
since the last call (possibly none).  A backend never raises for bad input on its
stream; it skips and counts bad frames (see ``stats``).
"""
from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field


# --------------------------------------------------------------------------- values
@dataclass(frozen=True, slots=True)
class ImuSample:
    """Inertial sample of the XSENS MTi-G (body axes x fwd, y stbd, z down)."""

    t_s: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float            # the MTi's own heading estimate (true north, clockwise)
    gyro_x_rad_s: float
    gyro_y_rad_s: float
    gyro_z_rad_s: float       # yaw rate, positive turning to starboard
    accel_x_m_s2: float
    accel_y_m_s2: float
    accel_z_m_s2: float
    packet_counter: int = 0
    sample_time_fine: int = 0  # 10 kHz ticks of the device clock


@dataclass(frozen=True, slots=True)
class GpsFix:
    """Position/velocity fix (from MTi-G MTData2 or from NMEA GGA/RMC/VTG)."""

    t_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_north_m_s: float
    vel_east_m_s: float
    fix_ok: bool              # a 3-D (or 2-D for NMEA) fix is valid
    num_sats: int = 0
    hacc_m: float = 2.0       # horizontal accuracy reported or assumed
    source: str = "xsens"     # "xsens" | "nmea"


@dataclass(frozen=True, slots=True)
class CompassHeading:
    """Tilt-compensated compass heading (true, clockwise from north)."""

    t_s: float
    heading_rad: float


@dataclass(frozen=True, slots=True)
class RcFrame:
    """One decoded RC receiver frame (SBUS raw channel values, 0..2047)."""

    t_s: float
    channels: tuple[int, ...]
    frame_lost: bool = False
    failsafe: bool = False


@dataclass(frozen=True, slots=True)
class MotorCommand:
    """Per-jet command, 0 (off) .. 1 (full), forward thrust only."""

    port: float
    stbd: float

    def __post_init__(self) -> None:
        if not (0.0 <= self.port <= 1.0 and 0.0 <= self.stbd <= 1.0):   # False for NaN too
            for name in ("port", "stbd"):
                value = getattr(self, name)
                if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                    raise ValueError(f"MotorCommand.{name}={value!r} outside [0, 1]")


MOTORS_OFF = MotorCommand(0.0, 0.0)


@dataclass(slots=True)
class StreamStats:
    """Frame accounting of one reader: what was good, what was skipped."""

    frames_ok: int = 0
    frames_bad: int = 0        # checksum errors, malformed or truncated frames
    bytes_skipped: int = 0     # garbage between frames
    last_error: str = ""
    by_type: dict[str, int] = field(default_factory=dict)

    def count_ok(self, kind: str) -> None:
        self.frames_ok += 1
        self.by_type[kind] = self.by_type.get(kind, 0) + 1

    def count_bad(self, reason: str) -> None:
        self.frames_bad += 1
        self.last_error = reason


# --------------------------------------------------------------------------- backends
class Clock(abc.ABC):
    """Monotonic time source.  SITL advances the simulation inside ``sleep_until``."""

    @abc.abstractmethod
    def now(self) -> float:
        """Seconds, monotonic."""

    @abc.abstractmethod
    def sleep_until(self, t_s: float) -> None:
        """Return at (not before) ``t_s``; return at once if ``t_s`` has passed."""


class ImuGps(abc.ABC):
    stats: StreamStats

    @abc.abstractmethod
    def poll(self) -> tuple[list[ImuSample], list[GpsFix]]:
        """New IMU samples and GPS fixes, oldest first."""


class Compass(abc.ABC):
    stats: StreamStats

    @abc.abstractmethod
    def poll(self) -> list[CompassHeading]:
        """New headings, oldest first."""


class Gps(abc.ABC):
    """A stand-alone GPS receiver (NMEA fallback)."""

    stats: StreamStats

    @abc.abstractmethod
    def poll(self) -> list[GpsFix]:
        """New fixes, oldest first."""


class RcInput(abc.ABC):
    stats: StreamStats

    @abc.abstractmethod
    def poll(self) -> list[RcFrame]:
        """New RC frames, oldest first."""


class MotorOutput(abc.ABC):
    @abc.abstractmethod
    def write(self, cmd: MotorCommand, armed: bool) -> None:
        """Drive the jets.  ``armed=False`` must put every output at its off pulse."""


class AuxOutput(abc.ABC):
    """Payload outputs: servos (MAV_CMD_DO_SET_SERVO) and relays (MAV_CMD_DO_SET_RELAY).

    Servo numbers are ArduPilot's (1-based); relays are 0-based.  A number that does not
    exist, a jet's channel or a pulse out of range raises ValueError naming it; nothing is
    written then.
    """

    @abc.abstractmethod
    def set_servo(self, servo: int, pulse_us: int) -> None:
        """Drive servo output ``servo`` to ``pulse_us`` microseconds."""

    @abc.abstractmethod
    def set_relay(self, relay: int, on: bool) -> None:
        """Switch relay ``relay`` on or off."""


@dataclass(slots=True)
class HalBundle:
    """The backends one autopilot process drives.  Absent hardware gets a null backend."""

    clock: Clock
    imu_gps: ImuGps
    compass: Compass
    motors: MotorOutput
    rc: RcInput
    gps: Gps | None = None     # optional fallback NMEA GPS
    aux: AuxOutput | None = None   # payload servos and relays (None: none fitted)
