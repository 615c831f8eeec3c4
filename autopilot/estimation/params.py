"""Noise, gating and health parameters of the navigation EKF.

Defaults describe the WAM-V USV14 sensor suite (XSENS MTi-G IMU/GPS at 100 Hz / 4 Hz,
tilt-compensated compass at 10 Hz with 0.1 deg resolution, GPS about 2 m accuracy).
Every value is checked on construction; a bad one raises ParameterError naming the field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from autopilot.errors import ParameterError

# Chi-square quantiles (99.9 %) for gating innovations of 1 and 2 degrees of freedom.
CHI2_999_1DOF = 10.828
CHI2_999_2DOF = 13.816


@dataclass(frozen=True)
class EkfParams:
    """Parameters of ``NavigationEkf``.  Units are in the names; angles in radians."""

    # --- process noise: IMU-driven propagation (one IMU sample per predict step)
    accel_noise_m_s2: float = 0.05          # accel noise + model error driving u, v, m/s^2 per sqrt(Hz)
    gyro_noise_rad_s: float = math.radians(0.1)    # std of one gyro sample
    gyro_bias_walk_rad_s_rt_s: float = math.radians(0.002)  # gyro bias random walk, rad/s per sqrt(s)
    accel_bias_walk_m_s2_rt_s: float = 0.001        # accelerometer bias random walk, m/s^2 per sqrt(s)
    pos_walk_m_rt_s: float = 0.05           # unmodelled position motion (lever arm, current), m per sqrt(s)
    # --- process noise when the IMU is stale (constant-rate propagation)
    stale_accel_m_s2: float = 0.5           # white acceleration driving u, v, m/s^2 per sqrt(Hz)
    stale_yaw_accel_rad_s2: float = math.radians(5.0)   # white yaw acceleration driving r
    # --- measurement noise
    gps_pos_sigma_floor_m: float = 1.0      # position sigma used = max(fix.hacc_m, this floor)
    gps_vel_sigma_m_s: float = 0.05         # per-axis std of GPS north/east velocity
    compass_sigma_rad: float = math.radians(0.25)  # compass noise incl. 0.1 deg quantisation
    # --- gating (chi-square thresholds on the Mahalanobis distance squared)
    gps_pos_gate_chi2: float = CHI2_999_2DOF
    gps_vel_gate_chi2: float = CHI2_999_2DOF
    compass_gate_chi2: float = CHI2_999_1DOF
    gps_reset_count: int = 20               # consecutive rejected fixes before a forced reset ...
    gps_reset_after_s: float = 10.0         # ... that also span at least this long
    # --- timing and health
    gps_timeout_s: float = 0.8              # no accepted fix for longer -> gps_ok False (3 missed 4 Hz
                                            # fixes: a loss is flagged < 1 s after the last good fix)
    imu_timeout_s: float = 0.1              # IMU sample older than this -> stale propagation
    max_step_s: float = 0.05                # longer predict intervals are split into sub-steps
    converge_pos_sigma_m: float = 5.0       # start-up: converged once both sigmas are below ...
    converge_psi_sigma_rad: float = math.radians(2.0)
    max_pos_sigma_m: float = 15.0           # healthy only while position sigma stays below this
    max_psi_sigma_rad: float = math.radians(5.0)    # ... and heading sigma below this
    # --- initial uncertainty (before the first fix / heading)
    init_pos_sigma_m: float = 100.0
    init_psi_sigma_rad: float = math.pi
    init_vel_sigma_m_s: float = 2.0
    init_r_sigma_rad_s: float = math.radians(10.0)
    init_gyro_bias_sigma_rad_s: float = math.radians(0.5)
    init_accel_bias_sigma_m_s2: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"EkfParams.{f.name}={value!r} is not a number")
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"EkfParams.{f.name}={value!r} must be finite and > 0")
        if not isinstance(self.gps_reset_count, int):
            raise ParameterError(f"EkfParams.gps_reset_count={self.gps_reset_count!r} must be an integer")
        if self.converge_pos_sigma_m > self.max_pos_sigma_m:
            raise ParameterError("EkfParams.converge_pos_sigma_m must not exceed max_pos_sigma_m")
        if self.converge_psi_sigma_rad > self.max_psi_sigma_rad:
            raise ParameterError("EkfParams.converge_psi_sigma_rad must not exceed max_psi_sigma_rad")
