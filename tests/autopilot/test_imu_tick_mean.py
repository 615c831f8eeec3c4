"""The tick's IMU samples as one (``autopilot.inputs.tick_mean``): the newest's time and
attitude, the mean of the rates and accelerations of every valid sample in the tick."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.inputs import ImuInput, tick_mean
from autopilot.parameters import default_registry
from hal.interfaces import ImuSample

IMU_HZ, LOOP_HZ = 100, 50


def sample(t_s: float, gz: float, ax: float = 0.0, yaw: float = 0.3, counter: int = 0) -> ImuSample:
    return ImuSample(t_s, 0.01, -0.02, yaw, 0.001, -0.002, gz, ax, 0.05, -9.8, counter, counter * 100)


def test_two_samples_become_their_mean_rates_at_the_newest_time_and_attitude():
    first, newest = sample(1.00, 0.02, 0.4, yaw=0.30, counter=7), sample(1.01, 0.04, 0.2, yaw=0.31, counter=8)
    out = tick_mean([first, newest])
    assert out.gyro_z_rad_s == pytest.approx(0.03) and out.accel_x_m_s2 == pytest.approx(0.3)
    assert (out.gyro_x_rad_s, out.accel_y_m_s2, out.accel_z_m_s2) == pytest.approx((0.001, 0.05, -9.8))
    assert (out.t_s, out.yaw_rad, out.packet_counter, out.sample_time_fine) == (1.01, 0.31, 8, 800)


def test_a_bad_sample_in_the_tick_is_left_out_of_the_mean():
    imu_input = ImuInput(default_registry(), lambda kind, detail: None)
    bad = sample(1.005, math.nan)
    out = imu_input.take([sample(1.00, 0.02), bad, sample(1.01, 0.04)], [], 1.01)
    assert out.gyro_z_rad_s == pytest.approx(0.03) and out.t_s == 1.01


def test_the_yaw_rate_the_ekf_gets_has_the_noise_of_the_ticks_mean_not_of_one_sample():
    """A boat at rest, a 100 Hz gyro with white noise, a 50 Hz loop: the rate handed on each
    tick has 1/sqrt(2) of one sample's noise (the newest sample alone would keep all of it)."""
    rng = np.random.default_rng(3)
    sigma = math.radians(0.1)
    noise = rng.normal(0.0, sigma, 2 * 2000)
    imu_input = ImuInput(default_registry(), lambda kind, detail: None)
    per_tick = IMU_HZ // LOOP_HZ
    rates = [imu_input.take([sample(k * 0.01, noise[k]) for k in range(i, i + per_tick)], [], i * 0.01).gyro_z_rad_s
             for i in range(0, len(noise), per_tick)]
    assert np.std(rates) == pytest.approx(sigma / math.sqrt(2), rel=0.05)
