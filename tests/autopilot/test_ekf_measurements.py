"""The EKF's measurement side by the Kalman formulas: the GPS position's innovation, its
Mahalanobis distance with the fix's accuracy (floored) as the noise, the update it makes, and
what ``estimate`` reports of the state; the state setter keeps a heading given as integers."""
import math

import numpy as np
import pytest

from autopilot.estimation import NavigationEkf
from autopilot.estimation import ekf as ekf_mod
from autopilot.estimation.ekf import BG, DIM_X, E, N, PSI, R, U, V
from hal.geodesy import LocalFrame
from hal.interfaces import GpsFix

FRAME = LocalFrame(26.0937, -80.1109)


def test_the_mahalanobis_distance_of_a_2_vector():
    rng = np.random.default_rng(3)
    for _ in range(50):
        A = rng.normal(size=(2, 2))
        S = A @ A.T + 0.5 * np.eye(2)
        y = rng.normal(size=2) * 3.0
        expected = float(y @ np.linalg.solve(S, y))
        assert ekf_mod._nis2(y[0], y[1], S[0, 0], S[0, 1], S[1, 1]) == pytest.approx(expected, rel=1e-9)


def fix(t, north_m, east_m, hacc_m):
    lat, lon, _ = FRAME.to_geodetic(north_m, east_m)
    return GpsFix(t, lat, lon, 0.0, math.nan, math.nan, True, num_sats=10, hacc_m=hacc_m, vel_ok=False)


@pytest.mark.parametrize("hacc_m, sigma_m", [(3.0, 3.0), (0.4, 1.0)])      # floored at 1 m
def test_a_gps_position_update_is_the_kalman_update_with_the_fixs_accuracy(hacc_m, sigma_m):
    ekf = NavigationEkf(FRAME)
    ekf.predict(0.0, None)
    ekf.update_gps(fix(0.0, 0.0, 0.0, hacc_m))           # the first fix initialises (a reset)
    P = np.eye(DIM_X) * 0.01
    P[N, N], P[E, E], P[N, E], P[E, N] = 16.0, 9.0, 2.0, 2.0
    ekf.P = P
    x = ekf.x
    z = np.array([6.0, -4.0])
    assert ekf.update_gps(fix(0.0, *z, hacc_m))
    y = z - x[[N, E]]
    S = P[np.ix_([N, E], [N, E])] + sigma_m ** 2 * np.eye(2)
    innovation = ekf.innovations["gps_pos"]
    assert innovation.residual == pytest.approx(tuple(y), abs=1e-6)
    assert innovation.nis == pytest.approx(float(y @ np.linalg.solve(S, y)), rel=1e-6)
    K = P[:, [N, E]] @ np.linalg.inv(S)
    np.testing.assert_allclose(ekf.x, x + K @ y, atol=1e-6)


def test_the_estimate_reports_the_state_its_sigmas_and_the_filter_time():
    ekf = NavigationEkf(FRAME)
    assert ekf.estimate().t_s == 0.0                      # no time yet
    ekf.predict(12.5, None)
    ekf.x = [30.0, -40.0, 0.5, 1.2, -0.3, 0.05, 0.002, 0.0, 0.0]
    P = np.eye(DIM_X) * 0.01
    P[N, N], P[E, E], P[N, E], P[E, N], P[PSI, PSI] = 4.0, 5.0, 1.5, 1.5, 0.0025
    ekf.P = P
    est = ekf.estimate()
    assert est.t_s == 12.5 and ekf.estimate(13.0).t_s == 13.0
    assert (est.north_m, est.east_m, est.psi_rad) == (30.0, -40.0, 0.5)
    assert (est.u_m_s, est.v_m_s, est.r_rad_s, est.gyro_bias_rad_s) == (1.2, -0.3, 0.05, 0.002)
    assert est.pos_sigma_m == pytest.approx(3.0) and est.psi_sigma_rad == pytest.approx(0.05)
    lat, lon, _ = FRAME.to_geodetic(30.0, -40.0)
    assert est.lat_lon_deg == (pytest.approx(lat, abs=1e-12), pytest.approx(lon, abs=1e-12))


def test_a_state_given_as_integers_keeps_its_wrapped_heading():
    ekf = NavigationEkf(FRAME)
    ekf.x = [0, 0, 4, 1, 0, 0, 0, 0, 0]
    assert ekf.x[PSI] == pytest.approx(4.0 - 2.0 * math.pi)
    assert ekf.x.dtype == np.float64
