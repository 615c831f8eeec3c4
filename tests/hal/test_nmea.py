"""NMEA 0183 heading and GPS sentences through pynmeagps: round trips, logs, backends."""
from __future__ import annotations

import datetime
import math

import pytest

from hal.nmea import (NmeaCompass, NmeaGps, NmeaParseError, NmeaReader, encode_gps_epoch,
                      encode_hdg, encode_hdt, heading_true_deg, parse_nmea)
from hal.serialio import pipe_pair

UTC = datetime.datetime(2013, 6, 1, 14, 0, 0, 250000)


@pytest.mark.parametrize("heading", [0.0, 0.04, 12.34, 179.96, 359.94, 359.96, -10.0])
def test_hdt_round_trip_at_compass_resolution(heading):
    msg = parse_nmea(encode_hdt(heading))
    expected = round(heading % 360.0, 1) % 360.0
    assert msg.msgID == "HDT"
    assert heading_true_deg(msg) == pytest.approx(expected, abs=1e-9)


def test_hdg_true_heading_applies_deviation_and_variation():
    assert heading_true_deg(parse_nmea(encode_hdg(100.0, 1.5, -6.0))) == pytest.approx(95.5)
    assert heading_true_deg(parse_nmea(encode_hdg(100.0, -2.0, 3.0))) == pytest.approx(101.0)


def test_gps_epoch_round_trip():
    raw = encode_gps_epoch(UTC, 26.0585123, -80.1141234, 1.25, 1.0, -0.5)
    msgs = [m for _, m in NmeaReader().feed(raw)]
    assert [m.msgID for m in msgs] == ["RMC", "VTG", "GGA"]
    rmc, vtg, gga = msgs
    assert gga.lat == pytest.approx(26.0585123, abs=2e-7)    # 1e-5 arc-minute resolution
    assert gga.lon == pytest.approx(-80.1141234, abs=2e-7)
    assert gga.quality == 1 and gga.alt == 1.25
    assert rmc.status == "A" and rmc.date == UTC.date() and rmc.time == UTC.time()
    assert vtg.sogn == pytest.approx(math.hypot(1.0, 0.5) * 3600 / 1852, abs=1e-3)


def test_nmea_gps_backend_fix_and_velocity(clock):
    host, dev = pipe_pair()
    gps = NmeaGps(host, clock)
    dev.write(encode_gps_epoch(UTC, 26.0, -80.0, 0.0, 1.2, -0.7))
    (fix,) = gps.poll()
    assert (fix.lat_deg, fix.lon_deg) == pytest.approx((26.0, -80.0))
    assert (fix.vel_north_m_s, fix.vel_east_m_s) == pytest.approx((1.2, -0.7), abs=2e-3)
    assert fix.source == "nmea" and fix.num_sats == 9 and fix.hacc_m == pytest.approx(2.0)
    dev.write(encode_gps_epoch(UTC, 26.0, -80.0, 0.0, 1.2, -0.7, fix=False))
    assert gps.poll() == []
    assert gps.stats.by_type == {"RMC": 2, "VTG": 2, "GGA": 2}


def test_compass_backend_ignores_other_sentences(clock):
    host, dev = pipe_pair()
    compass = NmeaCompass(host, clock)
    dev.write(encode_hdt(271.26) + encode_gps_epoch(UTC, 26.0, -80.0, 0.0, 0.0, 0.0) + encode_hdg(10.0, 0.0, 0.0))
    headings = compass.poll()
    assert [round(math.degrees(h.heading_rad), 6) for h in headings] == [271.3, 10.0]


def test_captured_log_counts_bad_sentences():
    good = [encode_hdt(h * 7.3) for h in range(20)]
    log = b""
    bad = 0
    for i, s in enumerate(good):
        log += s
        if i % 3 == 0:
            log += s.replace(b"HDT,", b"HDT,9")          # checksum now wrong
            bad += 1
        if i % 4 == 1:
            log += s[:9]                                 # truncated, next '$' follows
            bad += 1
        if i % 5 == 2:
            log += b"\x00\xffgarbage\r\n"
    reader = NmeaReader()
    out = []
    for k in range(0, len(log), 11):
        out += reader.feed(log[k:k + 11])
    assert [raw for raw, _ in out] == good
    assert reader.stats.frames_ok == 20 and reader.stats.frames_bad == bad


@pytest.mark.parametrize("text", [b"$GPGGA,1,2,3\r\n", b"$HEHDT,12.0,T*00\r\n", b"$HEHDT,12.0,T*2B",
                                  b"$\r\n", b"$XXXYZ,1*00\r\n"])
def test_bad_sentences_raise_only_the_documented_error(text):
    with pytest.raises(NmeaParseError):
        parse_nmea(text)


def test_overlong_line_is_bad_and_reader_recovers():
    reader = NmeaReader()
    assert reader.feed(b"$" + b"A" * 200) == []
    out = reader.feed(encode_hdt(1.0))
    assert len(out) == 1 and reader.stats.frames_bad == 1
