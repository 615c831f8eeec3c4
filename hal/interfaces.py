"""Hardware-abstraction interfaces: the only view of the hardware the autopilot has.

Every measurement is an immutable, timestamped value.  Timestamps are seconds on the
HAL clock (monotonic on the vehicle, simulated in SITL), taken when the driver decoded
the frame.  Angles are radians inside, north-east-down conventions (heading clockwise
from true north, yaw rate positive turning to starboard).

Backends poll without blocking: ``poll()`` returns whatever complete frames arrived
since the last call (possibly none).  A backend never raises for bad input on its
stream; it skips and counts bad frames (see ``stats``), and it only returns values whose
``valid`` holds: finite, in range, and within the physical limits of ``hal.values`` (a value
beyond them is a corrupt frame, not a measurement).  Consumers check ``valid`` again: another
backend may be less careful.

The abstract backends (``Clock``, ``ImuGps``, ...) are what every driver, null backend and test
double implements; :class:`HalBundle` holds the ones an autopilot process drives.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass

from hal.stats import StreamStats  # noqa: F401  (part of the interfaces)
from hal.values import (  # noqa: F401  (part of the interfaces)
    ACCEL_LIMIT_M_S2, ALTITUDE_LIMIT_M, BATTERY_CURRENT_LIMIT_A, BATTERY_VOLTAGE_LIMIT_V, GYRO_LIMIT_RAD_S,
    MOTORS_OFF, SPEED_LIMIT_M_S, BatteryReading, CompassHeading, GpsFix, ImuSample, MotorCommand, RcFrame)


# --------------------------------------------------------------------------- backends
class MotorOutputError(OSError):
    """The motor command did not reach the hardware (write failed, port lost)."""


class Clock(abc.ABC):
    """Monotonic time source.  SITL advances the simulation inside ``sleep_until``.

    ``realtime``: ``sleep_until`` waits for the wall clock (the vehicle, a paced SITL); then
    ``wall_late_s(t_s)`` says how far the wall clock is past the moment of clock time
    ``t_s``.  A lockstep simulated clock has no wall clock to be late against."""

    realtime = False

    @abc.abstractmethod
    def now(self) -> float:
        """Seconds, monotonic."""

    @abc.abstractmethod
    def sleep_until(self, t_s: float) -> None:
        """Return at (not before) ``t_s``; return at once if ``t_s`` has passed."""

    def wall_late_s(self, t_s: float) -> float:
        """Wall-clock seconds since clock time ``t_s`` fell due (negative: still ahead)."""
        return 0.0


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
        """Drive the jets.  ``armed=False`` must put every output at its off pulse.

        Raises MotorOutputError when the command could not be delivered, so the autopilot
        can tell the jets are no longer driven."""


class AuxOutput(abc.ABC):
    """Payload outputs: servos (MAV_CMD_DO_SET_SERVO) and relays (MAV_CMD_DO_SET_RELAY).

    Servo numbers are ArduPilot's (1-based); relays are 0-based.  A number that does not
    exist, a jet's channel or a pulse out of range raises ValueError naming it; nothing is
    written then.
    """

    @abc.abstractmethod
    def set_servo(self, servo: int, pulse_us: int) -> None:
        """Drive servo output ``servo`` to ``pulse_us`` microseconds."""

    def servo_problem(self, servo: int) -> str | None:
        """Why ``set_servo`` refuses servo number ``servo`` whatever the pulse (it does not
        exist, it drives a jet ...), None if it does not; nothing is written.  A mission's
        DO_SET_SERVO is checked with it when it is uploaded."""
        return None

    @abc.abstractmethod
    def set_relay(self, relay: int, on: bool) -> None:
        """Switch relay ``relay`` on or off."""


class PowerMonitor(abc.ABC):
    """Voltage and current of the battery banks (``hal.power``: a Maestro's analog inputs;
    ``hal.ina226``: one INA226 per bank).  Bank 0 feeds the port pod, bank 1 the starboard pod.

    ``poll()`` never blocks and never raises for bad input: a bad or missing answer is
    counted in ``stats`` (``last_error`` names it) and gives no reading for that sample, so a
    consumer sees a bank without a fresh reading as "no reading" (its last one ages)."""

    stats: StreamStats
    banks: int

    @abc.abstractmethod
    def poll(self) -> list[BatteryReading]:
        """New readings (each ``valid``), oldest first, one per bank and sample."""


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
    power: PowerMonitor | None = None   # battery banks' voltage and current (None: not monitored)
