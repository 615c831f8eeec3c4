"""The vehicle's estimator: the EKF behind one interface, from measurements to what it flies on.

``update`` takes a tick's good measurements (the EKF starts at the first fix unless the
configuration names an origin); ``estimate`` is the EKF's navigation solution, ``usable``
whether the vehicle may steer on it, ``nav_state`` the state navigation flies on and
``feedback`` the state the speed/heading controller flies on.  The trial layer may supply an
estimator that flies on the simulator's true state instead (its ``--feedback truth``); the
vehicle never knows which it has.
"""
from __future__ import annotations

import math
from typing import Sequence

from autopilot.estimation.ekf import NavigationEkf
from autopilot.estimation.params import EkfParams
from autopilot.navigation.navigator import NavState
from autopilot.status import Estimate
from hal.geodesy import LocalFrame
from hal.interfaces import CompassHeading, GpsFix, ImuSample


def _finite_estimate(e: Estimate) -> bool:
    return all(map(math.isfinite, (e.north_m, e.east_m, e.psi_rad, e.u_m_s, e.v_m_s, e.r_rad_s)))


class Estimator:
    """The EKF estimator; ``frame`` is None until it starts."""

    def __init__(self, params: EkfParams | None, t0_s: float,
                 origin_deg: tuple[float, float] | None = None) -> None:
        self.params = params or EkfParams()
        self.ekf: NavigationEkf | None = None
        self.frame: LocalFrame | None = None
        self.estimate: Estimate | None = None
        self.last_fix: GpsFix | None = None   # the newest valid fix (its altitude, satellites)
        self.ok = False                    # the last estimate is healthy and finite
        self._last = NavState(t0_s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._state_ok = False
        if origin_deg is not None:
            self.start(LocalFrame(*origin_deg))

    def start(self, frame: LocalFrame) -> None:
        self.frame = frame
        self.ekf = NavigationEkf(frame, self.params)

    @property
    def converged(self) -> bool:
        return self.ekf is not None and self.ekf.converged

    def update(self, now: float, imu: ImuSample | None, fixes: list[GpsFix],
               headings: list[CompassHeading]) -> bool:
        """One tick's good measurements; True if this started the EKF (at the first fix)."""
        started = False
        if fixes:
            self.last_fix = fixes[-1]
        if fixes and self.ekf is None:
            self.start(LocalFrame(fixes[0].lat_deg, fixes[0].lon_deg))
            started = True
        ekf = self.ekf
        if ekf is None:
            return False
        if imu is not None:   # the tick's sample (inputs.tick_mean) holds over it
            ekf.predict(imu.t_s, imu)
        else:
            ekf.predict(now, None)
        for fix in fixes:
            ekf.update_gps(fix)
        for heading in headings:
            ekf.update_compass(heading)
        self.estimate = est = ekf.estimate()
        self.ok = est.healthy and _finite_estimate(est)     # est.healthy: ekf.healthy now
        self._update_state(now)
        return started

    # ------------------------------------------------------------------ what the vehicle flies on
    def usable(self) -> bool:
        """The vehicle may steer on it now."""
        return self.estimate is not None and self.ok

    def _update_state(self, now: float) -> None:
        est = self.estimate
        if est is None or not self.ok:
            self._state_ok = False
            return
        self._last = NavState(now, est.north_m, est.east_m, est.psi_rad, est.u_m_s, est.v_m_s,
                              est.r_rad_s, now - self._last.t_s)
        self._state_ok = True

    def nav_state(self) -> NavState | None:
        """(t, north, east, psi, u, v, r, dt) of the last tick; None without a position."""
        return self._last if self._state_ok else None

    def last_state(self) -> NavState:
        """The last state there was a position for (the start state before any)."""
        return self._last

    def reference(self) -> Sequence[float] | None:
        """The true (north_m, east_m, psi_rad, u_m_s, v_m_s, r_rad_s) when it is known (a
        simulator's), else None: the control log's truth columns."""
        return None

    def feedback(self) -> tuple[float, float, float, float, float]:
        """u, v, r, psi and the surge acceleration du/dt the controller flies on."""
        e, ekf = self.estimate, self.ekf
        assert e is not None and ekf is not None          # the caller checked usable()
        return e.u_m_s, e.v_m_s, e.r_rad_s, e.psi_rad, ekf.surge_acceleration()
