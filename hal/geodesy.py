"""WGS-84 geodetic <-> local north-east(-down) conversion about a fixed origin.

Exact (through Earth-centred, Earth-fixed coordinates), not a flat-earth approximation,
so it stays right over the whole operating area and at any latitude.  Heights are
ellipsoidal; the local frame is tangent to the ellipsoid at the origin.
"""
from __future__ import annotations

import math

A_M = 6378137.0                      # WGS-84 semi-major axis
F = 1.0 / 298.257223563              # WGS-84 flattening
E2 = F * (2.0 - F)                   # first eccentricity squared
B_M = A_M * (1.0 - F)                # semi-minor axis
EP2 = (A_M * A_M - B_M * B_M) / (B_M * B_M)  # second eccentricity squared


def ecef_from_geodetic(lat_deg: float, lon_deg: float, h_m: float = 0.0) -> tuple[float, float, float]:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    s, c = math.sin(lat), math.cos(lat)
    n = A_M / math.sqrt(1.0 - E2 * s * s)      # prime-vertical radius of curvature
    return ((n + h_m) * c * math.cos(lon), (n + h_m) * c * math.sin(lon), (n * (1.0 - E2) + h_m) * s)


_EP2_B_M, _E2_A_M = EP2 * B_M, E2 * A_M
_NEAR_POLE_RAD = math.radians(89.0)


def geodetic_from_ecef(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Bowring's method with one refinement: sub-millimetre near the surface."""
    p = math.hypot(x, y)
    lon = math.atan2(y, x)
    theta = math.atan2(z * A_M, p * B_M)
    lat = math.atan2(z + _EP2_B_M * math.sin(theta) ** 3, p - _E2_A_M * math.cos(theta) ** 3)
    for _ in range(2):
        s = math.sin(lat)
        n = A_M / math.sqrt(1.0 - E2 * s * s)
        h = p / math.cos(lat) - n if abs(lat) < _NEAR_POLE_RAD else z / s - n * (1.0 - E2)
        lat = math.atan2(z, p * (1.0 - E2 * n / (n + h)))
    s = math.sin(lat)
    n = A_M / math.sqrt(1.0 - E2 * s * s)
    h = p / math.cos(lat) - n if abs(lat) < _NEAR_POLE_RAD else z / s - n * (1.0 - E2)
    return math.degrees(lat), math.degrees(lon), h


_PI, _TWO_PI = math.pi, 2.0 * math.pi


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi) (heading differences, innovations, errors)."""
    return (angle_rad + _PI) % _TWO_PI - _PI


class LocalFrame:
    """North-east-down frame tangent to WGS-84 at (lat0, lon0, h0)."""

    def __init__(self, lat0_deg: float, lon0_deg: float, h0_m: float = 0.0) -> None:
        if not (-90.0 <= lat0_deg <= 90.0 and -180.0 <= lon0_deg <= 180.0):
            raise ValueError(f"origin ({lat0_deg}, {lon0_deg}) is not a latitude/longitude in degrees")
        self.lat0_deg, self.lon0_deg, self.h0_m = lat0_deg, lon0_deg, h0_m
        self._x0, self._y0, self._z0 = ecef_from_geodetic(lat0_deg, lon0_deg, h0_m)
        lat, lon = math.radians(lat0_deg), math.radians(lon0_deg)
        self._sl, self._cl = math.sin(lat), math.cos(lat)
        self._so, self._co = math.sin(lon), math.cos(lon)

    def to_ned(self, lat_deg: float, lon_deg: float, h_m: float = 0.0) -> tuple[float, float, float]:
        x, y, z = ecef_from_geodetic(lat_deg, lon_deg, h_m)
        dx, dy, dz = x - self._x0, y - self._y0, z - self._z0
        sl, cl, so, co = self._sl, self._cl, self._so, self._co
        north = -sl * co * dx - sl * so * dy + cl * dz
        east = -so * dx + co * dy
        up = cl * co * dx + cl * so * dy + sl * dz
        return north, east, -up

    def to_geodetic(self, north_m: float, east_m: float, down_m: float = 0.0) -> tuple[float, float, float]:
        sl, cl, so, co = self._sl, self._cl, self._so, self._co
        up = -down_m
        dx = -sl * co * north_m - so * east_m + cl * co * up
        dy = -sl * so * north_m + co * east_m + cl * so * up
        dz = cl * north_m + sl * up
        return geodetic_from_ecef(self._x0 + dx, self._y0 + dy, self._z0 + dz)
