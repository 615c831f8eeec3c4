"""XBus framing, MTData2 round trips, axis conventions, the ImuGps backend, the handshake."""
from __future__ import annotations

import math
import random
import struct

import pytest

from hal.serialio import pipe_pair
from hal.xsens import (COORD_NED, COORD_NWU, FLOAT64, DataId, Mid, MtData2, XbusDevice,
                       XbusDeviceError, XbusMessage, XbusParseError, XbusReader, XbusTimeoutError,
                       XsensImuGps, byte_sum, encode_mtdata2, encode_mtdata2_elements, encode_xbus,
                       parse_xbus)

FIX, NO_FIX = 0b111, 0b011


def imu_frame(counter=1, yaw_enu_deg=90.0, gyro=(0.01, 0.02, 0.03), acc=(0.1, 0.2, 9.81),
              status=FIX, gnss=None):
    if gnss is None:
        return encode_mtdata2(counter, counter * 100, (1.0, 2.0, yaw_enu_deg), gyro, acc, status)
    lat, lon, vel = gnss
    return encode_mtdata2(counter, counter * 100, (1.0, 2.0, yaw_enu_deg), gyro, acc, status,
                          (lat, lon), 3.5, vel)


def test_frame_round_trip_standard_and_extended_length():
    for n in (0, 1, 254, 255, 2048):
        data = bytes(range(256)) * 8
        frame = encode_xbus(0x42, data[:n])
        assert frame[0] == 0xFA and sum(frame[1:]) % 256 == 0
        assert (frame[3] == 0xFF) == (n >= 255)
        msg = parse_xbus(frame)
        assert msg == XbusMessage(0x42, data[:n])


def test_byte_sum_exact_at_every_length_and_checksum_catches_one_bad_byte():
    rng = random.Random(3)
    for n in range(0, 300):
        for data in (b"\xff" * n, bytes(rng.randrange(256) for _ in range(n))):
            assert byte_sum(data) == sum(data), n
    for n in (240, 250, 251, 252, 253, 254, 255, 256, 300):   # frames across the Adler-32 limit
        frame = encode_xbus(0x42, b"\xff" * n)
        assert sum(frame[1:]) % 256 == 0 and parse_xbus(frame) == XbusMessage(0x42, b"\xff" * n)
        bad = bytearray(frame)
        bad[rng.randrange(6, len(frame) - 1)] ^= 0x10   # a data byte
        with pytest.raises(XbusParseError, match="checksum"):
            parse_xbus(bytes(bad))


def test_mtdata2_round_trip_every_field():
    frame = imu_frame(7, gnss=(26.0585, -80.114, (0.5, 1.5, -0.1)))
    m = parse_xbus(frame)
    assert isinstance(m, MtData2)
    assert m.packet_counter == 7 and m.sample_time_fine == 700
    assert m.euler_deg == pytest.approx((1.0, 2.0, 90.0), abs=1e-5)
    assert m.rate_of_turn_rad_s == pytest.approx((0.01, 0.02, 0.03), abs=1e-7)
    assert m.acceleration_m_s2 == pytest.approx((0.1, 0.2, 9.81), abs=1e-6)
    assert m.lat_lon_deg == (26.0585, -80.114)          # float64: exact
    assert m.altitude_m == 3.5
    assert m.velocity_m_s == pytest.approx((0.5, 1.5, -0.1), abs=1e-7)
    assert m.status_word == FIX and m.gnss_fix


def test_mtdata2_quaternion_float32_position_and_other_frames():
    half = math.radians(30.0) / 2.0      # quaternion: 30 deg about z
    frame = encode_mtdata2_elements([
        (DataId.QUATERNION | COORD_NED, struct.pack(">4f", math.cos(half), 0.0, 0.0, math.sin(half))),
        (DataId.LAT_LON, struct.pack(">2f", 26.0, -80.0)),
        (DataId.VELOCITY_XYZ | COORD_NWU, struct.pack(">3f", 1.0, 2.0, 0.0)),
        (0x7777, b"\x01\x02"),                              # unknown id: skipped
    ])
    m = parse_xbus(frame)
    assert m.quaternion[0] == pytest.approx(math.cos(half), abs=1e-7)
    assert m.orientation_frame == COORD_NED and m.velocity_frame == COORD_NWU
    assert m.lat_lon_deg == pytest.approx((26.0, -80.0))


