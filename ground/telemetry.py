"""Telemetry: MAVLink messages built from ``VehicleStatus`` and their per-link rates.

Every builder takes the status and a ``TelemetryContext`` and returns the messages to
send (none when the data does not exist yet, e.g. no position before the EKF starts).
Positions and velocities come from the navigation solution (``status.estimate``);
GPS_RAW_INT reports that solution with the fix state from the GPS health flag, since the
raw fix is not part of ``VehicleStatus``.  Navigation: MISSION_CURRENT from ``status.nav``,
NAV_CONTROLLER_OUTPUT in the modes that steer on the estimate, FENCE_STATUS and the SYS_STATUS
geofence bits from ``status.fence`` (health set unless breached, so a ground station without a
fence sees no "breach").  MISSION_ITEM_REACHED and prompt HOME_POSITION / MISSION_CURRENT on a
change are sent by the link (``ground.link``), not on a rate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from autopilot.status import (BATTERY_CRITICAL, BATTERY_LOW, BATTERY_OK, MISSION_STATE_UNKNOWN,
                              VehicleStatus)
from autopilot.modes import ModeNumber
from hal.geodesy import wrap_pi

from . import modes
from .dialect import mavlink2 as mav

UINT16_MAX = 65535
UINT32_MAX = 2 ** 32 - 1
INT16_MAX = 32767
EKF_POS_SIGMA_REF_M = 5.0            # EKF_STATUS_REPORT "variance" = sigma / reference:
EKF_PSI_SIGMA_REF_RAD = math.radians(10.0)  # < 0.5 good, > 1 bad, as ArduPilot's ratios
NAMED_VALUE_LEN = 10                 # NAMED_VALUE_FLOAT.name is char[10]
SETPOINT_SPEED = "SP_SPEED"          # NAMED_VALUE_FLOAT of the speed setpoint, m/s
SETPOINT_HEADING = "SP_HDG"          # ... and of the heading setpoint, degrees
NAMED_VALUE_NAMES = {                # controller diagnostic -> NAMED_VALUE_FLOAT name (docs/reference/mavlink.md)
    "X_u_hat": "ABS_XU",             # ABS estimate of X_u, N/(m/s)
    "X_uu_hat": "ABS_XUU",           # ABS estimate of X_uu, N/(m/s)^2
    "a_d_hat": "ABS_AD",             # ABS estimate of a_d, N/(m/s)
    "u_m_m_s": "ABS_UM",             # ABS reference-model speed, m/s
    "u_d_ref_m_s": "BS_UREF",        # BS rate-limited speed reference, m/s
    "d_x_hat_N": "DOBS_DX",          # DOBS surge disturbance estimate, N
    "d_z_hat_Nm": "DOBS_DZ",         # DOBS yaw disturbance estimate, N*m
    "u_r_m_s": "DOBS_UR",            # DOBS speed reference, m/s
    "psi_r_rad": "DOBS_PSIR",        # DOBS heading reference, rad
    "r_hat_rad_s": "DOBS_RHAT",      # DOBS yaw-rate observer, rad/s
    "tau_z_cmd_Nm": "DOBS_TAUZ",     # DOBS commanded yaw moment, N*m
    "motor_lag_s": "DOBS_TM",        # DOBS estimate of the jets' time constant, s
    "surge_loss_N": "DOBS_XLOSS",    # DOBS surge force the allocation takes at full thrust, fed forward, N
    "throttle": "PID_THR",           # PID throttle, 0..1
    "steering": "PID_STEER",         # PID steering, -1..1
    "rate_d_rad_s": "PID_RATE",      # PID desired yaw rate, rad/s
    "input_invalid": "IN_INVALID",   # 1: the controller refused a non-finite input
}

SENSOR_BITS = {                      # SYS_STATUS bit -> SensorHealth field
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO: "imu",
    mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL: "imu",
    mav.MAV_SYS_STATUS_SENSOR_3D_MAG: "compass",
    mav.MAV_SYS_STATUS_SENSOR_GPS: "gps",
    mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER: "rc",
    mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS: "motors",
}
SENSORS_PRESENT = sum(SENSOR_BITS) | mav.MAV_SYS_STATUS_AHRS
GEOFENCE = mav.MAV_SYS_STATUS_GEOFENCE
PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK     # present and enabled; healthy when arming may go
UINT8_MAX = 255                              # GPS_RAW_INT.satellites_visible: unknown
BATTERY = mav.MAV_SYS_STATUS_SENSOR_BATTERY


@dataclass(frozen=True, slots=True)
class TelemetryContext:
    time_boot_ms: int
    unix_time_s: float
    errors_comm: int        # bad packets received on this link
    drop_rate_comm: int     # bad / all packets received, in 0.01 %
    prearm_ok: bool = False  # the pre-arm checks pass (Autopilot.prearm_failure() is "")


def wrap_2pi(angle_rad: float) -> float:
    return angle_rad % (2.0 * math.pi)


def heading_cdeg(psi_rad: float) -> int:
    return int(round(math.degrees(wrap_2pi(psi_rad)) * 100.0)) % 36000


def ned_velocity(est) -> tuple[float, float]:
    """Ground velocity north, east [m/s] from the body-axis u, v and heading psi."""
    c, s = math.cos(est.psi_rad), math.sin(est.psi_rad)
    return est.u_m_s * c - est.v_m_s * s, est.u_m_s * s + est.v_m_s * c


def battery_mv(volts: float) -> int:
    """A pack voltage in mV (UINT16_MAX: unknown; UINT16_MAX - 1 above its range)."""
    if not math.isfinite(volts):
        return UINT16_MAX
    return max(0, min(int(round(volts * 1000.0)), UINT16_MAX - 1))


def system_state(status: VehicleStatus) -> int:
    """CRITICAL with a failsafe active; ACTIVE while armed in a mode that commands the jets;
    STANDBY disarmed or in a mode whose jets idle (HOLD), as Rover: ground stations offer
    "disarm" (not only an emergency stop) to a vehicle that is not ACTIVE."""
    if status.failsafes:
        return mav.MAV_STATE_CRITICAL
    return mav.MAV_STATE_ACTIVE if status.armed and not modes.idle(status.mode) \
        else mav.MAV_STATE_STANDBY


def heartbeat(status: VehicleStatus, ctx: TelemetryContext):
    return [mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_SURFACE_BOAT, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
        modes.base_mode_flags(status.mode, status.armed), int(status.mode),
        system_state(status), 3)]


def sensor_health_bits(status: VehicleStatus) -> int:
    bits = 0
    for bit, name in SENSOR_BITS.items():
        if getattr(status.health, name):
            bits |= bit
    if status.estimate is not None and status.estimate.healthy and status.health.ahrs:
        bits |= mav.MAV_SYS_STATUS_AHRS      # not while the IMU's own attitude is invalid
    return bits


def geofence_bits(status: VehicleStatus) -> tuple[int, int, int]:
    """SYS_STATUS (present, enabled, health) geofence bits, as ArduPilot sets them."""
    fence = status.fence
    if fence is None:
        return 0, 0, GEOFENCE
    present = GEOFENCE if fence.present else 0
    return present, present if fence.enabled else 0, 0 if fence.breached else GEOFENCE


def battery_bits(status: VehicleStatus) -> tuple[int, int]:
    """SYS_STATUS battery bit (present and enabled, health) as ArduPilot sets them: present
    with a monitored bank, healthy while every bank reads and none has a failsafe."""
    if not status.batteries:
        return 0, 0
    ok = all(b.healthy and b.failsafe == BATTERY_OK for b in status.batteries)
    return BATTERY, BATTERY if ok else 0


def battery_summary(status: VehicleStatus) -> tuple[int, int, int]:
    """SYS_STATUS voltage_battery (mV; UINT16_MAX unknown), current_battery (cA; -1) and
    battery_remaining (%; -1) of the first monitored bank (ArduPilot's primary battery)."""
    if not status.batteries:
        return UINT16_MAX, -1, -1
    b = status.batteries[0]
    return battery_mv(b.voltage_v), current_ca(b.current_a), b.remaining_pct


def current_ca(amps: float) -> int:
    """A current in centiamperes (int16; -1: not measured)."""
    return max(-INT16_MAX, min(int(round(amps * 100.0)), INT16_MAX)) if math.isfinite(amps) else -1


def sys_status(status: VehicleStatus, ctx: TelemetryContext):
    present, enabled, health = geofence_bits(status)
    batt_present, batt_health = battery_bits(status)
    ready = PREARM if ctx.prearm_ok else 0
    return [mav.MAVLink_sys_status_message(
        SENSORS_PRESENT | PREARM | present | batt_present, SENSORS_PRESENT | PREARM | enabled | batt_present,
        sensor_health_bits(status) | health | ready | batt_health, 0, *battery_summary(status),
        min(ctx.drop_rate_comm, 10000), min(ctx.errors_comm, UINT16_MAX), 0, 0, 0, 0)]


def altitude_m(status: VehicleStatus) -> float:
    """The GPS altitude of the newest fix (m; 0 before the first): a boat floats, so it is the
    antenna's height, and the height above home (relative_alt) is 0."""
    return status.gps.alt_m if status.gps is not None else 0.0


def global_position_int(status: VehicleStatus, ctx: TelemetryContext):
    est = status.estimate
    if est is None:
        return []
    vn, ve = ned_velocity(est)
    lat_deg, lon_deg = est.lat_lon_deg
    return [mav.MAVLink_global_position_int_message(
        ctx.time_boot_ms, int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)),
        int(round(altitude_m(status) * 1000.0)), 0,
        int(round(vn * 100)), int(round(ve * 100)), 0, heading_cdeg(est.psi_rad))]


