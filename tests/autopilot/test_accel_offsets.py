"""INS_ACCOFFS / INS_ACCSCAL: ArduPilot's law f = (f_raw - offset) * scale per axis, applied to
the XSENS samples the EKF uses (``autopilot.inputs.ImuInput``), and nothing changed at 0 / 1."""
from __future__ import annotations

import math

import pytest

from autopilot.accel_offsets import AccelParameters, corrected, is_identity
from autopilot.estimation.ekf import GRAVITY_M_S2, kinematic_acceleration
from autopilot.inputs import ImuInput
from autopilot.parameters import default_registry
from autopilot.errors import ParameterError
from hal.interfaces import ImuSample

G = GRAVITY_M_S2


def sample(ax: float, ay: float, az: float, t_s: float = 1.0, roll_rad: float = 0.0,
           pitch_rad: float = 0.0) -> ImuSample:
    return ImuSample(t_s, roll_rad, pitch_rad, 0.3, 0.001, -0.002, 0.01, ax, ay, az, 7, 70000)


def test_the_law_subtracts_the_offset_then_scales_each_axis():
    p = AccelParameters(INS_ACCOFFS_X=0.2, INS_ACCOFFS_Y=-0.1, INS_ACCOFFS_Z=0.3,
                        INS_ACCSCAL_X=1.1, INS_ACCSCAL_Y=0.9, INS_ACCSCAL_Z=1.05)
    out = corrected(sample(1.2, 0.4, -9.5), p)
    assert out.accel_x_m_s2 == pytest.approx((1.2 - 0.2) * 1.1)        # 1.1, not 1.2*1.1-0.2
    assert out.accel_y_m_s2 == pytest.approx((0.4 + 0.1) * 0.9)
    assert out.accel_z_m_s2 == pytest.approx((-9.5 - 0.3) * 1.05)
    raw = sample(1.2, 0.4, -9.5)
    assert out[:7] == raw[:7] and out[10:] == raw[10:]                  # rates, attitude, time kept


def test_offsets_that_equal_the_bias_make_a_level_boat_at_rest_read_minus_g_down():
    bias = (0.02, -0.015, 0.03)                                          # body FRD, m/s^2
    raw = sample(bias[0], bias[1], -G + bias[2])
    p = AccelParameters(INS_ACCOFFS_X=bias[0], INS_ACCOFFS_Y=bias[1], INS_ACCOFFS_Z=bias[2])
    out = corrected(raw, p)
    assert (out.accel_x_m_s2, out.accel_y_m_s2, out.accel_z_m_s2) == pytest.approx((0.0, 0.0, -G))
    assert kinematic_acceleration(out) == pytest.approx((0.0, 0.0))      # the EKF: no acceleration
    assert kinematic_acceleration(raw) == pytest.approx(bias[:2])        # uncorrected: the bias


def test_the_imu_input_hands_the_ekf_the_sample_itself_at_the_defaults():
    params = default_registry()
    imu_input = ImuInput(params, lambda kind, detail: None)
    assert is_identity(params.view(AccelParameters))
    one, bad = sample(0.1, 0.2, -9.7, 1.01), sample(math.nan, 0, -9.8, 1.02)
    assert imu_input.take([one, bad], [], 1.02) is one                  # the one valid, unchanged
    assert imu_input.take([bad], [], 1.03) is None


def test_the_imu_input_follows_a_parameter_change():
    params = default_registry()
    imu_input = ImuInput(params, lambda kind, detail: None)
    params.set("INS_ACCOFFS_X", 0.25)
    params.set("INS_ACCSCAL_Z", 1.1)
    out = imu_input.take([sample(0.3, 0.0, -9.0)], [], 1.0)
    assert out.accel_x_m_s2 == pytest.approx(0.05) and out.accel_z_m_s2 == pytest.approx(-9.9)
    params.set_many({"INS_ACCOFFS_X": 0.0, "INS_ACCSCAL_Z": 1.0})
    raw = sample(0.3, 0.0, -9.0)
    assert imu_input.take([raw], [], 1.1) is raw


@pytest.mark.parametrize("name, value", [("INS_ACCOFFS_X", 3.6), ("INS_ACCOFFS_Z", -4.0),
                                         ("INS_ACCSCAL_Y", 1.3), ("INS_ACCSCAL_X", 0.7),
                                         ("INS_ACCOFFS_Y", math.nan)])
def test_values_outside_ardupilots_bounds_are_refused(name, value):
    params = default_registry()
    with pytest.raises(ParameterError, match=name):
        params.set(name, value)
    assert params.get(name) == params.spec(name).default


def test_stored_offsets_survive_a_restart_through_the_parameter_file(tmp_path):
    """What a calibration stores is saved in the parameter file; the next start loads it and
    corrects the XSENS samples with it from the first tick."""
    import dataclasses

    from apps.stack import build_params
    from autopilot.config import AutopilotConfig

    config = AutopilotConfig()
    config = dataclasses.replace(config, params=dataclasses.replace(config.params,
                                                                    file=str(tmp_path / "boat.parm")))
    params = build_params(config)
    found = {"INS_ACCOFFS_X": 0.1234, "INS_ACCOFFS_Y": -0.0567, "INS_ACCOFFS_Z": 0.0891}
    params.set_many({**found, "INS_ACCSCAL_X": 1.0, "INS_ACCSCAL_Y": 1.0, "INS_ACCSCAL_Z": 1.0})
    params.save_parm(config.params.file)
    restarted = build_params(config)
    assert [restarted.get(name) for name in found] == pytest.approx(list(found.values()), abs=1e-6)
    out = ImuInput(restarted, lambda kind, detail: None).take([sample(0.1234, -0.0567, -G + 0.0891)], [], 1.0)
    assert (out.accel_x_m_s2, out.accel_y_m_s2, out.accel_z_m_s2) == pytest.approx((0.0, 0.0, -G), abs=1e-6)
