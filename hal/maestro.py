"""Pololu Maestro servo controller as the PWM board for the two waterjet ESCs.

Compact protocol, Set Target: ``0x84, channel, target & 0x7F, (target >> 7) & 0x7F``,
target in quarter-microseconds (1500 us -> 6000).  Command bytes have the high bit
set, data bytes never do, which is what the decoder resynchronises on.

Pulse widths (per motor, :class:`PulseLimits`; defaults chosen for hobby brushless
ESCs calibrated to a 1100-1900 us throttle range, forward only):

* ``off_us`` = 1000: sent when disarmed; below the ESC's zero-throttle end point, so the
  ESC holds the motor stopped (and, at power-up, arms on it);
* ``min_us`` = 1100: the ESC's zero-throttle end point; the decoder reads any pulse
  below it as "off";
* ``idle_us`` = 1100: command 0.0 when armed (raise it if the jets should spin at idle);
* ``max_us`` = 1900: command 1.0 (full throttle, T_max per jet).

Commands map linearly: pulse = idle + cmd * (max - idle), cmd clipped to 0..1.

The Maestro is write-only for us, so a lost board (USB unplugged) shows only as failed
writes: ``write`` raises :class:`~hal.interfaces.MotorOutputError` and reports no pulses
(``last_pulses_us`` = (0, 0): nothing reaches the ESCs as far as we know), so the autopilot
turns it into its motor-output failsafe.
"""
from __future__ import annotations

from dataclasses import dataclass

from hal.interfaces import MotorCommand, MotorOutput, MotorOutputError
from hal.serialio import ByteStream, FrameError, FrameReader, bad_frame

SET_TARGET = 0x84
MAX_CHANNEL = 23          # Mini Maestro 24


class MaestroParseError(FrameError):
    """The only exception the Maestro parser raises: a malformed Set Target command."""


@dataclass(frozen=True, slots=True)
class PulseLimits:
    off_us: int = 1000
    min_us: int = 1100
    idle_us: int = 1100
    max_us: int = 1900

    def __post_init__(self) -> None:
        if not (500 <= self.off_us <= self.min_us <= self.idle_us < self.max_us <= 2500):
            raise ValueError(
                f"pulse limits must satisfy 500 <= off <= min <= idle < max <= 2500 us, got "
                f"off={self.off_us} min={self.min_us} idle={self.idle_us} max={self.max_us}")

    def pulse_us(self, command: float) -> float:
        """Armed pulse width for a jet command 0..1 (clipped)."""
        return self.idle_us + min(1.0, max(0.0, command)) * (self.max_us - self.idle_us)

    def command(self, pulse_us: float) -> float:
        """Inverse of ``pulse_us`` as the ESC sees it: below ``min_us`` the jet is off."""
        if pulse_us < self.min_us:
            return 0.0
        return min(1.0, max(0.0, (pulse_us - self.idle_us) / (self.max_us - self.idle_us)))


@dataclass(frozen=True, slots=True)
class SetTarget:
    channel: int
    target_qus: int           # quarter-microseconds

    @property
    def pulse_us(self) -> float:
        return self.target_qus / 4.0


def encode_set_target(channel: int, pulse_us: float) -> bytes:
    if not 0 <= channel <= MAX_CHANNEL:
        raise ValueError(f"Maestro channel {channel} outside 0..{MAX_CHANNEL}")
    target = int(round(pulse_us * 4.0))
    if not 0 <= target < 1 << 14:
        raise ValueError(f"pulse {pulse_us} us outside the Maestro's 14-bit target range")
    return bytes((SET_TARGET, channel, target & 0x7F, (target >> 7) & 0x7F))


def parse_set_target(frame: bytes) -> SetTarget:
    if len(frame) != 4 or frame[0] != SET_TARGET:
        raise bad_frame(MaestroParseError, f"not a 4-byte Set Target command: {frame.hex()}")
    if (frame[1] | frame[2] | frame[3]) & 0x80:
        raise bad_frame(MaestroParseError, "Set Target data byte with the high bit set")
    if frame[1] > MAX_CHANNEL:
        raise bad_frame(MaestroParseError, f"Set Target channel {frame[1]} > {MAX_CHANNEL}", 4)
    return SetTarget(frame[1], frame[2] | (frame[3] << 7))


class MaestroDecoder(FrameReader):
    """Device-side decoder (SITL): Set Target commands out of the bytes the driver wrote."""

    SYNC = SET_TARGET
    parse = staticmethod(parse_set_target)

    def frame_length(self, buf: bytearray, start: int) -> int | None:
        return 4


class MaestroMotorOutput(MotorOutput):
    """Two forward-only waterjets on two Maestro channels."""

    def __init__(self, stream: ByteStream, port_channel: int = 0, stbd_channel: int = 1,
                 min_us: int = 1100, idle_us: int = 1100, max_us: int = 1900, off_us: int = 1000,
                 stbd_limits: PulseLimits | None = None) -> None:
        if port_channel == stbd_channel:
            raise ValueError(f"port and starboard jets on the same Maestro channel {port_channel}")
        for ch in (port_channel, stbd_channel):
            if not 0 <= ch <= MAX_CHANNEL:
                raise ValueError(f"Maestro channel {ch} outside 0..{MAX_CHANNEL}")
        self.stream = stream
        self.channels = (port_channel, stbd_channel)
        port_limits = PulseLimits(off_us, min_us, idle_us, max_us)
        self.limits = (port_limits, stbd_limits or port_limits)
        self.last_pulses_us: tuple[int, int] = (port_limits.off_us, self.limits[1].off_us)
        self.write_errors = 0

    def write(self, cmd: MotorCommand, armed: bool) -> None:
        if armed:
            pulses = (self.limits[0].pulse_us(cmd.port), self.limits[1].pulse_us(cmd.stbd))
        else:
            pulses = (self.limits[0].off_us, self.limits[1].off_us)
        data = (encode_set_target(self.channels[0], pulses[0])
                + encode_set_target(self.channels[1], pulses[1]))
        try:
            written = self.stream.write(data)
        except OSError as err:
            self.write_errors += 1   # the next tick writes again (a reconnecting port reopens)
            self.last_pulses_us = (0, 0)
            raise MotorOutputError(f"Maestro write failed: {err}") from None
        if written is not None and written < len(data):
            self.write_errors += 1
            self.last_pulses_us = (0, 0)
            raise MotorOutputError(f"Maestro write: {written} of {len(data)} bytes sent")
        self.last_pulses_us = (int(round(pulses[0])), int(round(pulses[1])))
