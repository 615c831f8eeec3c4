"""GPS telemetry from the newest raw fix: its altitude (VFR_HUD, GLOBAL_POSITION_INT,
GPS_RAW_INT; MAVProxy announces "GPS lock" only for a non-zero VFR_HUD altitude with a 3-D
fix) and its satellites (255, MAVLink's "unknown", only where the receiver does not say)."""
import dataclasses

from autopilot.modes import ModeNumber
from autopilot.status import Estimate, SensorHealth, VehicleStatus
from ground import telemetry
from ground.dialect import mavlink2 as mav
from hal.geodesy import LocalFrame
from hal.interfaces import GpsFix

CTX = telemetry.TelemetryContext(60_000, 1.7e9, 0, 0)
ESTIMATE = Estimate(60.0, 1.0, 2.0, 0.3, 1.2, 0.0, 0.0, 0.0, 0.8, 0.02, True, True, LocalFrame(26.0585, -80.1140))
NMEA_FIX = GpsFix(59.9, 26.05851, -80.11401, -21.4, 1.1, 0.3, True, num_sats=9, hacc_m=1.5,
                  source="nmea")


def status(**fields) -> VehicleStatus:
    base = VehicleStatus(
        t_s=60.0, mode=ModeNumber.HOLD, armed=False, estimate=ESTIMATE, u_d_m_s=0.0, psi_d_rad=0.0,
        motor_port=0.0, motor_stbd=0.0, pwm_us=(1000, 1000), rc_channels=(),
        health=SensorHealth(True, True, True, True, True), failsafes=(), controller="dobs")
    return dataclasses.replace(base, **fields)


def test_altitude_and_satellites_come_from_the_newest_fix():
    s = status(gps=NMEA_FIX)                                  # main: VehicleStatus has no gps
    raw, = telemetry.gps_raw_int(s, CTX)
    assert raw.fix_type == mav.GPS_FIX_TYPE_3D_FIX and raw.satellites_visible == 9
    assert (raw.lat, raw.lon, raw.alt, raw.h_acc) == (260585100, -801140100, -21400, 1500)
    hud, = telemetry.vfr_hud(s, CTX)
    assert hud.alt == -21.4
    pos, = telemetry.global_position_int(s, CTX)
    assert (pos.alt, pos.relative_alt) == (-21400, 0)


def test_satellites_unknown_only_where_the_receiver_does_not_count_them():
    xsens = NMEA_FIX._replace(num_sats=0, source="xsens")
    assert telemetry.gps_raw_int(status(gps=xsens), CTX)[0].satellites_visible == 255
    assert telemetry.gps_raw_int(status(), CTX)[0].satellites_visible == 255       # no fix yet
    assert telemetry.vfr_hud(status(), CTX)[0].alt == 0.0


def test_position_is_the_estimates_local_position_in_its_frame():
    lat, lon, _ = ESTIMATE.frame.to_geodetic(1.0, 2.0, 0.0)          # 1 m north, 2 m east
    pos, = telemetry.global_position_int(status(), CTX)
    assert (pos.lat, pos.lon) == (round(lat * 1e7), round(lon * 1e7)) != (260585000, -801140000)
    raw, = telemetry.gps_raw_int(status(), CTX)                           # no raw fix yet
    assert (raw.lat, raw.lon) == (pos.lat, pos.lon)
