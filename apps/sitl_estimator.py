"""The estimator of a simulated vehicle: the EKF, with the simulator's true pose as its reference.

In SITL the control log's true-state columns come from the simulator (``reference``).  With
``fly_on_truth`` (``usv-sim run --feedback truth``, for debugging a controller or a guidance law
apart from the EKF) the estimator is a :class:`TruthEstimator`: navigation and the controller
fly on the true state instead of the estimate; the EKF still runs and is still reported.
"""
from __future__ import annotations

from typing import Sequence

from autopilot.estimation.estimator import Estimator
from autopilot.estimation.params import EkfParams
from autopilot.navigation.navigator import NavState
from hal.sitl import SitlHal


class SimulatorEstimator(Estimator):
    """The EKF, the simulator's true pose its reference (the control log's truth columns)."""

    def __init__(self, params: EkfParams | None, t0_s: float, origin_deg: tuple[float, float] | None,
                 sitl: SitlHal) -> None:
        super().__init__(params, t0_s, origin_deg)
        self.sitl = sitl

    def reference(self) -> Sequence[float]:
        return self.sitl.true_pose()


class TruthEstimator(SimulatorEstimator):
    """``fly_on_truth``: navigation and the controller fly on the true state; the EKF still runs
    and is still reported."""

    def usable(self) -> bool:
        return True

    def _update_state(self, now: float) -> None:
        assert self.frame is not None                 # update() starts the EKF first
        s = self.sitl.truth
        n, e, _ = self.frame.to_ned(*self.sitl.true_lat_lon())
        self._last = NavState(now, n, e, s.psi_rad, s.u_m_s, s.v_m_s, s.r_rad_s, now - self._last.t_s)
        self._state_ok = True

    def feedback(self) -> tuple[float, float, float, float, float]:
        s = self.sitl.truth
        return s.u_m_s, s.v_m_s, s.r_rad_s, s.psi_rad, s.u_dot_m_s2


def simulator_estimator(params: EkfParams | None, t0_s: float, origin_deg: tuple[float, float] | None,
                        sitl: SitlHal, fly_on_truth: bool = False) -> SimulatorEstimator:
    """The estimator of the vehicle ``sitl`` simulates; ``fly_on_truth``: one that flies on the
    true state."""
    return (TruthEstimator if fly_on_truth else SimulatorEstimator)(params, t0_s, origin_deg, sitl)
