"""Sensor error models of the SITL and the fault-injection descriptions.

Every random draw comes from one ``numpy.random.Generator`` (seeded by the SITL's
``seed``), taken in blocks so the per-sample cost stays small.  Defaults
(:class:`SensorModel`), chosen to match the trials ("GPS accuracy about 2 m, compass
resolution 0.1 deg") and an MTi-G class IMU:

* GPS position: per-axis first-order Gauss-Markov error (1-sigma ``gps_markov_sigma_m``
  = 1.0 m, time constant 60 s; started from its stationary distribution) plus white
  noise 0.3 m per axis -> horizontal RMS error about 1.5 m, 95 % radius about 2.6 m.
  Velocity: white noise 0.05 m/s per axis.  4 Hz.
* Compass: true heading + white noise 0.2 deg, quantised to 0.1 deg.  10 Hz.
* Gyro: white noise 0.1 deg/s per sample, constant bias per axis drawn uniformly in
  +-0.5 deg/s, quantised to 0.01 deg/s.  Accelerometer: white noise 0.02 m/s^2 and a
  constant bias drawn in +-0.02 m/s^2 per axis.  MTi's own roll/pitch: 0.1 deg noise;
  its yaw: noise 0.3 deg and a constant offset drawn in +-1 deg (its magnetometer).
  100 Hz.

Faults (``FAULT_EFFECTS``, ``KIND@T[:DURATION_S]`` on the command lines): gps-loss,
gps-glitch, compass-freeze, imu-stale, imu-filter-invalid, nan-imu, nmea-empty, and imu-,
compass-, gps-, rc- and motors-unplug.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FAULT_KINDS = ("gps-loss", "gps-glitch", "compass-freeze", "imu-stale", "imu-filter-invalid",
               "nan-imu", "nmea-empty",
               "imu-unplug", "compass-unplug", "gps-unplug", "rc-unplug", "motors-unplug")
FAULT_EFFECTS = {
    "gps-loss": "no GNSS fields, status word without fix, NMEA fix invalid",
    "gps-glitch": f"the GPS position jumps by {20.0:g} m",
    "compass-freeze": "heading sentences repeat the last value",
    "imu-stale": "no inertial MTData2 (GNSS still arrives in GNSS-only frames)",
    "imu-filter-invalid": "the MTi's status says its filter is not valid (orientation unusable)",
    "nan-imu": "inertial MTData2 frames carry a NaN rate of turn (good checksum)",
    "nmea-empty": "every second HDT has an empty heading; RMC/VTG an empty course; every "
                  "fourth GGA an empty satellite count",
    "imu-unplug": "the XSENS adapter vanishes (its port fails, reopening fails) and returns",
    "compass-unplug": "the compass adapter vanishes and returns",
    "gps-unplug": "the NMEA GPS adapter vanishes and returns (needs the NMEA GPS)",
    "rc-unplug": "the SBUS adapter vanishes and returns",
    "motors-unplug": "the Maestro vanishes and returns (the ESCs lose their signal: jets stop)",
}
UNPLUG_FAULTS = {"imu-unplug": "xsens", "compass-unplug": "compass", "gps-unplug": "gps",
                 "rc-unplug": "rc", "motors-unplug": "motors"}   # fault -> SITL link
GLITCH_JUMP_M = 20.0


@dataclass(frozen=True, slots=True)
class SensorModel:
    imu_rate_hz: float = 100.0
    gps_rate_hz: float = 4.0
    compass_rate_hz: float = 10.0
    rc_rate_hz: float = 70.0
    gps_markov_sigma_m: float = 1.0
    gps_markov_tau_s: float = 60.0
    gps_white_sigma_m: float = 0.3
    gps_vel_sigma_m_s: float = 0.05
    compass_noise_deg: float = 0.2
    compass_resolution_deg: float = 0.1
    gyro_noise_deg_s: float = 0.1
    gyro_bias_max_deg_s: float = 0.5
    gyro_resolution_deg_s: float = 0.01
    accel_noise_m_s2: float = 0.02
    accel_bias_max_m_s2: float = 0.02
    attitude_noise_deg: float = 0.1
    mti_yaw_noise_deg: float = 0.3
    mti_yaw_offset_max_deg: float = 1.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"SensorModel.{name}={value!r} must be finite and >= 0")
        for name in ("imu_rate_hz", "gps_rate_hz", "compass_rate_hz", "rc_rate_hz", "gps_markov_tau_s"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"SensorModel.{name} must be > 0")


@dataclass(frozen=True, slots=True)
class Fault:
    """A fault from ``t_s`` for ``duration_s`` seconds (None: to the end of the run)."""

    kind: str
    t_s: float
    duration_s: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault kind {self.kind!r}; known: {', '.join(FAULT_KINDS)}")
        if not (math.isfinite(self.t_s) and self.t_s >= 0.0):
            raise ValueError(f"fault {self.kind}: start time {self.t_s!r} must be >= 0 s")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"fault {self.kind}: duration {self.duration_s!r} must be > 0 s")

    @property
    def end_s(self) -> float:
        return math.inf if self.duration_s is None else self.t_s + self.duration_s

    def active(self, t_s: float) -> bool:
        return self.t_s <= t_s < self.end_s

    def __str__(self) -> str:
        return f"{self.kind}@{self.t_s:g}" + ("" if self.duration_s is None else f":{self.duration_s:g}")


def parse_fault(text: str) -> Fault:
    """``KIND@T[:DURATION_S]``, e.g. ``gps-loss@30:20``; ValueError naming what is wrong."""
    kind, at, rest = text.strip().partition("@")
    if not at or not rest:
        raise ValueError(f"fault {text!r}: expected KIND@T[:DURATION_S], e.g. gps-loss@30:20")
    start, colon, duration = rest.partition(":")
    try:
        t_s = float(start)
        duration_s = float(duration) if colon else None
    except ValueError:
        raise ValueError(f"fault {text!r}: T and DURATION_S must be numbers of seconds") from None
    return Fault(kind, t_s, duration_s)


class Normals:
    """Standard normal draws from a Generator, fetched in blocks."""

    BLOCK = 4096

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._block: list[float] = []
        self._i = 0

    def __call__(self) -> float:
        if self._i >= len(self._block):
            self._block = self.rng.standard_normal(self.BLOCK).tolist()
            self._i = 0
        self._i += 1
        return self._block[self._i - 1]

    def take(self, k: int) -> list[float]:
        """The next ``k`` draws (the same sequence as ``k`` calls)."""
        i = self._i
        if i + k > len(self._block):
            self._block = self._block[i:] + self.rng.standard_normal(self.BLOCK).tolist()
            i = 0
        self._i = i + k
        return self._block[i:i + k]


def quantise(value: float, step: float) -> float:
    return round(value / step) * step if step > 0.0 else value


class SensorErrors:
    """The error state of every simulated sensor (biases, correlated GPS error)."""

    def __init__(self, model: SensorModel, rng: np.random.Generator) -> None:
        self.model = model
        self.rng = rng
        self.normal = Normals(rng)
        m = model
        self.gyro_bias_rad_s = tuple(math.radians(b) for b in
                                     rng.uniform(-m.gyro_bias_max_deg_s, m.gyro_bias_max_deg_s, 3))
        self.accel_bias_m_s2 = tuple(rng.uniform(-m.accel_bias_max_m_s2, m.accel_bias_max_m_s2, 3).tolist())
        self.mti_yaw_offset_deg = float(rng.uniform(-m.mti_yaw_offset_max_deg, m.mti_yaw_offset_max_deg))
        self.gps_markov_ne = [m.gps_markov_sigma_m * self.normal(), m.gps_markov_sigma_m * self.normal()]
        self.glitch_bearing_rad = float(rng.uniform(0.0, 2.0 * math.pi))
        self._gyro_sigma_step = (math.radians(m.gyro_noise_deg_s), math.radians(m.gyro_resolution_deg_s))

    def gps_position_error(self, dt_s: float) -> tuple[float, float]:
        """Advance the Gauss-Markov error by ``dt_s`` and add white noise: (dn, de) m."""
        m = self.model
        a = math.exp(-dt_s / m.gps_markov_tau_s)
        b = m.gps_markov_sigma_m * math.sqrt(1.0 - a * a)
        g = self.gps_markov_ne
        g[0] = a * g[0] + b * self.normal()
        g[1] = a * g[1] + b * self.normal()
        return (g[0] + m.gps_white_sigma_m * self.normal(), g[1] + m.gps_white_sigma_m * self.normal())

    def glitch_offset(self) -> tuple[float, float]:
        return (GLITCH_JUMP_M * math.cos(self.glitch_bearing_rad), GLITCH_JUMP_M * math.sin(self.glitch_bearing_rad))

    def gps_velocity(self, v_north: float, v_east: float) -> tuple[float, float]:
        s = self.model.gps_vel_sigma_m_s
        return v_north + s * self.normal(), v_east + s * self.normal()

    def compass_deg(self, heading_rad: float) -> float:
        m = self.model
        return quantise(math.degrees(heading_rad) + m.compass_noise_deg * self.normal(),
                        m.compass_resolution_deg) % 360.0

    def gyro(self, p: float, q: float, r: float) -> tuple[float, float, float]:
        """Body FRD rates in, measured FRD rates out (noise, bias, quantisation)."""
        sigma, step = self._gyro_sigma_step
        bx, by, bz = self.gyro_bias_rad_s
        n0, n1, n2 = self.normal.take(3)
        return (quantise(p + bx + sigma * n0, step), quantise(q + by + sigma * n1, step),
                quantise(r + bz + sigma * n2, step))

    def accel(self, fx: float, fy: float, fz: float) -> tuple[float, float, float]:
        s = self.model.accel_noise_m_s2
        bx, by, bz = self.accel_bias_m_s2
        n0, n1, n2 = self.normal.take(3)
        return fx + bx + s * n0, fy + by + s * n1, fz + bz + s * n2

    def attitude_deg(self, roll_deg: float, pitch_deg: float, heading_deg: float) -> tuple[float, float, float]:
        m = self.model
        n0, n1, n2 = self.normal.take(3)
        return (roll_deg + m.attitude_noise_deg * n0, pitch_deg + m.attitude_noise_deg * n1,
                heading_deg + self.mti_yaw_offset_deg + m.mti_yaw_noise_deg * n2)