def attitude(status: VehicleStatus, ctx: TelemetryContext):
    est = status.estimate
    if est is None:
        return []
    return [mav.MAVLink_attitude_message(
        ctx.time_boot_ms, 0.0, 0.0, wrap_pi(est.psi_rad), 0.0, 0.0, est.r_rad_s)]


def vfr_hud(status: VehicleStatus, ctx: TelemetryContext):
    est = status.estimate
    if est is None:
        return []
    speed = math.hypot(est.u_m_s, est.v_m_s)
    throttle_pct = int(round(50.0 * (status.motor_port + status.motor_stbd)))
    return [mav.MAVLink_vfr_hud_message(
        speed, speed, int(round(math.degrees(wrap_2pi(est.psi_rad)))) % 360,
        throttle_pct, altitude_m(status), 0.0)]


def satellites(status: VehicleStatus) -> int:
    """Satellites of the newest fix, or UINT8_MAX (MAVLink's "unknown") where the receiver does
    not say (the XSENS's fixes carry no count; an NMEA receiver's GGA does)."""
    fix = status.gps
    return min(fix.num_sats, UINT8_MAX - 1) if fix is not None and fix.num_sats > 0 else UINT8_MAX


def gps_raw_int(status: VehicleStatus, ctx: TelemetryContext):
    """The newest raw fix (position, altitude, satellites, accuracy) with the fix state from the
    GPS health flag; eph the solution's position sigma (cm), velocity and course the
    solution's."""
    est = status.estimate
    fix = mav.GPS_FIX_TYPE_3D_FIX if status.health.gps else mav.GPS_FIX_TYPE_NO_FIX
    raw = status.gps
    lat, lon = (raw.lat_deg, raw.lon_deg) if raw is not None else \
        est.lat_lon_deg if est is not None else (0.0, 0.0)
    h_acc_mm = min(int(round(raw.hacc_m * 1000.0)), UINT32_MAX) if raw is not None else 0
    if est is None:
        return [mav.MAVLink_gps_raw_int_message(
            int(ctx.unix_time_s * 1e6), fix, int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round(altitude_m(status) * 1000.0)), UINT16_MAX, UINT16_MAX, UINT16_MAX,
            UINT16_MAX, satellites(status), 0, h_acc_mm)]
    vn, ve = ned_velocity(est)
    course = math.atan2(ve, vn)
    return [mav.MAVLink_gps_raw_int_message(
        int(ctx.unix_time_s * 1e6), fix, int(round(lat * 1e7)), int(round(lon * 1e7)),
        int(round(altitude_m(status) * 1000.0)), min(int(est.pos_sigma_m * 100), UINT16_MAX - 1),
        UINT16_MAX, int(round(math.hypot(vn, ve) * 100)), heading_cdeg(course), satellites(status),
        0, h_acc_mm)]


