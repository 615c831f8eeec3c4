"""The read-only vehicle status the autopilot publishes every tick.

The ground link (MAVLink) and the logs read ``VehicleStatus``; they change the vehicle
only through the ``Autopilot`` command methods.  ``mode`` is the mode's number
(``autopilot.modes.ModeNumber``: ArduPilot Rover's numbers).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from hal.geodesy import LocalFrame
from hal.interfaces import GpsFix


class Estimate(NamedTuple):
    """Navigation solution (EKF) in the filter's local north-east ``frame``.

    Latitude and longitude (``lat_lon_deg``) are worked out from the local position when asked
    for: the link wants them a few times a second and the tick that makes the estimate never, so
    a geodetic conversion at the loop rate would be work for nobody."""

    t_s: float
    north_m: float
    east_m: float
    psi_rad: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float
    gyro_bias_rad_s: float
    pos_sigma_m: float
    psi_sigma_rad: float
    healthy: bool
    gps_ok: bool
    frame: LocalFrame

    @property
    def lat_lon_deg(self) -> tuple[float, float]:
        lat_deg, lon_deg, _ = self.frame.to_geodetic(self.north_m, self.east_m, 0.0)
        return lat_deg, lon_deg


@dataclass(frozen=True, slots=True)
class SensorHealth:
    imu: bool
    gps: bool
    compass: bool
    rc: bool
    motors: bool
    ahrs: bool = True        # the IMU's own attitude is valid (its filter converged)


# MISSION_CURRENT.mission_state values (MAVLink MISSION_STATE)
MISSION_STATE_UNKNOWN, MISSION_STATE_NO_MISSION, MISSION_STATE_NOT_STARTED = 0, 1, 2
MISSION_STATE_ACTIVE, MISSION_STATE_PAUSED, MISSION_STATE_COMPLETE = 3, 4, 5


@dataclass(frozen=True, slots=True)
class NavStatus:
    """Navigation of the last tick: the mission's progress and the path-following geometry.

    ``xtrack_m`` is the signed cross-track error of the leg being followed (positive: the boat
    is to starboard of the path, looking along it); the bearings are true, radians.  The leg
    and target fields are NaN when no leg is being followed (HOLD, MANUAL, TEST, GUIDED with
    speed/heading setpoints).  ``reached_seq`` is the last mission item reached (-1: none).
    """

    mission_seq: int            # current mission item (MISSION_CURRENT.seq)
    mission_total: int          # items in the stored mission
    mission_state: int          # MISSION_STATE_*
    mission_mode: int           # 1: AUTO flying the mission, 2: suspended (other mode), 0 unknown
    reached_seq: int
    target_lat_deg: float
    target_lon_deg: float
    wp_dist_m: float            # to the target point
    xtrack_m: float
    nav_bearing_rad: float      # desired heading the guidance asks of the controller
    target_bearing_rad: float   # bearing from the boat to the target point


@dataclass(frozen=True, slots=True)
class FenceStatus:
    """Geofence state (FENCE_STATUS, SYS_STATUS geofence bits)."""

    enabled: bool
    present: bool               # a fence is stored
    breached: bool
    breach_count: int
    breach_type: int            # FENCE_BREACH: 0 none, 3 boundary
    breach_t_s: float           # time of the last breach (NaN: never)


# BatteryStatus.failsafe: the bank's battery failsafe level (ArduPilot's, it only ever rises)
BATTERY_OK, BATTERY_LOW, BATTERY_CRITICAL = 0, 1, 2


@dataclass(frozen=True, slots=True)
class BatteryStatus:
    """One monitored battery bank (BATTERY_STATUS, SYS_STATUS); bank 0 feeds the port pod.

    NaN where the bank's monitor does not measure it (no current sensor: current, consumed);
    ``remaining_pct`` -1 when unknown.  ``healthy``: a reading came within the timeout."""

    bank: int
    healthy: bool
    voltage_v: float            # filtered terminal voltage
    resting_v: float            # with the sag of the present current removed
    current_a: float
    consumed_mah: float         # since the start
    consumed_wh: float
    remaining_pct: int
    failsafe: int               # BATTERY_OK | BATTERY_LOW | BATTERY_CRITICAL
    scaling: float = 1.0        # the thrust scaling's factor on this bank's jet (1: none)


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    t_s: float
    mode: int                    # autopilot.modes.ModeNumber
    armed: bool
    estimate: Estimate | None
    u_d_m_s: float
    psi_d_rad: float
    motor_port: float            # 0..1 as sent
    motor_stbd: float
    pwm_us: tuple[int, int]      # pulse widths sent to port, stbd
    rc_channels: tuple[int, ...]
    health: SensorHealth
    failsafes: tuple[str, ...]   # active failsafe names
    controller: str
    diagnostics: dict[str, float] = field(default_factory=dict)
    home: tuple[float, float] | None = None   # lat, lon deg (RTL's target; DO_SET_HOME moves it)
    nav: NavStatus | None = None
    fence: FenceStatus | None = None
    gps: GpsFix | None = None    # the newest valid GPS fix (altitude, satellites: GPS_RAW_INT)
    batteries: tuple[BatteryStatus, ...] = ()   # the monitored banks (none: no monitor)
