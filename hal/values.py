"""The values the HAL passes: timestamped measurements and the motor command (the contract is
``hal.interfaces``'s docstring; its backends pass these).

Every measurement is an immutable, timestamped value, in the units and axes of its fields; its
``valid`` says whether it is finite, in range and within the physical limits below (a value
beyond them is a corrupt frame, not a measurement).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

GYRO_LIMIT_RAD_S = math.radians(2000.0)   # the widest MEMS gyro range (MTi-G: 300..1000 deg/s)
ACCEL_LIMIT_M_S2 = 200.0                  # about 20 g (MTi 600/700 series: 16..20 g)
ALTITUDE_LIMIT_M = 50_000.0               # a GNSS altitude beyond this is corrupt
SPEED_LIMIT_M_S = 1000.0 * 1852.0 / 3600.0   # the receivers' COCOM limit, 1000 kn
_PI, _TWO_PI, _HALF_PI = math.pi, 2.0 * math.pi, 0.5 * math.pi


class ImuSample(NamedTuple):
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
    orientation_ok: bool = True   # False: the MTi's filter is not valid; roll/pitch/yaw are NaN

    @property
    def valid(self) -> bool:
        """Finite and within the physical limits (NaN fails every comparison); the
        orientation is checked only when the device says it is valid."""
        g, a = GYRO_LIMIT_RAD_S, ACCEL_LIMIT_M_S2
        t_s, roll, pitch, yaw, gx, gy, gz, ax, ay, az, _, _, orientation_ok = self
        if not (abs(gx) <= g and abs(gy) <= g and abs(gz) <= g and abs(ax) <= a
                and abs(ay) <= a and abs(az) <= a and math.isfinite(t_s)):
            return False
        return not orientation_ok or bool(abs(roll) <= _PI and abs(pitch) <= _HALF_PI and abs(yaw) <= _TWO_PI)


class GpsFix(NamedTuple):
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
    vel_ok: bool = True       # False: the receiver gave no velocity; vel_* are NaN

    @property
    def valid(self) -> bool:
        """A fix whose position (and velocity, when given) can be used: finite and in range."""
        if not (self.fix_ok and -90.0 <= self.lat_deg <= 90.0 and -180.0 <= self.lon_deg <= 180.0
                and -ALTITUDE_LIMIT_M <= self.alt_m <= ALTITUDE_LIMIT_M and 0.0 < self.hacc_m < math.inf
                and math.isfinite(self.t_s)):
            return False
        v = SPEED_LIMIT_M_S
        return not self.vel_ok or bool(-v <= self.vel_north_m_s <= v and -v <= self.vel_east_m_s <= v)


class CompassHeading(NamedTuple):
    """Tilt-compensated compass heading (true, clockwise from north)."""

    t_s: float
    heading_rad: float

    @property
    def valid(self) -> bool:
        return bool(-_TWO_PI <= self.heading_rad <= _TWO_PI) and math.isfinite(self.t_s)


class RcFrame(NamedTuple):
    """One decoded RC receiver frame (channel pulses in microseconds, as the driver converts them)."""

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


BATTERY_VOLTAGE_LIMIT_V = 100.0    # a bank reading beyond this is corrupt (the boat's banks: 6S, 25.2 V)
BATTERY_CURRENT_LIMIT_A = 1000.0


class BatteryReading(NamedTuple):
    """One bank's voltage and current (:class:`PowerMonitor`); bank 0 feeds the port pod.

    ``current_a`` is positive discharging, NaN when the bank has no current sensor."""

    t_s: float
    bank: int
    voltage_v: float          # at the bank's terminals
    current_a: float = math.nan

    @property
    def valid(self) -> bool:
        """Finite time, a voltage in 0..BATTERY_VOLTAGE_LIMIT_V and a current that is NaN
        (not measured) or within +-BATTERY_CURRENT_LIMIT_A."""
        i = self.current_a
        return (0.0 <= self.voltage_v <= BATTERY_VOLTAGE_LIMIT_V and math.isfinite(self.t_s)
                and self.bank >= 0 and (i != i or -BATTERY_CURRENT_LIMIT_A <= i <= BATTERY_CURRENT_LIMIT_A))
