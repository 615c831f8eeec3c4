"""hal.geodesy: exact WGS-84 <-> local NED about an origin."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hal.geodesy import A_M, B_M, LocalFrame, ecef_from_geodetic, geodetic_from_ecef


def test_one_arc_minute_of_latitude_at_26_north_is_1846_5_m():
    frame = LocalFrame(25.0 + 59.5 / 60.0, -80.1)
    north, east, down = frame.to_ned(26.0 + 0.5 / 60.0, -80.1)
    assert north == pytest.approx(1846.47, abs=0.05)
    assert abs(east) < 1e-6
    assert down == pytest.approx(north ** 2 / (2 * 6.37e6), rel=0.02)   # the ellipsoid falls away


def test_one_arc_minute_of_longitude_at_26_north_is_n_cos_lat():
    north, east, _ = LocalFrame(26.0, -80.0).to_ned(26.0, -80.0 + 1.0 / 60.0)
    assert east == pytest.approx(1668.63, abs=0.05)
    assert north == pytest.approx(0.106, abs=0.01)    # the parallel curves north of the tangent east


def test_ecef_of_reference_points():
    assert ecef_from_geodetic(0.0, 0.0) == pytest.approx((A_M, 0.0, 0.0))
    assert ecef_from_geodetic(0.0, 90.0) == pytest.approx((0.0, A_M, 0.0), abs=1e-6)
    assert ecef_from_geodetic(90.0, 0.0) == pytest.approx((0.0, 0.0, B_M), abs=1e-6)
    assert geodetic_from_ecef(0.0, 0.0, B_M + 10.0) == pytest.approx((90.0, 0.0, 10.0), abs=1e-6)


def test_origin_maps_to_zero_and_height_to_down():
    frame = LocalFrame(26.0937, -80.1109, 3.0)
    assert frame.to_ned(26.0937, -80.1109, 3.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    assert frame.to_ned(26.0937, -80.1109, 13.0) == pytest.approx((0.0, 0.0, -10.0), abs=1e-6)


@pytest.mark.parametrize("origin", [(95.0, 0.0), (0.0, 181.0), (-91.0, 10.0)])
def test_bad_origin_raises_value_error(origin):
    with pytest.raises(ValueError, match="latitude/longitude"):
        LocalFrame(*origin)


@settings(max_examples=200, deadline=None)
@given(lat0=st.floats(-88.0, 88.0), lon0=st.floats(-180.0, 180.0),
       north=st.floats(-20e3, 20e3), east=st.floats(-20e3, 20e3), down=st.floats(-100.0, 100.0))
def test_round_trip_ned_geodetic_ned(lat0, lon0, north, east, down):
    frame = LocalFrame(lat0, lon0)
    lat, lon, h = frame.to_geodetic(north, east, down)
    assert frame.to_ned(lat, lon, h) == pytest.approx((north, east, down), abs=1e-3)


@settings(max_examples=200, deadline=None)
@given(lat=st.floats(-90.0, 90.0), lon=st.floats(-179.999, 179.999), h=st.floats(-500.0, 10e3))
def test_round_trip_geodetic_ecef_geodetic(lat, lon, h):
    lat2, lon2, h2 = geodetic_from_ecef(*ecef_from_geodetic(lat, lon, h))
    assert lat2 == pytest.approx(lat, abs=1e-9)
    assert h2 == pytest.approx(h, abs=1e-3)
    if abs(lat) < 89.999:                               # longitude is undefined at the pole
        assert math.cos(math.radians(lon2 - lon)) == pytest.approx(1.0, abs=1e-12)


def test_distance_is_preserved_by_the_tangent_frame():
    """A 1 km offset in any direction comes back as a 1 km (chord) from the origin."""
    frame = LocalFrame(45.0, 7.0)
    for bearing_deg in range(0, 360, 30):
        b = math.radians(bearing_deg)
        lat, lon, h = frame.to_geodetic(1000.0 * math.cos(b), 1000.0 * math.sin(b), 0.0)
        x0, y0, z0 = ecef_from_geodetic(45.0, 7.0)
        x, y, z = ecef_from_geodetic(lat, lon, h)
        assert math.dist((x0, y0, z0), (x, y, z)) == pytest.approx(1000.0, abs=1e-6)
