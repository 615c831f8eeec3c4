"""NavigationEkf fed by the real drivers (XBus, NMEA) reading the SITL's byte streams."""
from __future__ import annotations

import math

import numpy as np
from autopilot.estimation import EkfParams, NavigationEkf, wrap_pi
from hal.sitl import SitlHal
from sim.simulator import Simulator

COMMANDS = ((0.45, 0.45), (0.7, 0.3), (0.3, 0.65))   # straight, turn to stbd, turn to port: 10 s each


def fly_open_loop(faults: list[str], duration_s: float, seed: int = 0) -> dict[str, np.ndarray]:
    """50 Hz loop as in autopilot.core: poll, predict with the latest IMU sample, update."""
    sim = Simulator(seed=seed, u0_m_s=1.0, psi0_rad=math.radians(150.0))
    hal = SitlHal(sim, seed=seed, faults=faults)
    bundle = hal.bundle
    ekf = NavigationEkf(hal.frame, EkfParams())
    rows = []
    for k in range(1, round(duration_s / 0.02) + 1):
        t = k * 0.02
        sim.set_command(*COMMANDS[int(t // 10.0) % 3])
        bundle.clock.sleep_until(t)
        imus, fixes = bundle.imu_gps.poll()
        ekf.predict(imus[-1].t_s if imus else t, imus[-1] if imus else None)
        for fix in fixes:
            ekf.update_gps(fix)
        for heading in bundle.compass.poll():
            ekf.update_compass(heading)
        e, s = ekf.estimate(t), hal.truth
        rows.append((t, wrap_pi(e.psi_rad - s.psi_rad), e.u_m_s - s.u_m_s,
                     math.hypot(e.north_m - s.north_m, e.east_m - s.east_m), e.gps_ok, e.healthy))
    hal.close()
    a = np.array(rows, dtype=float)
    return {"t": a[:, 0], "psi": a[:, 1], "u": a[:, 2], "pos": a[:, 3], "gps_ok": a[:, 4] > 0,
            "healthy": a[:, 5] > 0}


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def test_sitl_accuracy_and_glitch_rejection():
    run = fly_open_loop(["gps-glitch@30:2"], duration_s=60.0)
    m = run["t"] > 10.0
    assert math.degrees(rms(run["psi"][m])) <= 0.5
    assert rms(run["u"][m]) <= 0.05
    assert rms(run["pos"][m]) <= 2.0
    assert np.max(run["pos"][(run["t"] > 29.0) & (run["t"] < 45.0)]) <= 3.0
    assert run["healthy"][m].all()


def test_sitl_gps_loss_flagged_within_one_second():
    run = fly_open_loop(["gps-loss@20:10"], duration_s=35.0)
    t, ok = run["t"], run["gps_ok"]
    assert ok[(t > 10.0) & (t < 20.0)].all()
    assert t[(t >= 20.0) & ~ok][0] <= 21.0
    assert not ok[(t > 21.0) & (t < 30.0)].any()
    assert ok[t > 31.0].all()
    assert np.max(run["pos"][t > 10.0]) < 5.0         # dead reckoning over 10 s of loss
