"""The tick's measurements from the HAL: only valid samples count.

A sensor that sends only NaN or impossible values goes stale like one that sends nothing, so
the failsafes learn the time of the last *valid* input of each kind here; RC frames go to the
failsafes (presence, the receiver's own failsafe flag) and to the pilot's inputs.  The IMU's
samples pass through :class:`ImuInput`: the tick's valid samples become one (their mean rates
and accelerations, ``tick_mean``), the accelerometer's calibration (INS_ACCOFFS, INS_ACCSCAL) is
applied to it for the EKF, and a running calibration gets the samples raw.
"""
from __future__ import annotations

from typing import Callable

from autopilot.accel_calibration import AccelCalibration
from autopilot.accel_offsets import AccelParameters, corrected, is_identity
from autopilot.failsafe import FailsafeMonitor
from autopilot.params import ParamRegistry
from autopilot.rc import PilotInput
from hal.interfaces import CompassHeading, GpsFix, HalBundle, ImuSample


def tick_mean(samples: list[ImuSample]) -> ImuSample:
    """The tick's valid samples as one: the newest's time, counters and attitude, the mean of
    their rates and accelerations.  The IMU sends faster than the loop runs; the EKF's
    prediction integrates the rate over the tick, whose best estimate is the mean of every
    sample in it, and the mean's white noise is 1/sqrt(n) of one sample's, which the heading
    loop's rate gain and motor-lag lead would otherwise amplify into moment noise
    (``control.dobs``).  After a stalled loop the mean covers the stall: the EKF's heading
    integral over it is right, and the next tick's rate is fresh.  One sample is returned as it is."""
    newest = samples[-1]
    if len(samples) == 1:
        return newest
    n = len(samples)
    gx = gy = gz = ax = ay = az = 0.0
    for s in samples:
        gx, gy, gz = gx + s.gyro_x_rad_s, gy + s.gyro_y_rad_s, gz + s.gyro_z_rad_s
        ax, ay, az = ax + s.accel_x_m_s2, ay + s.accel_y_m_s2, az + s.accel_z_m_s2
    return newest._replace(gyro_x_rad_s=gx / n, gyro_y_rad_s=gy / n, gyro_z_rad_s=gz / n,
                           accel_x_m_s2=ax / n, accel_y_m_s2=ay / n, accel_z_m_s2=az / n)


class ImuInput:
    """Where the XSENS's samples enter the autopilot.  ``take`` returns the tick's valid
    samples as one (``tick_mean``; it holds over the tick) with INS_ACCOFFS / INS_ACCSCAL
    applied (``accel_offsets.corrected``; offsets 0 and scales 1: the sample itself); while
    ``calibration`` runs it gets every valid sample of the tick, raw, and the tick's valid GPS
    fixes (whether the boat moves)."""

    def __init__(self, params: ParamRegistry, event: Callable[[str, str], None]) -> None:
        self.calibration = AccelCalibration(params, event)
        self.p = params.view(AccelParameters)
        self.identity = is_identity(self.p)
        params.bind(AccelParameters, self._set)

    def _set(self, p: AccelParameters) -> None:
        self.p, self.identity = p, is_identity(p)

    def take(self, samples: list[ImuSample], fixes: list[GpsFix], now_s: float) -> ImuSample | None:
        valid = [s for s in samples if s.valid]
        if self.calibration.running:
            self.calibration.take(valid, fixes, now_s)
        if not valid:
            return None
        imu = tick_mean(valid)
        return imu if self.identity else corrected(imu, self.p)


def poll_inputs(hal: HalBundle, monitor: FailsafeMonitor, pilot: PilotInput, imu_input: ImuInput,
                now_s: float) -> tuple[ImuSample | None, list[GpsFix], list[CompassHeading]]:
    """The tick's IMU sample (``tick_mean`` of the valid ones, calibrated), the valid fixes and headings."""
    imu_samples, fixes = hal.imu_gps.poll()
    headings = hal.compass.poll()
    if hal.gps is not None:
        fixes = fixes + hal.gps.poll()
    for frame in hal.rc.poll():
        monitor.rc_frame(frame.t_s, not frame.frame_lost, frame.failsafe)
        pilot.take(frame)
    headings = [h for h in headings if h.valid] if headings else headings   # most ticks: none
    if headings:
        monitor.last_compass_s = headings[-1].t_s
    fixes = [fix for fix in fixes if fix.valid] if fixes else fixes   # in range for LocalFrame
    if fixes:
        monitor.last_gps_s = fixes[-1].t_s
    imu = imu_input.take(imu_samples, fixes, now_s)
    if imu is not None:
        monitor.last_imu_s = imu.t_s
        if imu.orientation_ok:
            monitor.last_attitude_s = imu.t_s
    return imu, fixes, headings