@pytest.mark.parametrize("elements, reason", [
    ([(DataId.EULER_ANGLES, b"\x00" * 8)], "bytes, expected"),
    ([(DataId.LAT_LON | 0x1, b"\x00" * 8)], "fixed-point"),
    ([(DataId.VELOCITY_XYZ | 0xC, b"\x00" * 12)], "coordinate"),
    ([(DataId.RATE_OF_TURN, struct.pack(">3f", 0.0, float("nan"), 0.0))], "non-finite"),
    ([(DataId.PACKET_COUNTER, b"\x00")], "expected 2"),
])
def test_malformed_mtdata2_raises_the_documented_error(elements, reason):
    with pytest.raises(XbusParseError, match=reason):
        parse_xbus(encode_mtdata2_elements(elements))


def test_overrunning_element_and_truncated_header():
    with pytest.raises(XbusParseError, match="overruns"):
        parse_xbus(encode_xbus(Mid.MTDATA2, b"\x10\x20\x09\x00"))
    with pytest.raises(XbusParseError, match="truncated"):
        parse_xbus(encode_xbus(Mid.MTDATA2, b"\x77\x77\x00\x10\x20"))


def test_bad_checksum_and_bus_id_rejected():
    frame = bytearray(imu_frame())
    frame[-1] ^= 0x01
    with pytest.raises(XbusParseError, match="checksum"):
        parse_xbus(bytes(frame))
    frame = bytearray(encode_xbus(0x30))
    frame[1] = 0x01
    with pytest.raises(XbusParseError, match="bus id"):
        parse_xbus(bytes(frame))


