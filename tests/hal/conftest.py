"""Shared helpers of the HAL tests."""
from __future__ import annotations

import pytest

from hal.interfaces import Clock


class ManualClock(Clock):
    """A clock the test moves by hand; ``sleep_until`` jumps and runs a hook (a 'device')."""

    def __init__(self, t_s: float = 0.0, on_sleep=None) -> None:
        self.t_s = t_s
        self.on_sleep = on_sleep
        self.sleeps = 0

    def now(self) -> float:
        return self.t_s

    def sleep_until(self, t_s: float) -> None:
        self.sleeps += 1
        self.t_s = max(self.t_s, t_s)
        if self.on_sleep is not None:
            self.on_sleep()


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()
