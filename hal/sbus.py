"""Futaba SBUS RC receiver input.

Frame (25 bytes, 100000 baud, 8 data bits, even parity, 2 stop bits, inverted at the
line level - use a receiver with an un-inverted output or an inverter):

    0x0F | 22 bytes: 16 channels x 11 bits, LSB first | flags | footer

flags: bit 0 digital channel 17, bit 1 channel 18, bit 2 frame lost, bit 3 failsafe,
bits 4-7 zero.  The footer is 0x00 (SBUS2 receivers send 0x04, 0x14, 0x24 or 0x34; all
are accepted).  SBUS has no checksum, so a frame is accepted only if header, flags and
footer are valid; a candidate not followed by a header is rejected as truncated when
a valid candidate followed by a header starts inside it.

Channel values run 172..1811 for 1000..2000 us on FrSky/Futaba (992 centre).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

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


@dataclass(frozen=True, slots=True)
class SbusFrame:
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

    def frame_length(self, buf: bytearray, start: int) -> int | None:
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

    @staticmethod
    def parse(frame: bytes) -> SbusFrame:
        return _parse_sbus_cached(frame)


@dataclass(frozen=True, slots=True)
class RcChannelMap:
    """Which SBUS channel (1-based, as printed on the transmitter) does what."""

    throttle: int = 3
    steering: int = 1
    mode_switch: int = 5       # high (> centre) = AUTO, low = RC/manual
    low: int = SBUS_MIN
    centre: int = SBUS_CENTRE
    high: int = SBUS_MAX

    def __post_init__(self) -> None:
        for name in ("throttle", "steering", "mode_switch"):
            if not 1 <= getattr(self, name) <= 16:
                raise ValueError(f"RcChannelMap.{name}={getattr(self, name)} outside 1..16")
        if len({self.throttle, self.steering, self.mode_switch}) != 3:
            raise ValueError("RcChannelMap: throttle, steering and mode switch need distinct channels")
        if not self.low < self.centre < self.high:
            raise ValueError(f"RcChannelMap: need low < centre < high, got {self.low}, {self.centre}, {self.high}")

    def _normalised(self, value: int) -> float:
        span = (self.high - self.centre) if value >= self.centre else (self.centre - self.low)
        return max(-1.0, min(1.0, (value - self.centre) / span))

    def throttle_of(self, frame: RcFrame) -> float:
        """Throttle stick -1..1 (centre 0)."""
        return self._normalised(frame.channels[self.throttle - 1])

    def steering_of(self, frame: RcFrame) -> float:
        """Steering stick -1..1, positive to starboard."""
        return self._normalised(frame.channels[self.steering - 1])

    def auto_selected(self, frame: RcFrame) -> bool:
        return frame.channels[self.mode_switch - 1] > self.centre

    def channels_for(self, throttle: float, steering: float, auto: bool) -> list[int]:
        """16 raw channel values for the given sticks and switch (used by the SITL)."""
        channels = [self.centre] * 16

        def raw(x: float) -> int:
            x = max(-1.0, min(1.0, x))
            return int(round(self.centre + x * ((self.high - self.centre) if x >= 0 else (self.centre - self.low))))

        channels[self.throttle - 1] = raw(throttle)
        channels[self.steering - 1] = raw(steering)
        channels[self.mode_switch - 1] = self.high if auto else self.low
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