def test_captured_log_parses_every_good_frame_and_counts_every_bad_one():
    good = [imu_frame(i, gnss=(26.0 + i * 1e-6, -80.0, (1.0, 0.0, 0.0)) if i % 3 == 0 else None)
            for i in range(1, 31)]
    log = bytearray()
    bad = 0
    for i, frame in enumerate(good):
        log += frame
        if i % 5 == 1:                       # corrupt checksum copy
            corrupt = bytearray(frame)
            corrupt[10] ^= 0x40
            log += corrupt
            bad += 1
        if i % 7 == 2:                       # truncated copy
            log += frame[: len(frame) // 2]
            bad += 1
        if i % 4 == 3:                       # line noise without preambles
            log += b"\x00\x13noise\x37\x01"
    reader = XbusReader()
    parsed = []
    for k in range(0, len(log), 37):        # arbitrary chunking, as a serial port delivers it
        parsed += reader.feed(bytes(log[k:k + 37]))
    assert [raw for raw, _ in parsed] == good
    assert [m.packet_counter for _, m in parsed] == list(range(1, 31))
    assert reader.stats.frames_ok == 30
    assert reader.stats.frames_bad == bad
    assert reader.stats.by_type == {"MTData2": 30}
    assert reader.stats.bytes_skipped > 0


def test_conventions_enu_sensor_frame_to_ned_frd(clock):
    host, dev = pipe_pair()
    imu = XsensImuGps(host, clock)
    # pointing east (ENU yaw 0), turning to starboard (S-frame z up: negative), nose up 2 deg
    dev.write(imu_frame(1, yaw_enu_deg=0.0, gyro=(0.0, 0.1, -0.2), acc=(0.5, 0.3, 9.8)))
    samples, fixes = imu.poll()
    (s,) = samples
    assert s.yaw_rad == pytest.approx(math.pi / 2)
    assert s.pitch_rad == pytest.approx(math.radians(-2.0), abs=1e-6)
    assert s.roll_rad == pytest.approx(math.radians(1.0), abs=1e-6)
    assert (s.gyro_x_rad_s, s.gyro_y_rad_s, s.gyro_z_rad_s) == pytest.approx((0.0, -0.1, 0.2), abs=1e-6)
    assert (s.accel_x_m_s2, s.accel_y_m_s2, s.accel_z_m_s2) == pytest.approx((0.5, -0.3, -9.8), abs=1e-6)
    assert fixes == []


def test_gps_fix_once_per_new_sample_and_only_with_fix(clock):
    host, dev = pipe_pair()
    imu = XsensImuGps(host, clock)
    gnss = (26.1, -80.1, (0.5, 2.0, 0.0))          # ENU velocity: 0.5 east, 2.0 north
    dev.write(imu_frame(1, gnss=gnss) + imu_frame(2, gnss=gnss) + imu_frame(3))
    samples, fixes = imu.poll()
    assert len(samples) == 3
    (fix,) = fixes                                  # repeated sample is not a new fix
    assert (fix.lat_deg, fix.lon_deg, fix.alt_m) == (26.1, -80.1, 3.5)
    assert (fix.vel_north_m_s, fix.vel_east_m_s) == pytest.approx((2.0, 0.5))
    assert fix.fix_ok and fix.source == "xsens"
    dev.write(imu_frame(4, status=NO_FIX, gnss=(26.2, -80.1, (0.0, 0.0, 0.0))))
    assert imu.poll()[1] == []
    dev.write(imu_frame(5, gnss=(26.2, -80.1, (0.0, 0.0, 0.0))))
    assert len(imu.poll()[1]) == 1


def _device_on_clock(clock, host_end=None, **device_kwargs):
    host, dev = pipe_pair()
    device = XbusDevice(dev, **device_kwargs)
    clock.on_sleep = device.service
    return XsensImuGps(host, clock), device


def test_handshake_acknowledged(clock):
    imu, device = _device_on_clock(clock)
    outputs = ((DataId.EULER_ANGLES, 100), (DataId.LAT_LON | FLOAT64, 4))
    imu.configure(outputs, timeout_s=0.1)
    assert device.measuring and device.outputs == outputs
    assert device.stats.by_type == {"MID 0x30": 1, "MID 0xC0": 1, "MID 0x10": 1}
    assert imu.stats.by_type == {"MID 0x31": 1, "MID 0xC1": 1, "MID 0x11": 1}


def test_handshake_times_out_after_retries_on_the_hal_clock(clock):
    imu, device = _device_on_clock(clock)
    device.mute = True
    with pytest.raises(XbusTimeoutError, match="GO_TO_CONFIG after 3 attempts"):
        imu.configure(timeout_s=0.2, retries=3, poll_s=0.05)
    assert clock.t_s == pytest.approx(0.6)
    assert device.stats.by_type == {"MID 0x30": 3}


def test_handshake_retry_succeeds_when_device_wakes_up(clock):
    imu, device = _device_on_clock(clock)
    device.mute = True
    calls = []

    def wake_after_first_timeout():
        calls.append(clock.t_s)
        device.mute = clock.t_s < 0.2
        device.service()

    clock.on_sleep = wake_after_first_timeout
    imu.configure(timeout_s=0.2, retries=3, poll_s=0.05)
    assert device.measuring
    assert device.stats.by_type["MID 0x30"] == 2     # first attempt unanswered


def test_device_error_reply_raises(clock):
    imu, device = _device_on_clock(clock)
    with pytest.raises(XbusDeviceError, match="error code 4"):
        imu.request(0x55, b"", timeout_s=0.1, retries=1, poll_s=0.01)
    # configuration while measuring is refused
    with pytest.raises(XbusDeviceError):
        imu.request(Mid.SET_OUTPUT_CONFIGURATION, b"", timeout_s=0.1, retries=1, poll_s=0.01)


def test_layouts_of_equal_length_alternate_correctly():
    euler = encode_mtdata2_elements([(DataId.PACKET_COUNTER, b"\x00\x01"),
                                     (DataId.EULER_ANGLES, struct.pack(">3f", 1.0, 2.0, 3.0))])
    gyro = encode_mtdata2_elements([(DataId.PACKET_COUNTER, b"\x00\x02"),
                                    (DataId.RATE_OF_TURN, struct.pack(">3f", 4.0, 5.0, 6.0))])
    bad = encode_mtdata2_elements([(DataId.PACKET_COUNTER, b"\x00\x03"),
                                   (DataId.EULER_ANGLES, struct.pack(">3f", 1.0, float("inf"), 3.0))])
    assert len(euler) == len(gyro) == len(bad)
    for _ in range(3):
        e, g = parse_xbus(euler), parse_xbus(gyro)
        assert (e.packet_counter, e.euler_deg, e.rate_of_turn_rad_s) == (1, (1.0, 2.0, 3.0), None)
        assert (g.packet_counter, g.euler_deg, g.rate_of_turn_rad_s) == (2, None, (4.0, 5.0, 6.0))
        with pytest.raises(XbusParseError, match="non-finite"):
            parse_xbus(bad)
