"""Futaba SBUS RC receiver input.

Frame (25 bytes, 100000 baud, 8 data bits, even parity, 2 stop bits, inverted at the
line level - use a receiver with an un-inverted output or an inverter):

    0x0F | 22 bytes: 16 channels x 11 bits, LSB first | flags | footer

flags: bit 0 digital channel 17, bit 1 channel 18, bit 2 frame lost, bit 3 failsafe,
bits 4-7 zero.  The footer is 0x00 (SBUS2 receivers send 0x04, 0x14, 0x24 or 0x34; all
are accepted).  SBUS has no checksum, so a frame is accepted only if header, flags and
footer are valid; a candidate not followed by a header is rejected as truncated when
a valid candidate followed by a header starts inside it.

Channel values: FrSky receivers send 172..1811 with 992 at centre (1000..2000 us), Futaba
receivers about 352..1696 with 1024 at centre; each channel of each transmitter differs a
little, so every channel has its own calibration (:class:`RcCalibration`: ArduPilot's
RCn_MIN / RCn_TRIM / RCn_MAX / RCn_DZ, in SBUS counts here, 1 count ~ 0.625 us).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

from hal.interfaces import Clock, RcFrame, RcInput
import serial

from hal.serialio import ByteStream, FrameError, FrameReader, bad_frame, open_serial_port

HEADER = 0x0F
FRAME_LEN = 25
FOOTERS = frozenset((0x00, 0x04, 0x14, 0x24, 0x34))
FLAG_CH17, FLAG_CH18, FLAG_FRAME_LOST, FLAG_FAILSAFE = 0x01, 0x02, 0x04, 0x08
SBUS_MIN, SBUS_CENTRE, SBUS_MAX = 172, 992, 1811
SERIAL_SETTINGS = {"baudrate": 100000, "bytesize": serial.EIGHTBITS,
                   "parity": serial.PARITY_EVEN, "stopbits": serial.STOPBITS_TWO}


def open_sbus_port(device: str) -> serial.Serial:
    """The receiver's serial port at 100000 baud 8E2, opened for non-blocking polls."""
    return open_serial_port(device, **SERIAL_SETTINGS)


class SbusParseError(FrameError):
    """The only exception the SBUS parser raises: bad header, flags or footer."""


class SbusFrame(NamedTuple):
    channels: tuple[int, ...]     # 16 proportional channels, 0..2047
    ch17: bool = False
    ch18: bool = False
    frame_lost: bool = False
    failsafe: bool = False


def encode_sbus(channels: tuple[int, ...] | list[int], frame_lost: bool = False,
                failsafe: bool = False, ch17: bool = False, ch18: bool = False) -> bytes:
    if len(channels) != 16:
        raise ValueError(f"SBUS carries 16 channels, got {len(channels)}")
    bits = 0
    for i, value in enumerate(channels):
        if not 0 <= value <= 2047:
            raise ValueError(f"SBUS channel {i + 1} value {value} outside 0..2047")
        bits |= value << (11 * i)
    flags = (FLAG_CH17 * ch17) | (FLAG_CH18 * ch18) | (FLAG_FRAME_LOST * frame_lost) | (FLAG_FAILSAFE * failsafe)
    return bytes((HEADER,)) + bits.to_bytes(22, "little") + bytes((flags, 0x00))


def parse_sbus(frame: bytes) -> SbusFrame:
    if len(frame) != FRAME_LEN or frame[0] != HEADER:
        raise bad_frame(SbusParseError, f"SBUS frame of {len(frame)} bytes or bad header")
    flags, footer = frame[23], frame[24]
    if footer not in FOOTERS:
        raise bad_frame(SbusParseError, f"SBUS footer 0x{footer:02X}", FRAME_LEN)
    if flags & 0xF0:
        raise bad_frame(SbusParseError, f"SBUS flags 0x{flags:02X} has reserved bits set", FRAME_LEN)
    bits = int.from_bytes(frame[1:23], "little")
    channels = tuple((bits >> (11 * i)) & 0x7FF for i in range(16))
    return SbusFrame(channels, bool(flags & FLAG_CH17), bool(flags & FLAG_CH18),
                     bool(flags & FLAG_FRAME_LOST), bool(flags & FLAG_FAILSAFE))


# Receivers repeat identical frames while the sticks rest; frames are immutable values.
_parse_sbus_cached = functools.lru_cache(maxsize=256)(parse_sbus)


class SbusReader(FrameReader):
    SYNC = HEADER

    def frame_length(self, buf: bytes, start: int) -> int | None:
        """25, unless this candidate is not followed by a header and a later candidate
        inside it is (then this one is a truncated frame)."""
        end = start + FRAME_LEN
        if len(buf) <= end or buf[end] == HEADER:
            return FRAME_LEN
        j = buf.find(HEADER, start + 1, end)
        while j >= 0:
            if len(buf) <= j + FRAME_LEN:
                return None                      # cannot tell yet: wait for more bytes
            if (buf[j + FRAME_LEN - 1] in FOOTERS and not buf[j + FRAME_LEN - 2] & 0xF0
                    and buf[j + FRAME_LEN] == HEADER):
                raise bad_frame(SbusParseError, "SBUS frame truncated", j - start)
            j = buf.find(HEADER, j + 1, end)
        return FRAME_LEN

    def parse(self, frame: bytes) -> SbusFrame:
        return _parse_sbus_cached(frame)


