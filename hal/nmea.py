"""NMEA 0183 over any byte stream, parsed and generated with pynmeagps.

Heading (``NmeaCompass``): HDT (true heading) or HDG (magnetic heading with deviation
and variation, true = magnetic + deviation + variation, east positive).  The compass
of the paper resolves 0.1 deg; the generator rounds to that.

Position (``NmeaGps``, the fallback receiver): RMC and VTG give speed over ground and
course, GGA position, fix quality, satellites and HDOP.  A receiver sends one epoch as
RMC, VTG, GGA; a ``GpsFix`` is emitted on each GGA with the velocity of the latest
RMC/VTG.  Horizontal accuracy is taken as HDOP x ``uere_m`` (2 m by default).

Framing: a sentence runs from ``$`` (or ``!``) to LF; a ``$`` before the LF, or more than
``MAX_SENTENCE`` bytes, ends a truncated sentence, which counts as bad.  Checksums are
always validated.
"""
from __future__ import annotations

import datetime
import functools
import math

from pynmeagps import GET, VALCKSUM, NMEAMessage, NMEAReader
from pynmeagps.exceptions import NMEAMessageError, NMEAParseError, NMEATypeError

from hal.interfaces import Clock, Compass, CompassHeading, Gps, GpsFix
from hal.serialio import ByteStream, FrameError, FrameReader, bad_frame

MAX_SENTENCE = 100          # bytes; NMEA allows 82, some receivers send a little more
KNOT_M_S = 1852.0 / 3600.0


class NmeaParseError(FrameError):
    """The only exception the NMEA parser raises: malformed sentence or bad checksum."""


def parse_nmea(sentence: bytes) -> NMEAMessage:
    """Parse one sentence (``$...*CS\\r\\n``) with pynmeagps, checksum validated."""
    if not sentence.endswith(b"\n"):
        raise bad_frame(NmeaParseError, "NMEA sentence truncated (no line end)", len(sentence))
    try:
        msg = NMEAReader.parse(sentence, validate=VALCKSUM)
    except (NMEAParseError, NMEAMessageError, NMEATypeError, ValueError, TypeError,
            IndexError, KeyError, AttributeError, UnicodeDecodeError, OverflowError) as err:
        # pynmeagps raises a variety of errors for corrupt text; one documented class out
        raise bad_frame(NmeaParseError, f"bad NMEA sentence: {err}", len(sentence)) from None
    if msg is None:
        raise bad_frame(NmeaParseError, "unknown NMEA sentence", len(sentence))
    return msg


# a compass repeats its sentences (0.1 deg steps): parse each distinct one once (errors are not cached)
_parse_nmea_cached = functools.lru_cache(maxsize=1024)(parse_nmea)


class NmeaReader(FrameReader):
    """Non-blocking NMEA sentence reader yielding ``(raw, NMEAMessage)``."""

    SYNC = ord("$")

    def frame_length(self, buf: bytearray, start: int) -> int | None:
        end = buf.find(b"\n", start + 1, start + MAX_SENTENCE + 1)
        nxt = buf.find(b"$", start + 1, start + MAX_SENTENCE + 1 if end < 0 else end)
        if nxt >= 0:
            raise bad_frame(NmeaParseError, "NMEA sentence truncated", nxt - start)
        if end >= 0:
            return end - start + 1
        if len(buf) - start > MAX_SENTENCE:
            raise bad_frame(NmeaParseError, f"NMEA sentence longer than {MAX_SENTENCE} bytes",
                            MAX_SENTENCE)
        return None

    @staticmethod
    def parse(frame: bytes) -> NMEAMessage:
        return _parse_nmea_cached(frame)

    def kind(self, message: NMEAMessage) -> str:
        return message.msgID


def _number(value: object) -> float | None:
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else None


# --------------------------------------------------------------------------- compass
class NmeaCompass(Compass):
    """Compass backend over HDT/HDG sentences."""

    def __init__(self, stream: ByteStream, clock: Clock) -> None:
        self.clock = clock
        self._reader = NmeaReader(stream)
        self.stats = self._reader.stats

    def poll(self) -> list[CompassHeading]:
        out = []
        now = self.clock.now()
        for _raw, msg in self._reader.poll():
            heading_deg = heading_true_deg(msg)
            if heading_deg is not None:
                out.append(CompassHeading(now, math.radians(heading_deg % 360.0)))
        return out


def heading_true_deg(msg: NMEAMessage) -> float | None:
    """True heading of an HDT or HDG sentence, None for other or empty sentences."""
    if msg.msgID == "HDT":
        return _number(msg.headingT)
    if msg.msgID == "HDG":
        heading = _number(msg.headingM)
        if heading is None:
            return None
        for value, side in ((msg.deviation, msg.deviationEW), (msg.variation, msg.variationEW)):
            v = _number(value)
            if v is not None:
                heading += v if side != "W" else -v
        return heading
    return None


