"""The fault matrix (trials/faults.py): it covers every SITL fault kind, and one short cell
end to end (the scripted ground station over real UDP, the failsafe, the operator's resume)."""
import pytest

from hal.sitl_sensors import FAULT_KINDS
from trials import faults


def test_every_sitl_fault_kind_is_a_row_and_every_failsafe_has_its_timeout():
    assert set(FAULT_KINDS) <= {f.sitl_kind for f in faults.FAULTS}
    assert {"gcs-loss", "flood", "motors-lost"} <= set(faults.FAULTS_BY_NAME)
    for f in faults.FAULTS:
        assert (f.expects is None) == (not f.timeout) or f.expects == "motors"


def test_an_imu_stall_cell_raises_the_failsafe_clears_and_the_operator_resumes():
    fault = faults.FAULTS_BY_NAME["imu-stale"]
    record, trace = faults.fly("setpoint", fault, seed=0, end_s=48.0)
    verdict = faults.check(record, trace, None, fault)
    assert not record["crash"] and not record["task_errors"] and not record["sync_timeouts"]
    assert record["pwm_checked"] > 4000 and record["pwm_out_of_bounds"] == 0
    assert 0.0 < verdict["latency_s"] <= 0.2 + faults.LATENCY_MARGIN_S      # FS_IMU_TIMEOUT
    assert 0.0 <= verdict["cleared_s"] <= 0.1
    (stop,) = record["interruptions"]
    assert stop["mode"] == "HOLD" and "failsafe imu" in stop["why"]
    assert 40.0 + faults.OPERATOR_DELAY_S <= record["resume_s"] <= 40.0 + faults.OPERATOR_DELAY_S + 0.2
    assert record["final_mode"] == "GUIDED" and set(record["acks"]["denied"]) <= {"arm"}


def test_errors_after_count_on_the_legs_not_in_the_turn_to_a_stepped_heading():
    """A heading step (wheel-over point) is steady at once while the boat still turns to it:
    those seconds are a turn, not a leg, and stay out of the recovery figures."""
    dt, trace = 0.02, faults.Trace()
    for k in range(3000):                        # 60 s: step to 90 deg at 20 s, turn 8 deg/s
        t = k * dt
        psi = 0.0 if t < 20.0 else min(90.0, 8.0 * (t - 20.0))
        trace.t.append(t)
        trace.psi_d.append(0.0 if t < 20.0 else 1.5707963)
        trace.heading_err.append(abs((90.0 if t >= 20.0 else 0.0) - psi))
        trace.speed_err.append(0.01)
        trace.r.append(8.0 if 20.0 <= t < 31.25 else 0.0)
    speed, heading = faults.window_errors(trace, 0.0)
    assert speed == pytest.approx(0.01) and heading == 0.0    # the 11 s turn is left out
    trace.r = [0.0] * len(trace.t)               # a boat that did not turn: it counts
    assert faults.window_errors(trace, 0.0)[1] > 3.0
