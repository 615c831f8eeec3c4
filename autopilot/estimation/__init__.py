"""Navigation estimation: the EKF that turns IMU, GPS and compass data into an Estimate."""
from autopilot.estimation.ekf import STATE_NAMES, NavigationEkf, wrap_pi
from autopilot.estimation.gate import Innovation, InnovationGate, Verdict
from autopilot.estimation.params import EkfParams

__all__ = ["EkfParams", "Innovation", "InnovationGate", "NavigationEkf", "STATE_NAMES", "Verdict", "wrap_pi"]