# --------------------------------------------------------------------------- gps
class NmeaGps(Gps):
    """Fallback GPS backend over RMC/VTG/GGA sentences."""

    def __init__(self, stream: ByteStream, clock: Clock, uere_m: float = 2.0) -> None:
        self.clock = clock
        self.uere_m = uere_m
        self._reader = NmeaReader(stream)
        self.stats = self._reader.stats
        self._vel_ne = (0.0, 0.0)

    def poll(self) -> list[GpsFix]:
        out = []
        now = self.clock.now()
        for _raw, msg in self._reader.poll():
            if msg.msgID == "RMC" and msg.status == "A":
                self._set_velocity(msg.spd, msg.cog)
            elif msg.msgID == "VTG":
                self._set_velocity(msg.sogn, msg.cogt)
            elif msg.msgID == "GGA":
                fix = self._fix(now, msg)
                if fix is not None:
                    out.append(fix)
        return out

    def _set_velocity(self, speed_kn: object, course_deg: object) -> None:
        speed, course = _number(speed_kn), _number(course_deg)
        if speed is not None and course is not None:
            v = speed * KNOT_M_S
            c = math.radians(course)
            self._vel_ne = (v * math.cos(c), v * math.sin(c))

    def _fix(self, t_s: float, msg: NMEAMessage) -> GpsFix | None:
        lat, lon = _number(msg.lat), _number(msg.lon)
        quality = msg.quality if isinstance(msg.quality, int) else 0
        if lat is None or lon is None or quality == 0:
            return None
        hdop = _number(msg.HDOP) or 1.0
        return GpsFix(t_s, lat, lon, _number(msg.alt) or 0.0, self._vel_ne[0], self._vel_ne[1],
                      fix_ok=True, num_sats=msg.numSV if isinstance(msg.numSV, int) else 0,
                      hacc_m=hdop * self.uere_m, source="nmea")


# --------------------------------------------------------------------------- generators
@functools.lru_cache(maxsize=1024)
def encode_hdt(heading_deg: float, talker: str = "HE") -> bytes:
    """HDT sentence, heading rounded to the compass's 0.1 deg (cached: the values repeat)."""
    return NMEAMessage(talker, "HDT", GET, headingT=round(heading_deg % 360.0, 1) % 360.0,
                       headingTu="T").serialize()


def encode_hdg(magnetic_deg: float, deviation_deg: float, variation_deg: float,
               talker: str = "HC") -> bytes:
    return NMEAMessage(talker, "HDG", GET, headingM=round(magnetic_deg % 360.0, 1) % 360.0,
                       deviation=abs(deviation_deg), deviationEW="E" if deviation_deg >= 0 else "W",
                       variation=abs(variation_deg), variationEW="E" if variation_deg >= 0 else "W",
                       ).serialize()


def encode_gps_epoch(utc: datetime.datetime, lat_deg: float, lon_deg: float, alt_m: float,
                     vel_north_m_s: float, vel_east_m_s: float, fix: bool = True,
                     num_sats: int = 9, hdop: float = 1.0, talker: str = "GP") -> bytes:
    """One receiver epoch: RMC, VTG, GGA (in that order)."""
    t = utc.time()
    speed_kn = math.hypot(vel_north_m_s, vel_east_m_s) / KNOT_M_S
    course_deg = math.degrees(math.atan2(vel_east_m_s, vel_north_m_s)) % 360.0
    pos = {"lat": lat_deg, "NS": "N" if lat_deg >= 0 else "S",
           "lon": lon_deg, "EW": "E" if lon_deg >= 0 else "W"}
    rmc = NMEAMessage(talker, "RMC", GET, time=t, status="A" if fix else "V", **pos,
                      spd=round(speed_kn, 3), cog=round(course_deg, 2), date=utc.date(),
                      posMode="A" if fix else "N")
    vtg = NMEAMessage(talker, "VTG", GET, cogt=round(course_deg, 2), cogtUnit="T",
                      sogn=round(speed_kn, 3), sognUnit="N", sogk=round(speed_kn * 1.852, 3),
                      sogkUnit="K", posMode="A" if fix else "N")
    gga = NMEAMessage(talker, "GGA", GET, time=t, **pos, quality=1 if fix else 0,
                      numSV=num_sats if fix else 0, HDOP=hdop, alt=round(alt_m, 2), altUnit="M",
                      sep=0.0, sepUnit="M", diffAge="", diffStation="")
    return rmc.serialize() + vtg.serialize() + gga.serialize()
