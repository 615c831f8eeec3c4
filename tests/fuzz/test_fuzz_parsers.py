"""Property-based fuzzing of every hal parser and driver with frames whose framing and
checksum are good and whose fields are hostile (tests/fuzz/frames.py): nothing escapes the
documented parse error, the drivers never raise and return only valid values, and a frame
that is refused changes nothing (the frames around it come out as without it).

Short here (a few hundred frames per parser); ``python benchmarks/fuzz.py`` runs 10^6."""
from __future__ import annotations

import datetime
import math

from hypothesis import given, settings, strategies as st

from hal.maestro import MaestroDecoder, MaestroParseError, PulseLimits, encode_set_target, parse_set_target
from hal.nmea import NmeaCompass, NmeaGps, NmeaParseError, encode_gps_epoch, encode_hdt, parse_nmea
from hal.sbus import SbusParseError, SbusReader, encode_sbus, parse_sbus
from hal.serialio import pipe_pair
from hal.xsens import XbusParseError, XsensImuGps, encode_mtdata2, parse_xbus
from tests.fuzz import frames

RANDOMS = st.randoms(use_true_random=False)
FUZZ = settings(max_examples=300, deadline=None)
UTC = datetime.datetime(2013, 6, 1, 14, 0, 0)


class FixedClock:
    def now(self) -> float:
        return 1.0


def run(driver_class, data: bytes):
    host, dev = pipe_pair()
    driver = driver_class(host, FixedClock())
    dev.write(data)
    out = driver.poll()
    return out, driver.stats


def parses_or_raises(parse, error, data: bytes):
    try:
        return parse(data)
    except error:
        return None


def refused(before, stats) -> bool:
    return stats.frames_bad > before.frames_bad or stats.samples_rejected > before.samples_rejected


# ------------------------------------------------------------------ NMEA
@FUZZ
@given(RANDOMS)
def test_nmea_compass(rng):
    fuzz = frames.nmea_sentence(rng)
    parses_or_raises(parse_nmea, NmeaParseError, fuzz)
    clean = encode_hdt(10.0) + encode_hdt(20.0)
    baseline, base_stats = run(NmeaCompass, clean)
    out, stats = run(NmeaCompass, encode_hdt(10.0) + fuzz + encode_hdt(20.0))
    assert all(h.valid and 0.0 <= h.heading_rad < 2.0 * math.pi for h in out)
    assert stats.frames_bad + stats.samples_rejected <= 1
    if refused(base_stats, stats) or len(out) == 2:
        assert out == baseline


@FUZZ
@given(RANDOMS)
def test_nmea_gps(rng):
    fuzz = frames.nmea_sentence(rng)
    first = encode_gps_epoch(UTC, 26.0, -80.0, 0.0, 1.0, 0.5)
    second = encode_gps_epoch(UTC + datetime.timedelta(seconds=1), 26.00001, -80.0, 0.0, 1.1, 0.5)
    baseline, base_stats = run(NmeaGps, first + second)
    out, stats = run(NmeaGps, first + fuzz + second)
    assert all(fix.valid for fix in out)
    assert stats.frames_bad + stats.samples_rejected <= 1
    if refused(base_stats, stats):
        assert out == baseline                     # a refused sentence changed nothing


# ------------------------------------------------------------------ XBus
A = encode_mtdata2(1, 100, (1.0, 2.0, 30.0), (0.01, 0.02, 0.03), (0.1, 0.2, 9.81), 0b111,
                   (26.0, -80.0), 1.0, (0.5, 1.0, 0.0))
B = encode_mtdata2(2, 200, (1.0, 2.0, 31.0), (0.01, 0.02, 0.03), (0.1, 0.2, 9.81), 0b111,
                   (26.00001, -80.0), 1.0, (0.5, 1.1, 0.0))


@FUZZ
@given(RANDOMS)
def test_xbus(rng):
    fuzz = frames.xbus_frame(rng)
    parses_or_raises(parse_xbus, XbusParseError, fuzz)
    (base_imu, base_fixes), base_stats = run(XsensImuGps, A + B)
    (imu, fixes), stats = run(XsensImuGps, A + fuzz + B)
    assert all(s.valid for s in imu) and all(f.valid for f in fixes)
    assert stats.frames_bad <= 1
    assert [imu[0], imu[-1]] == base_imu and [fixes[0], fixes[-1]] == base_fixes
    assert len(imu) <= 3 and len(fixes) <= 3
    if stats.frames_bad > base_stats.frames_bad:
        assert (imu, fixes) == (base_imu, base_fixes)


# ------------------------------------------------------------------ SBUS
SBUS_A, SBUS_B = encode_sbus([992] * 16), encode_sbus(list(range(100, 1700, 100)))


@FUZZ
@given(RANDOMS)
def test_sbus(rng):
    fuzz = frames.sbus_frame(rng)
    frame = parses_or_raises(parse_sbus, SbusParseError, fuzz)
    if frame is not None:
        assert len(frame.channels) == 16 and all(0 <= c <= 2047 for c in frame.channels)
        assert not fuzz[23] & 0xF0
    reader = SbusReader()
    got = [raw for raw, _ in reader.feed(SBUS_A + fuzz + b"\x00" * 30 + SBUS_B)]
    assert got[0] == SBUS_A and got[-1] == SBUS_B
    assert (fuzz in got) == (frame is not None)


# ------------------------------------------------------------------ Maestro
MAESTRO_A, MAESTRO_B = encode_set_target(0, 1500.0), encode_set_target(1, 1100.0)


@FUZZ
@given(RANDOMS)
def test_maestro_decoder(rng):
    fuzz = frames.maestro_command(rng)
    target = parses_or_raises(parse_set_target, MaestroParseError, fuzz)
    if target is not None:
        assert 0 <= target.channel <= 23 and 0 <= target.target_qus < 1 << 14
        assert 0.0 <= PulseLimits().command(target.pulse_us) <= 1.0
    got = [raw for raw, _ in MaestroDecoder().feed(MAESTRO_A + fuzz + MAESTRO_B)]
    assert got[0] == MAESTRO_A and got[-1] == MAESTRO_B
    assert (fuzz in got) == (target is not None)


def test_the_long_fuzz_run_judges_the_drivers_values_in_their_own_units():
    """benchmarks/fuzz.py's verdict: a driver's RC frame carries pulses in microseconds (not SBUS
    counts), so valid frames must not be counted as invalid returns."""
    import benchmarks.fuzz as long_run
    assert long_run.main(["--frames", "400", "--seed", "7"]) == 0
