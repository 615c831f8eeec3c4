"""Frames with good framing and checksums whose fields are hostile: NaN, +-inf, huge,
negative, empty, out-of-enum, garbage.  Each builder takes a ``random.Random``, so the
same code feeds the hypothesis tests (``st.randoms()``: shrinkable) and the long run of
``benchmarks/fuzz.py`` (a seeded ``random.Random``: fast)."""
from __future__ import annotations

import random
import struct

from hal.nmea import with_checksum
from hal.sbus import FOOTERS, HEADER
from hal.xsens import COORD_ENU, COORD_NED, COORD_NWU, FLOAT64, DataId, Mid, encode_xbus

NASTY_NUMBERS = ("nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e308", "1e400", "-1e400",
                 "-0", "0", "0.000", "-5", "-0.001", "360", "360.0001", "720", "1e-320",
                 "99.99", "9999.999", "18100.000", "-4807.038", "00000.000000", "8960.000000",
                 "1.5.5", "0x10", "", "", "", "12345678901234567890")
NASTY_LETTERS = ("", "", "A", "V", "N", "S", "E", "W", "T", "M", "D", "X", "?", "a", "AA", "0")
NASTY_TIMES = ("", "140000.00", "140000.25", "235959.99", "240000", "999999", "1e5", "-1",
               "14000", "140000.123456")
NASTY_INTS = ("", "0", "00", "1", "2", "3", "4", "5", "6", "7", "8", "9", "12", "-1", "-3",
              "255", "256", "99999", "1.5", "nan")
SENTENCES = {   # talker + sentence id -> kinds of its fields, in order
    "HEHDT": "nl", "HCHDG": "nnlnl", "GPGGA": "tnlnliinnlnlni", "GNGGA": "tnlnliinnlnlni",
    "GPRMC": "tlnlnlnnnnll", "GNRMC": "tlnlnlnnnnll", "GPVTG": "nlnlnlnll", "GPGLL": "nlnltll",
    "GPGSA": "liiiiinnn", "GPZZZ": "nnn", "PUBX": "innn", "XXHDT": "nl"}
_POOLS = {"n": NASTY_NUMBERS, "l": NASTY_LETTERS, "t": NASTY_TIMES, "i": NASTY_INTS}
_GARBAGE = "abcXYZ019.,-+ #!~"


def nmea_sentence(rng: random.Random) -> bytes:
    """One sentence (good checksum) of a known or unknown type with hostile fields, some
    missing, some extra."""
    name = rng.choice(sorted(SENTENCES))
    kinds = SENTENCES[name]
    count = rng.choice((0, len(kinds), len(kinds), len(kinds), rng.randint(0, len(kinds) + 3)))
    values = []
    for k in range(count):
        kind = kinds[k] if k < len(kinds) else "n"
        if rng.random() < 0.05:
            values.append("".join(rng.choice(_GARBAGE) for _ in range(rng.randint(1, 6))))
        else:
            values.append(rng.choice(_POOLS[kind]))
    return with_checksum(",".join([name, *values]) if values else name)


NASTY_FLOATS = (float("nan"), float("inf"), float("-inf"), 1e30, -1e30, 3.4e38, -3.4e38,
                1e300, -1e300, 0.0, -0.0, 1e-40, 5e-324, 1.0, -1.0, 90.0, -90.0, 180.0,
                181.0, 9.81, 95.0, -200.0, 400.0, 2.0, 0.5)
_FLOAT_ELEMENTS = {DataId.EULER_ANGLES: 3, DataId.QUATERNION: 4, DataId.RATE_OF_TURN: 3,
                   DataId.ACCELERATION: 3, DataId.LAT_LON: 2, DataId.ALTITUDE_ELLIPSOID: 1,
                   DataId.VELOCITY_XYZ: 3}
_INT_ELEMENTS = {DataId.PACKET_COUNTER: ">H", DataId.SAMPLE_TIME_FINE: ">I",
                 DataId.STATUS_WORD: ">I", DataId.STATUS_BYTE: ">B"}


def _float(rng: random.Random) -> float:
    return rng.choice(NASTY_FLOATS) if rng.random() < 0.7 else rng.uniform(-400.0, 400.0)


def xbus_frame(rng: random.Random) -> bytes:
    """An XBus frame (good checksum): mostly MTData2 with hostile element values, format
    bits, sizes and unknown ids; sometimes another message."""
    if rng.random() < 0.1:
        mid = rng.choice((int(Mid.GO_TO_CONFIG_ACK), int(Mid.ERROR), rng.randrange(256)))
        if mid == int(Mid.MTDATA2):
            mid = int(Mid.ERROR)
        return encode_xbus(mid, bytes(rng.randrange(256) for _ in range(rng.randint(0, 8))))
    elements = []
    for _ in range(rng.randint(0, 8)):
        roll = rng.random()
        if roll < 0.55:
            base, count = rng.choice(list(_FLOAT_ELEMENTS.items()))
            precision = rng.choice((0, 0, FLOAT64, FLOAT64, 1, 2))
            coord = rng.choice((COORD_ENU, COORD_NED, COORD_NWU, 0xC))
            fmt = ">" + ("d" if precision == FLOAT64 else "f") * count
            try:
                data = struct.pack(fmt, *(_float(rng) for _ in range(count)))
            except OverflowError:                       # a float64 value beyond float32
                data = struct.pack(">" + "d" * count, *(_float(rng) for _ in range(count)))
            if rng.random() < 0.05:
                data = data[:-1]                          # wrong size for its id
            elements.append((int(base) | precision | coord, data))
        elif roll < 0.9:
            base, fmt = rng.choice(list(_INT_ELEMENTS.items()))
            value = rng.choice((0, 1, 2, 3, 4, 6, 7, 0xFF, rng.getrandbits(32)))
            data = struct.pack(fmt, value & (0xFF if fmt == ">B" else 0xFFFF if fmt == ">H" else 0xFFFFFFFF))
            elements.append((int(base), data))
        else:
            elements.append((rng.randrange(0x10000), bytes(rng.randrange(256)
                                                           for _ in range(rng.randint(0, 12)))))
    body = b"".join(struct.pack(">HB", data_id, len(data)) + data for data_id, data in elements)
    return encode_xbus(Mid.MTDATA2, body)


def sbus_frame(rng: random.Random) -> bytes:
    """25 bytes: header, 16 channels of any 11-bit value, any flags (reserved bits out of
    enum), a footer from the valid ones or any byte."""
    bits = 0
    for i in range(16):
        bits |= rng.choice((0, 1, 172, 992, 1811, 2047, rng.randrange(2048))) << (11 * i)
    flags = rng.choice((0, 0x04, 0x08, 0x0C, 0x03, 0x10, 0x80, 0xFF, rng.randrange(256)))
    footer = rng.choice((*sorted(FOOTERS), rng.randrange(256)))
    return bytes((HEADER,)) + bits.to_bytes(22, "little") + bytes((flags, footer))


def maestro_command(rng: random.Random) -> bytes:
    """Set Target bytes: any channel (above 23: out of enum), any 7-bit values, sometimes a
    data byte with the high bit set."""
    data = [rng.choice((0, 1, 23, 24, 127, rng.randrange(128))), rng.randrange(128), rng.randrange(128)]
    if rng.random() < 0.1:
        data[rng.randrange(3)] |= 0x80
    return bytes((0x84, *data))