def servo_output_raw(status: VehicleStatus, ctx: TelemetryContext):
    """time_usec is a uint32 of microseconds since boot: it wraps every 71.6 minutes, as
    ArduPilot's (before, packing it raised after 71.6 min, every tick: the task failsafe)."""
    port_us, stbd_us = status.pwm_us
    return [mav.MAVLink_servo_output_raw_message(
        (ctx.time_boot_ms * 1000) & UINT32_MAX, 0, port_us, stbd_us, 0, 0, 0, 0, 0, 0)]


def rc_channels(status: VehicleStatus, ctx: TelemetryContext):
    channels = list(status.rc_channels[:18])
    raw = channels + [UINT16_MAX] * (18 - len(channels))
    return [mav.MAVLink_rc_channels_message(ctx.time_boot_ms, len(channels), *raw, 255)]


def home_position(status: VehicleStatus, ctx: TelemetryContext):
    if status.home is None:
        return []
    lat_deg, lon_deg = status.home
    return [mav.MAVLink_home_position_message(
        int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), 0, 0.0, 0.0, 0.0,
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(ctx.unix_time_s * 1e6))]


def mission_current_message(status: VehicleStatus, seq: int | None = None):
    """MISSION_CURRENT of ``status.nav`` (``seq``: a new current item not yet in the status).

    ``total`` as the message defines it: the items without home (item 0), so that the last
    item's seq equals it; UINT16_MAX when there is no mission.
    """
    nav = status.nav
    if nav is None:
        return mav.MAVLink_mission_current_message(0 if seq is None else seq, 0,
                                                   MISSION_STATE_UNKNOWN, 0)
    total = min(nav.mission_total - 1, UINT16_MAX - 1) if nav.mission_total > 0 else UINT16_MAX
    return mav.MAVLink_mission_current_message(
        nav.mission_seq if seq is None else seq, total, nav.mission_state, nav.mission_mode)


