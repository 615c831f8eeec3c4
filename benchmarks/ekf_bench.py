"""Cost of the navigation EKF per call (microseconds): predict, GPS update, compass update,
estimate, and a whole 50 Hz tick with the updates due in it (IMU 100 Hz, GPS 4 Hz, compass 10 Hz).

The baseline, in the same run, is filterpy's ExtendedKalmanFilter alone doing the same algebra
on the same matrices and the same call mix (one predict per tick, a 1 x 1 compass update every
5th tick, a 4 x 4 GPS position + velocity update twice in 25 ticks): the ratio says how much of
the EKF's time is filterpy's and how much is ours (process model, Jacobians, gating, checks).

    python benchmarks/ekf_bench.py [--ticks N]
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

from filterpy.kalman import ExtendedKalmanFilter

from autopilot.estimation import EkfParams, NavigationEkf
from hal.geodesy import LocalFrame
from hal.interfaces import CompassHeading, GpsFix, ImuSample

G_M_S2 = 9.80665


class _FilterpyAlone:
    """filterpy's ExtendedKalmanFilter alone, started from a NavigationEkf's state and matrices
    (a converged filter), doing one tick of the same call mix with the model values given."""

    def __init__(self, ekf: NavigationEkf) -> None:
        kf = ekf._kf
        self.kf = bare = ExtendedKalmanFilter(kf.dim_x, kf.dim_z)
        bare.x, bare.P, bare.F, bare.Q = kf.x.copy(), kf.P.copy(), ekf._F_imu.copy(), ekf._Q_imu.copy()
        self.H_psi, self.R_psi = ekf._H_psi.copy(), ekf._R_psi.copy()
        self.H_gps, self.R_gps = ekf._H_gps.copy(), ekf._R_gps.copy()
        self.hx_psi, self.hx_gps = self.H_psi @ bare.x, self.H_gps @ bare.x
        self.z_psi, self.z_gps = self.hx_psi + 0.001, self.hx_gps + 0.01

    def tick(self, compass: bool, gps: bool) -> None:
        bare = self.kf
        bare.predict()
        if compass:
            bare.update(self.z_psi, lambda _x: self.H_psi, lambda _x: self.hx_psi, self.R_psi)
        if gps:
            bare.update(self.z_gps, lambda _x: self.H_gps, lambda _x: self.hx_gps, self.R_gps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20000, help="50 Hz ticks to run (default 20000)")
    ticks = ap.parse_args().ticks
    frame = LocalFrame(26.0937, -80.1109)
    ekf = NavigationEkf(frame, EkfParams())
    cost: dict[str, list[float]] = {"predict": [], "update_gps": [], "update_compass": [],
                                    "estimate": [], "tick": []}
    clock = time.perf_counter
    speed, rate = 1.5, math.radians(3.0)          # a steady turn at 1.5 m/s
    warm_up = ticks // 10
    bare, cpu_s, bare_s = None, 0.0, 0.0
    for k in range(ticks):
        t = k * 0.02
        psi = rate * t
        north, east = speed / rate * math.sin(psi), speed / rate * (1.0 - math.cos(psi))
        imu = ImuSample(t, 0.0, 0.0, psi, 0.0, 0.0, rate, 0.0, speed * rate, -G_M_S2)
        heading = CompassHeading(t, psi % (2 * math.pi)) if k % 5 == 0 else None
        fix = None
        if k % 25 in (0, 12):                        # 4 Hz on a 50 Hz loop: 12.5 ticks apart
            lat, lon, _ = frame.to_geodetic(north, east, 0.0)
            fix = GpsFix(t, lat, lon, 0.0, speed * math.cos(psi), speed * math.sin(psi), True)
        c0 = time.process_time()
        t0 = clock()
        ekf.predict(t, imu)
        t1 = clock()
        if heading is not None:
            ekf.update_compass(heading)
        t2 = clock()
        if fix is not None:
            ekf.update_gps(fix)
        t3 = clock()
        ekf.estimate()
        t4 = clock()
        c1 = time.process_time()
        if k >= warm_up:                             # interleaved, so both see the same load
            cpu_s += c1 - c0
            bare = _FilterpyAlone(ekf) if bare is None else bare
            c1 = time.process_time()
            bare.tick(heading is not None, fix is not None)
            bare_s += time.process_time() - c1
        cost["predict"].append(t1 - t0)
        if heading is not None:
            cost["update_compass"].append(t2 - t1)
        if fix is not None:
            cost["update_gps"].append(t3 - t2)
        cost["estimate"].append(t4 - t3)
        cost["tick"].append(t4 - t0)
    print(f"NavigationEkf, {ticks} ticks at 50 Hz (us per call)")
    print(f"{'call':16s} {'median':>8s} {'p90':>8s} {'p99':>8s}")
    for name, samples in cost.items():
        us = sorted(s * 1e6 for s in samples[len(samples) // 10:])   # drop warm-up
        print(f"{name:16s} {statistics.median(us):8.1f} {us[int(0.9 * len(us))]:8.1f} {us[int(0.99 * len(us))]:8.1f}")
    n = ticks - warm_up
    print(f"CPU per tick (mean, process time, after warm-up): NavigationEkf {cpu_s / n * 1e6:.1f} us, "
          f"filterpy alone on the same call mix {bare_s / n * 1e6:.1f} us (ratio {cpu_s / bare_s:.2f})")


if __name__ == "__main__":
    main()
