"""NMEA 0183 over any byte stream, parsed and generated with pynmeagps.

Heading (``NmeaCompass``): HDT (true heading) or HDG (magnetic heading with deviation
and variation, true = magnetic + deviation + variation, east positive).  The compass
of the paper resolves 0.1 deg; the generator rounds to that.

Position (``NmeaGps``, the fallback receiver): GGA gives position, fix quality,
satellites and HDOP; RMC and VTG speed over ground and true course.  Horizontal accuracy
is taken as HDOP x ``uere_m`` (2 m by default; HDOP 1 when the receiver leaves it empty or
sends its 99.99 "unknown").

Real receivers leave fields empty (before a fix, and the course of a receiver at rest),
send sentences with no fields at all, and order an epoch as they like (u-blox: RMC, VTG,
GGA; SiRF and MediaTek: GGA first, RMC after).  So:

* a sentence's fields are read with their absence in mind: an empty field is "not
  given", never an error; a value that is present but impossible (NaN, infinite, a
  latitude of 95 deg, a negative speed, a hemisphere other than N/S or E/W, a fix quality
  outside 0..8) rejects the whole sentence, which then changes nothing
  (``stats.samples_rejected``, the reason in ``stats.last_error``);
* a GGA is a fix only with quality 1-5 (GPS, DGPS, PPS, RTK fixed, RTK float; not 0
  invalid, 6 estimated, 7 manual, 8 simulation) and, as gpsd decides, at least 3
  satellites used (quality 1 with 0 satellites is a receiver that lost lock);
* velocity belongs to its epoch (sentences with the same UTC time): a ``GpsFix`` is
  emitted for each epoch's GGA with the velocity of that epoch's RMC (or VTG), never of an
  earlier one.  The fix goes out as soon as both are in; for a receiver that sends the
  velocity before GGA (learned from the order seen), at the GGA; if the epoch's velocity
  sentence is lost, without velocity (at the GGA, or when the next epoch starts).  A GGA
  repeating its epoch's time (a receiver that lost lock, gpsd's "latch") is not a new fix;
  an RMC with status V or mode N voids its epoch;
* speed 0 with no course is velocity (0, 0); a speed above 0 with no course is no velocity
  (``GpsFix.vel_ok`` False, velocities NaN); speeds beyond the receivers' COCOM limit of
  1000 kn are impossible.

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

from hal.interfaces import ALTITUDE_LIMIT_M, Clock, Compass, CompassHeading, Gps, GpsFix
from hal.serialio import ByteStream, FrameError, FrameReader, bad_frame

MAX_SENTENCE = 100          # bytes; NMEA allows 82, some receivers send a little more
KNOT_M_S = 1852.0 / 3600.0
MAX_SPEED_KN = 1000.0       # COCOM limit of GNSS receivers
FIX_QUALITIES = frozenset((1, 2, 3, 4, 5))
MIN_SATS = 3
HDOP_UNKNOWN = 99.0         # receivers send 99.99 for "no DOP"
VOID_MODES = frozenset(("N",))    # RMC/VTG mode indicator: data not valid


class NmeaParseError(FrameError):
    """The only exception the NMEA parser raises: malformed sentence or bad checksum."""


class _Rejected(ValueError):
    """A good sentence with an impossible value (the driver counts it and ignores it)."""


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

    def frame_length(self, buf: bytes, start: int) -> int | None:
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

    def parse(self, frame: bytes) -> NMEAMessage:
        return _parse_nmea_cached(frame)

    def kind(self, message: NMEAMessage) -> str:
        return message.msgID


# --------------------------------------------------------------------------- fields
def _field(msg: NMEAMessage, name: str, lo: float, hi: float) -> float | None:
    """A numeric field: None if absent or empty; _Rejected if present but outside lo..hi
    (NaN and infinities included)."""
    value = getattr(msg, name, "")
    if value == "" or value is None:
        return None
    if not (isinstance(value, (int, float)) and lo <= value <= hi):
        raise _Rejected(f"{name} {value!r} outside {lo:g}..{hi:g}")
    return float(value)


def _letter(msg: NMEAMessage, name: str, allowed: str) -> str:
    """A one-letter field: "" if absent; _Rejected if not one of ``allowed``."""
    value = getattr(msg, name, "")
    if value in ("", None):
        return ""
    if not (isinstance(value, str) and len(value) == 1 and value in allowed):
        raise _Rejected(f"{name} {value!r} not one of {', '.join(allowed)}")
    return value


def _utc(msg: NMEAMessage) -> datetime.time | None:
    value = getattr(msg, "time", None)
    return value if isinstance(value, datetime.time) else None


def ground_velocity(speed_kn: float | None, course_deg: float | None) -> tuple[float, float] | None:
    """(north, east) m/s from speed over ground and true course; None when there is none:
    speed 0 with no course is at rest, a speed with no course says nothing of direction."""
    if speed_kn is None:
        return None
    if course_deg is None:
        return (0.0, 0.0) if speed_kn == 0.0 else None
    v, c = speed_kn * KNOT_M_S, math.radians(course_deg)
    return v * math.cos(c), v * math.sin(c)


# --------------------------------------------------------------------------- compass
class NmeaCompass(Compass):
    """Compass backend over HDT/HDG sentences (other sentences are ignored)."""

    def __init__(self, stream: ByteStream, clock: Clock) -> None:
        self.clock = clock
        self._reader = NmeaReader(stream)
        self.stats = self._reader.stats

    def poll(self) -> list[CompassHeading]:
        out = []
        now = self.clock.now()
        for _raw, msg in self._reader.poll():
            try:
                heading_deg = heading_true_deg(msg)
            except ValueError as err:
                self.stats.reject(f"{msg.msgID}: {err}")
                continue
            if heading_deg is not None:
                out.append(CompassHeading(now, math.radians(heading_deg % 360.0)))
        return out


def heading_true_deg(msg: NMEAMessage) -> float | None:
    """True heading of an HDT or HDG sentence; None for other sentences or an empty heading;
    ValueError for an impossible one (outside 0..360 deg, a deviation or variation without
    its E/W or beyond 180 deg, a unit other than T)."""
    if msg.msgID == "HDT":
        if _letter(msg, "headingTu", "T") not in ("T", ""):
            return None
        return _field(msg, "headingT", 0.0, 360.0)
    if msg.msgID == "HDG":
        heading = _field(msg, "headingM", 0.0, 360.0)
        if heading is None:
            return None
        for value_name, side_name in (("deviation", "deviationEW"), ("variation", "variationEW")):
            value, side = _field(msg, value_name, 0.0, 180.0), _letter(msg, side_name, "EW")
            if value is not None and not side:
                raise _Rejected(f"{value_name} {value:g} without E/W")
            if value is not None:
                heading += value if side == "E" else -value
        return heading
    return None


# --------------------------------------------------------------------------- gps
GgaPosition = tuple[float, float, float, float, int]    # lat, lon deg, alt m, HDOP, satellites


def _gga_position(msg: NMEAMessage) -> GgaPosition | None:
    """(lat, lon, alt, hdop, satellites) of a GGA with a fix, None without one."""
    quality = getattr(msg, "quality", "")
    if quality == "":
        return None
    if not (isinstance(quality, int) and 0 <= quality <= 8):
        raise _Rejected(f"fix quality {quality!r} not one of 0..8")
    sats = _field(msg, "numSV", 0, 255)
    lat, lon = _field(msg, "lat", -90.0, 90.0), _field(msg, "lon", -180.0, 180.0)   # signed by N/S, E/W
    ns, ew = _letter(msg, "NS", "NS"), _letter(msg, "EW", "EW")
    payload = getattr(msg, "payload", ())
    if any(str(value).startswith("-") for value in payload[1:5]):
        raise _Rejected("negative latitude or longitude field (the hemisphere gives the sign)")
    alt = _field(msg, "alt", -ALTITUDE_LIMIT_M, ALTITUDE_LIMIT_M)
    hdop = _field(msg, "HDOP", 0.0, math.inf)
    if quality not in FIX_QUALITIES or sats is None or sats < MIN_SATS or lat is None or lon is None:
        return None
    if not (ns and ew):
        raise _Rejected("latitude or longitude without its hemisphere")
    if hdop is None or not 0.0 < hdop < HDOP_UNKNOWN:
        hdop = 1.0
    return lat, lon, alt or 0.0, hdop, int(sats)


def _reported_velocity(msg: NMEAMessage, speed: str, course: str) -> tuple[float, float] | None:
    return ground_velocity(_field(msg, speed, 0.0, MAX_SPEED_KN), _field(msg, course, 0.0, 360.0))


class NmeaGps(Gps):
    """Fallback GPS backend over GGA/RMC/VTG sentences, one fix per epoch (module docstring)."""

    def __init__(self, stream: ByteStream, clock: Clock, uere_m: float = 2.0) -> None:
        self.clock = clock
        self.uere_m = uere_m
        self._reader = NmeaReader(stream)
        self.stats = self._reader.stats
        self._vel_first = True      # learned: the epoch's velocity sentence precedes its GGA
        self._stash: tuple | None = None   # a VTG (no RMC) after its GGA: the next epoch's
        self._new_epoch(None)

    def _new_epoch(self, utc: datetime.time | None) -> None:
        self._utc = utc
        self._gga_seen = self._rmc_seen = self._void = self._emitted = False
        self._pending: tuple[float, GgaPosition] | None = None    # (t_s, GGA position) not yet sent
        self._report, self._stash = self._stash, None        # (velocity or None,) once reported

    def poll(self) -> list[GpsFix]:
        out: list[GpsFix] = []
        now = self.clock.now()
        for _raw, msg in self._reader.poll():
            kind = msg.msgID
            try:
                if kind == "GGA":
                    self._on_gga(now, msg, out)
                elif kind == "RMC":
                    self._on_rmc(msg, out)
                elif kind == "VTG":
                    self._on_vtg(msg, out)
            except _Rejected as err:
                self.stats.reject(f"{kind}: {err}")
        return out

    def _start(self, utc: datetime.time | None, out: list[GpsFix]) -> None:
        """Enter the epoch of ``utc`` (a sentence without time is an epoch of its own)."""
        if utc is None or utc != self._utc:
            if self._pending is not None:
                self._emit(out)          # its velocity sentence never came
            self._new_epoch(utc)

    def _on_gga(self, now: float, msg: NMEAMessage, out: list[GpsFix]) -> None:
        utc, position = _utc(msg), _gga_position(msg)      # validated before any change
        self._start(utc, out)
        if self._gga_seen:
            return                       # the epoch's time repeated: not a new fix
        self._gga_seen = True
        if self._report is not None:
            self._vel_first = True
        if position is None or self._void:
            return
        self._pending = (now, position)
        if self._report is not None or self._vel_first:
            self._emit(out)

    def _on_rmc(self, msg: NMEAMessage, out: list[GpsFix]) -> None:
        status, mode = _letter(msg, "status", "AV"), _letter(msg, "posMode", "ADEFMNPRS")
        void = status != "A" or mode in VOID_MODES
        velocity = None if void else _reported_velocity(msg, "spd", "cog")
        self._start(_utc(msg), out)
        self._rmc_seen = True
        if void:
            self._void, self._pending = True, None
            return
        self._report = (velocity,)
        self._velocity_arrived(out)

    def _on_vtg(self, msg: NMEAMessage, out: list[GpsFix]) -> None:
        mode = _letter(msg, "posMode", "ADEFMNPRS")
        speed = _field(msg, "sogn", 0.0, MAX_SPEED_KN)
        if speed is None:
            kmh = _field(msg, "sogk", 0.0, MAX_SPEED_KN * 1.852)
            speed = None if kmh is None else kmh / 1.852
        velocity = None if mode in VOID_MODES else ground_velocity(
            speed, _field(msg, "cogt", 0.0, 360.0))
        if self._rmc_seen or self._report is not None:
            return                       # the epoch's velocity is known (RMC is timed: it wins)
        if self._gga_seen and self._pending is None:
            self._stash = (velocity,)    # after its epoch's GGA: a receiver sending VTG first
            return
        self._report = (velocity,)
        self._velocity_arrived(out)

    def _velocity_arrived(self, out: list[GpsFix]) -> None:
        if self._gga_seen:
            self._vel_first = False
        if self._pending is not None:
            self._emit(out)

    def _emit(self, out: list[GpsFix]) -> None:
        pending, self._pending = self._pending, None
        assert pending is not None       # called only with a fix pending
        t_s, (lat, lon, alt, hdop, sats) = pending
        velocity = self._report[0] if self._report is not None else None
        self._emitted = True
        vel_n, vel_e = velocity if velocity is not None else (math.nan, math.nan)
        out.append(GpsFix(t_s, lat, lon, alt, vel_n, vel_e, fix_ok=True, num_sats=sats,
                          hacc_m=hdop * self.uere_m, source="nmea", vel_ok=velocity is not None))


# --------------------------------------------------------------------------- generators
def with_checksum(body: str) -> bytes:
    """``$BODY*CS\r\n``: any sentence text framed with its checksum (tests, fuzzing)."""
    checksum = 0
    for byte in body.encode("latin-1"):
        checksum ^= byte
    return f"${body}*{checksum:02X}\r\n".encode("latin-1")


@functools.lru_cache(maxsize=1024)
def encode_hdt(heading_deg: float | None, talker: str = "HE") -> bytes:
    """HDT sentence, heading rounded to the compass's 0.1 deg (cached: the values repeat);
    ``None`` leaves the heading field empty."""
    heading = "" if heading_deg is None else round(heading_deg % 360.0, 1) % 360.0
    return NMEAMessage(talker, "HDT", GET, headingT=heading, headingTu="T").serialize()


def encode_hdg(magnetic_deg: float, deviation_deg: float, variation_deg: float,
               talker: str = "HC") -> bytes:
    return NMEAMessage(talker, "HDG", GET, headingM=round(magnetic_deg % 360.0, 1) % 360.0,
                       deviation=abs(deviation_deg), deviationEW="E" if deviation_deg >= 0 else "W",
                       variation=abs(variation_deg), variationEW="E" if variation_deg >= 0 else "W",
                       ).serialize()


def encode_gps_epoch(utc: datetime.datetime, lat_deg: float, lon_deg: float, alt_m: float,
                     vel_north_m_s: float, vel_east_m_s: float, fix: bool = True,
                     num_sats: int = 9, hdop: float = 1.0, talker: str = "GP",
                     empty_course: bool = False, empty_sats: bool = False) -> bytes:
    """One receiver epoch: RMC, VTG, GGA (in that order, as u-blox sends them).
    ``empty_course`` / ``empty_sats`` leave those fields empty, as real receivers do."""
    t = utc.time()
    speed_kn = math.hypot(vel_north_m_s, vel_east_m_s) / KNOT_M_S
    course = "" if empty_course else round(math.degrees(math.atan2(vel_east_m_s, vel_north_m_s)) % 360.0, 2)
    pos = {"lat": lat_deg, "NS": "N" if lat_deg >= 0 else "S",
           "lon": lon_deg, "EW": "E" if lon_deg >= 0 else "W"}
    rmc = NMEAMessage(talker, "RMC", GET, time=t, status="A" if fix else "V", **pos,
                      spd=round(speed_kn, 3), cog=course, date=utc.date(),
                      posMode="A" if fix else "N")
    vtg = NMEAMessage(talker, "VTG", GET, cogt=course, cogtUnit="T",
                      sogn=round(speed_kn, 3), sognUnit="N", sogk=round(speed_kn * 1.852, 3),
                      sogkUnit="K", posMode="A" if fix else "N")
    gga = NMEAMessage(talker, "GGA", GET, time=t, **pos, quality=1 if fix else 0,
                      numSV="" if empty_sats else (num_sats if fix else 0), HDOP=hdop,
                      alt=round(alt_m, 2), altUnit="M", sep=0.0, sepUnit="M", diffAge="",
                      diffStation="")
    return rmc.serialize() + vtg.serialize() + gga.serialize()