def mission_current(status: VehicleStatus, ctx: TelemetryContext):
    return [] if status.nav is None else [mission_current_message(status)]


def _finite_or(value: float, default: float) -> float:
    return value if math.isfinite(value) else default


def bearing_deg(angle_rad: float) -> int:
    """NAV_CONTROLLER_OUTPUT's int16 bearings: whole degrees 0..359, true (compass bearings, as
    ground stations draw them and as VFR_HUD's heading)."""
    return int(round(math.degrees(wrap_2pi(angle_rad)))) % 360


def nav_controller_output(status: VehicleStatus, ctx: TelemetryContext):
    """Path following of AUTO / RTL / LOITER / GUIDED: nav_bearing the desired heading,
    target_bearing and wp_dist to the target point, xtrack_error the signed cross-track
    error (m, + to starboard of the leg), aspd_error the speed error u_d - u (m/s).  Without
    a target (GUIDED on speed/heading setpoints) the distances are 0 and the bearings the
    heading setpoint."""
    nav = status.nav
    if nav is None or not modes.steers_on_estimate(status.mode):
        return []
    nav_bearing = _finite_or(nav.nav_bearing_rad, status.psi_d_rad)
    target_bearing = _finite_or(nav.target_bearing_rad, nav_bearing)
    wp_dist = _finite_or(nav.wp_dist_m, 0.0)
    est = status.estimate
    speed_error = status.u_d_m_s - est.u_m_s if est is not None else 0.0
    return [mav.MAVLink_nav_controller_output_message(
        0.0, 0.0, bearing_deg(nav_bearing), bearing_deg(target_bearing),
        min(int(round(wp_dist)), UINT16_MAX), 0.0, _finite_or(speed_error, 0.0),
        _finite_or(nav.xtrack_m, 0.0))]


def fence_status(status: VehicleStatus, ctx: TelemetryContext):
    """FENCE_STATUS while a fence is stored or enabled; breach_time in ms since boot."""
    fence = status.fence
    if fence is None or not (fence.present or fence.enabled):
        return []
    breach_ms = 0
    if math.isfinite(fence.breach_t_s):
        since_s = ctx.time_boot_ms * 1e-3 - (status.t_s - fence.breach_t_s)
        breach_ms = max(0, min(int(since_s * 1000.0), UINT32_MAX))
    return [mav.MAVLink_fence_status_message(
        int(fence.breached), min(fence.breach_count, UINT16_MAX), fence.breach_type, breach_ms,
        mav.FENCE_MITIGATE_UNKNOWN)]


def system_time(status: VehicleStatus, ctx: TelemetryContext):
    return [mav.MAVLink_system_time_message(int(ctx.unix_time_s * 1e6), ctx.time_boot_ms)]


