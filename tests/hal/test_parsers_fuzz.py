"""Property tests: random and mutated bytes never raise anything but the documented
parse error from a parser, and never raise at all from a reader."""
from __future__ import annotations

import datetime

from hypothesis import given, settings, strategies as st

from hal.maestro import MaestroDecoder, MaestroParseError, encode_set_target, parse_set_target
from hal.nmea import NmeaParseError, NmeaReader, encode_gps_epoch, encode_hdg, encode_hdt, parse_nmea
from hal.sbus import SbusParseError, SbusReader, encode_sbus, parse_sbus
from hal.serialio import FrameError
from hal.xsens import XbusParseError, XbusReader, encode_mtdata2, encode_xbus, parse_xbus

XBUS_SAMPLE = (encode_mtdata2(5, 500, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.0, 0.0, 9.8), 7,
                              (26.0, -80.0), 1.0, (1.0, 2.0, 0.0))
               + encode_xbus(0x31) + encode_xbus(0xC1, b"\x20\x30\x00\x64"))
NMEA_SAMPLE = (encode_hdt(123.4) + encode_hdg(10.0, 1.0, -2.0)
               + encode_gps_epoch(datetime.datetime(2013, 6, 1, 14), 26.0, -80.0, 0.0, 1.0, 1.0))
SBUS_SAMPLE = encode_sbus(list(range(0, 1600, 100)), failsafe=True) + encode_sbus([992] * 16)
MAESTRO_SAMPLE = encode_set_target(0, 1500) + encode_set_target(1, 1100)

CASES = [(parse_xbus, XbusParseError, XbusReader, XBUS_SAMPLE),
         (parse_nmea, NmeaParseError, NmeaReader, NMEA_SAMPLE),
         (parse_sbus, SbusParseError, SbusReader, SBUS_SAMPLE),
         (parse_set_target, MaestroParseError, MaestroDecoder, MAESTRO_SAMPLE)]


@st.composite
def mutated(draw, sample: bytes) -> bytes:
    data = bytearray(sample)
    for _ in range(draw(st.integers(0, 6))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "truncate"]))
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        if op == "flip":
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "delete":
            del data[i]
        else:
            del data[i:]
    return bytes(data)


def check_parser(parse, error, data: bytes) -> None:
    try:
        parse(data)
    except error:
        pass
    assert issubclass(error, FrameError) and issubclass(error, ValueError)


def check_reader(reader_class, data: bytes, chunk: int) -> None:
    reader = reader_class()
    frames = []
    for k in range(0, len(data), chunk):
        frames += reader.feed(data[k:k + chunk])
    s = reader.stats
    assert s.frames_ok == len(frames) and s.frames_bad >= 0 and s.bytes_skipped >= 0
    assert s.bytes_skipped + sum(len(raw) for raw, _ in frames) <= len(data)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=300), st.integers(1, 64))
def test_random_bytes(data, chunk):
    for parse, error, reader_class, _ in CASES:
        check_parser(parse, error, data)
        check_reader(reader_class, data, chunk)


@settings(max_examples=150, deadline=None)
@given(st.data(), st.integers(1, 64))
def test_mutated_frames(data, chunk):
    for parse, error, reader_class, sample in CASES:
        blob = data.draw(mutated(sample))
        check_parser(parse, error, blob)
        check_reader(reader_class, blob, chunk)
        # a mutated prefix never hides an intact frame that follows it
        reader = reader_class()
        frames = reader.feed(blob + b"\x00" * 30 + sample)
        assert sum(raw in sample for raw, _ in frames) >= 1
