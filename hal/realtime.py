"""The vehicle's clock: ``time.monotonic`` with absolute-deadline sleeps.

``sleep_until`` sleeps coarsely to ``SPIN_S`` before the deadline and then spins, so a
fixed-rate loop that schedules ``t_next = t_prev + period`` never drifts: lateness of
one wake-up does not move the next deadline.
"""
from __future__ import annotations

import time

from hal.interfaces import Clock


class MonotonicClock(Clock):
    SPIN_S = 0.0015   # the kernel's sleep granularity and wake-up latency, with margin
    realtime = True

    def now(self) -> float:
        return time.monotonic()

    def wall_late_s(self, t_s: float) -> float:
        return time.monotonic() - t_s

    def sleep_until(self, t_s: float) -> None:
        remaining = t_s - time.monotonic()
        if remaining > self.SPIN_S:
            time.sleep(remaining - self.SPIN_S)
        while time.monotonic() < t_s:
            pass