def ekf_status_report(status: VehicleStatus, ctx: TelemetryContext):
    est = status.estimate
    if est is None:
        return [mav.MAVLink_ekf_status_report_message(mav.EKF_UNINITIALIZED, 0, 0, 0, 0, 0)]
    flags = 0
    if est.healthy:
        flags |= mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ
    if est.healthy and est.gps_ok:
        flags |= mav.EKF_POS_HORIZ_REL | mav.EKF_POS_HORIZ_ABS | mav.EKF_PRED_POS_HORIZ_REL \
            | mav.EKF_PRED_POS_HORIZ_ABS
    pos_ratio = est.pos_sigma_m / EKF_POS_SIGMA_REF_M
    return [mav.MAVLink_ekf_status_report_message(
        flags, pos_ratio, pos_ratio, 0.0, est.psi_sigma_rad / EKF_PSI_SIGMA_REF_RAD, 0.0)]


CHARGE_STATE = {BATTERY_OK: mav.MAV_BATTERY_CHARGE_STATE_OK, BATTERY_LOW: mav.MAV_BATTERY_CHARGE_STATE_LOW,
                BATTERY_CRITICAL: mav.MAV_BATTERY_CHARGE_STATE_CRITICAL}


def battery_status(status: VehicleStatus, ctx: TelemetryContext):
    """One BATTERY_STATUS per monitored bank (id = bank: 0 port, 1 starboard), as ArduPilot
    sends one per monitor: the pack voltage in cell 0 (no cell voltages), current (cA),
    consumed mAh and energy (hJ), remaining %; -1 where not measured.  charge_state from the
    bank's failsafe level (UNHEALTHY while it does not read), fault DEEP_DISCHARGE once it
    reached critical.  Nothing without a monitor (ArduPilot sends none either)."""
    out = []
    for b in status.batteries:
        state = CHARGE_STATE[b.failsafe] if b.healthy else mav.MAV_BATTERY_CHARGE_STATE_UNHEALTHY
        out.append(mav.MAVLink_battery_status_message(
            b.bank, mav.MAV_BATTERY_FUNCTION_PROPULSION, mav.MAV_BATTERY_TYPE_LIPO, INT16_MAX,
            [battery_mv(b.voltage_v)] + [UINT16_MAX] * 9, current_ca(b.current_a),
            int(round(b.consumed_mah)) if math.isfinite(b.consumed_mah) else -1,
            int(round(b.consumed_wh * 36.0)) if math.isfinite(b.consumed_wh) else -1,   # 1 Wh = 36 hJ
            b.remaining_pct, 0, state,
            fault_bitmask=mav.MAV_BATTERY_FAULT_DEEP_DISCHARGE if b.failsafe == BATTERY_CRITICAL else 0))
    return out


def named_value_float(status: VehicleStatus, ctx: TelemetryContext):
    """The setpoints (SP_SPEED m/s, SP_HDG deg), then the controller's diagnostics (adaptive
    estimates, observers), named by ``NAMED_VALUE_NAMES`` (a name not listed there: cut to
    MAVLink's 10 characters)."""
    values = [(SETPOINT_SPEED, status.u_d_m_s),
              (SETPOINT_HEADING, math.degrees(wrap_2pi(status.psi_d_rad)))]
    values += sorted((NAMED_VALUE_NAMES.get(key, key), value)
                     for key, value in status.diagnostics.items())
    return [mav.MAVLink_named_value_float_message(
        ctx.time_boot_ms, name[:NAMED_VALUE_LEN].encode("ascii", "replace"), float(value))
        for name, value in values if math.isfinite(value)]


def current_mode(status: VehicleStatus, ctx: TelemetryContext):
    number = int(status.mode)
    return [mav.MAVLink_current_mode_message(modes.standard_mode(status.mode), number, number)]


def available_modes(status: VehicleStatus, ctx: TelemetryContext, index: int = 0):
    """AVAILABLE_MODES for mode ``index`` (1-based), or every mode for index 0."""
    all_modes = list(ModeNumber)
    chosen = range(1, len(all_modes) + 1) if index == 0 else [index]
    return [mav.MAVLink_available_modes_message(
        len(all_modes), i, modes.standard_mode(all_modes[i - 1]), int(all_modes[i - 1]),
        modes.mode_properties(all_modes[i - 1]), all_modes[i - 1].name.encode("ascii"))
        for i in chosen if 1 <= i <= len(all_modes)]


