"""Modes and the read-only vehicle status the autopilot publishes every tick.

The ground link (MAVLink) and the logs read ``VehicleStatus``; they change the vehicle
only through the ``Autopilot`` command methods.  Mode numbers are ArduPilot Rover's, so
that MAVProxy, QGroundControl and MAVSDK decode them for a boat with
``MAV_AUTOPILOT_ARDUPILOTMEGA``; TEST (open-loop identification manoeuvres) has no Rover
equivalent and uses a number Rover leaves free.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field


class Mode(enum.IntEnum):
    MANUAL = 0   # RC / ground-station sticks, differential mixing
    HOLD = 4     # motors idle (armed) or off (disarmed)
    AUTO = 10    # course hold: speed + heading setpoint
    GUIDED = 15  # setpoints streamed by the ground station
    TEST = 20    # open-loop manoeuvres of the paper: acceleration and zig-zag tests


@dataclass(frozen=True, slots=True)
class Estimate:
    """Navigation solution (EKF), local north-east frame from the configured origin."""

    t_s: float
    north_m: float
    east_m: float
    lat_deg: float
    lon_deg: float
    psi_rad: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float
    gyro_bias_rad_s: float
    pos_sigma_m: float
    psi_sigma_rad: float
    healthy: bool
    gps_ok: bool


@dataclass(frozen=True, slots=True)
class SensorHealth:
    imu: bool
    gps: bool
    compass: bool
    rc: bool
    motors: bool


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    t_s: float
    mode: Mode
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
    home: tuple[float, float] | None = None   # lat, lon deg
    battery_v: float | None = None