@dataclass(frozen=True, slots=True)
class RcCalibration:
    """One channel's end points, centre and dead zone (SBUS counts), as ArduPilot's
    RCn_MIN, RCn_TRIM, RCn_MAX and RCn_DZ.  A throttle stick that does not centre is
    calibrated with its trim at the bottom (TRIM = MIN): then it reads 0..1."""

    min: int = SBUS_MIN
    trim: int = SBUS_CENTRE
    max: int = SBUS_MAX
    dz: int = 0

    def __post_init__(self) -> None:
        if not (0 <= self.min <= self.trim <= self.max <= 2047 and self.min < self.max):
            raise ValueError(f"need 0 <= MIN <= TRIM <= MAX <= 2047 and MIN < MAX, got "
                             f"MIN {self.min}, TRIM {self.trim}, MAX {self.max}")
        if not 0 <= 2 * self.dz < self.max - self.min:
            raise ValueError(f"dead zone {self.dz} must be >= 0 and under half of MAX - MIN")

    def normalised(self, value: int) -> float:
        """-1..1 about the trim; 0 inside trim +- dz, the rest rescaled to full travel
        (ArduPilot's RC_Channel::pwm_to_angle_dz)."""
        upper, lower = self.trim + self.dz, self.trim - self.dz
        if value > upper:
            span = self.max - upper
            return min(1.0, (value - upper) / span) if span > 0 else 1.0
        if value < lower:
            span = lower - self.min
            return max(-1.0, (value - lower) / span) if span > 0 else -1.0
        return 0.0

    def raw(self, x: float) -> int:
        """The channel value of a stick at ``x`` (-1..1): inverse of ``normalised`` outside
        the dead zone (used by the SITL's transmitter)."""
        x = max(-1.0, min(1.0, x))
        if x > 0.0:
            return int(round(self.trim + self.dz + x * (self.max - self.trim - self.dz)))
        if x < 0.0:
            return int(round(self.trim - self.dz + x * (self.trim - self.dz - self.min)))
        return self.trim

    def is_high(self, value: int) -> bool:
        """A switch above the middle of its travel (not its trim, which a switch has not)."""
        return 2 * value > self.min + self.max


FRSKY = RcCalibration(172, 992, 1811)
FUTABA = RcCalibration(352, 1024, 1696)    # Futaba R7008SB (public capture): 1024 centre


@dataclass(frozen=True, slots=True)
class RcChannelMap:
    """Which SBUS channel (1-based, as printed on the transmitter) does what, and the
    calibration of every channel (``calibration[n - 1]`` for channel n)."""

    throttle: int = 3
    steering: int = 1
    mode_switch: int = 5       # high half of its travel = AUTO, low = RC/manual
    calibration: tuple[RcCalibration, ...] = (FRSKY,) * 16

    def __post_init__(self) -> None:
        for name in ("throttle", "steering", "mode_switch"):
            if not 1 <= getattr(self, name) <= 16:
                raise ValueError(f"RcChannelMap.{name}={getattr(self, name)} outside 1..16")
        if len({self.throttle, self.steering, self.mode_switch}) != 3:
            raise ValueError("RcChannelMap: throttle, steering and mode switch need distinct channels")
        if len(self.calibration) != 16 or not all(isinstance(c, RcCalibration) for c in self.calibration):
            raise ValueError("RcChannelMap: calibration needs 16 RcCalibration values")

    def throttle_of(self, frame: RcFrame) -> float:
        """Throttle stick -1..1 (0 at its trim)."""
        return self.calibration[self.throttle - 1].normalised(frame.channels[self.throttle - 1])

    def steering_of(self, frame: RcFrame) -> float:
        """Steering stick -1..1, positive to starboard."""
        return self.calibration[self.steering - 1].normalised(frame.channels[self.steering - 1])

    def auto_selected(self, frame: RcFrame) -> bool:
        return self.calibration[self.mode_switch - 1].is_high(frame.channels[self.mode_switch - 1])

    def channels_for(self, throttle: float, steering: float, auto: bool) -> list[int]:
        """16 raw channel values for the given sticks and switch (used by the SITL)."""
        cal = self.calibration
        channels = [c.trim for c in cal]
        channels[self.throttle - 1] = cal[self.throttle - 1].raw(throttle)
        channels[self.steering - 1] = cal[self.steering - 1].raw(steering)
        switch = cal[self.mode_switch - 1]
        channels[self.mode_switch - 1] = switch.max if auto else switch.min
        return channels


class SbusRcInput(RcInput):
    """RcInput backend: one RcFrame per good SBUS frame."""

    def __init__(self, stream: ByteStream, clock: Clock) -> None:
        self.clock = clock
        self._reader = SbusReader(stream)
        self.stats = self._reader.stats

    def poll(self) -> list[RcFrame]:
        now = self.clock.now()
        return [RcFrame(now, f.channels, f.frame_lost, f.failsafe) for _raw, f in self._reader.poll()]