Builder = Callable[[VehicleStatus, TelemetryContext], list]
BUILDERS: dict[int, Builder] = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    mav.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    mav.MAVLINK_MSG_ID_ATTITUDE: attitude,
    mav.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    mav.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: servo_output_raw,
    mav.MAVLINK_MSG_ID_RC_CHANNELS: rc_channels,
    mav.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    mav.MAVLINK_MSG_ID_SYSTEM_TIME: system_time,
    mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT: ekf_status_report,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: named_value_float,
    mav.MAVLINK_MSG_ID_CURRENT_MODE: current_mode,
    mav.MAVLINK_MSG_ID_AVAILABLE_MODES: available_modes,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: nav_controller_output,
    mav.MAVLINK_MSG_ID_FENCE_STATUS: fence_status,
}

DEFAULT_RATE_HZ: dict[int, float] = {       # what a link streams before anyone asks
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    mav.MAVLINK_MSG_ID_ATTITUDE: 4.0,
    mav.MAVLINK_MSG_ID_VFR_HUD: 2.0,
    mav.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
    mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 1.0,
    mav.MAVLINK_MSG_ID_RC_CHANNELS: 1.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 0.2,
    mav.MAVLINK_MSG_ID_SYSTEM_TIME: 0.2,
    mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 1.0,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 1.0,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: 2.0,
    mav.MAVLINK_MSG_ID_FENCE_STATUS: 1.0,
}

DATA_STREAMS: dict[int, tuple[int, ...]] = {   # legacy REQUEST_DATA_STREAM groups
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: (
        mav.MAVLINK_MSG_ID_SYS_STATUS, mav.MAVLINK_MSG_ID_GPS_RAW_INT,
        mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT, mav.MAVLINK_MSG_ID_MISSION_CURRENT,
        mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, mav.MAVLINK_MSG_ID_FENCE_STATUS),
    mav.MAV_DATA_STREAM_RC_CHANNELS: (
        mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mav.MAVLINK_MSG_ID_RC_CHANNELS),
    mav.MAV_DATA_STREAM_RAW_CONTROLLER: (mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,),
    mav.MAV_DATA_STREAM_POSITION: (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,),
    mav.MAV_DATA_STREAM_EXTRA1: (mav.MAVLINK_MSG_ID_ATTITUDE,),
    mav.MAV_DATA_STREAM_EXTRA2: (mav.MAVLINK_MSG_ID_VFR_HUD,),
    mav.MAV_DATA_STREAM_EXTRA3: (
        mav.MAVLINK_MSG_ID_SYSTEM_TIME, mav.MAVLINK_MSG_ID_BATTERY_STATUS,
        mav.MAVLINK_MSG_ID_HOME_POSITION),
}
DATA_STREAMS[mav.MAV_DATA_STREAM_ALL] = tuple(
    msg_id for group in DATA_STREAMS.values() for msg_id in group)


class StreamScheduler:
    """Which periodic messages are due on one link; intervals set by the ground station."""

    def __init__(self, now_s: float):
        self._interval_s: dict[int, float] = {
            msg_id: 1.0 / hz for msg_id, hz in DEFAULT_RATE_HZ.items()}
        self._next_s: dict[int, float] = dict.fromkeys(self._interval_s, now_s)

    def set_interval(self, msg_id: int, interval_s: float | None, now_s: float) -> None:
        """Stream ``msg_id`` every ``interval_s`` seconds; None stops it."""
        if interval_s is None:
            self._interval_s.pop(msg_id, None)
            self._next_s.pop(msg_id, None)
        else:
            self._interval_s[msg_id] = interval_s
            self._next_s[msg_id] = now_s

    def set_default(self, msg_id: int, now_s: float) -> None:
        hz = DEFAULT_RATE_HZ.get(msg_id)
        self.set_interval(msg_id, None if hz is None else 1.0 / hz, now_s)

    def interval_s(self, msg_id: int) -> float | None:
        return self._interval_s.get(msg_id)

    def due(self, now_s: float) -> list[int]:
        ready = [msg_id for msg_id, t_s in self._next_s.items() if t_s <= now_s]
        for msg_id in ready:
            step = self._interval_s[msg_id]
            next_s = self._next_s[msg_id] + step       # keep the phase ...
            self._next_s[msg_id] = next_s if next_s > now_s else now_s + step  # ... no backlog
        return ready
