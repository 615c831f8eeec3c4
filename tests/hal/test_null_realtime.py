"""Null backends and the vehicle's monotonic clock."""
from __future__ import annotations

import time

from hal.interfaces import MOTORS_OFF, MotorCommand
from hal.null import NullCompass, NullGps, NullImuGps, NullMotorOutput, NullRcInput
from hal.realtime import MonotonicClock


def test_null_backends_report_nothing_and_accept_writes():
    assert NullImuGps().poll() == ([], [])
    assert NullCompass().poll() == [] and NullGps().poll() == [] and NullRcInput().poll() == []
    assert NullImuGps().stats.frames_ok == 0
    motors = NullMotorOutput()
    motors.write(MotorCommand(0.3, 0.7), armed=True)
    motors.write(MOTORS_OFF, armed=False)
    assert motors.writes == 2 and motors.last_command == MOTORS_OFF and not motors.last_armed


def test_monotonic_clock_never_returns_early_and_keeps_absolute_deadlines():
    clock = MonotonicClock()
    start = clock.now()
    deadlines = [start + 0.002 * k for k in range(1, 6)]
    for deadline in deadlines:
        clock.sleep_until(deadline)
        assert clock.now() >= deadline
    clock.sleep_until(start)                      # a passed deadline returns at once
    assert clock.now() >= deadlines[-1]
    assert abs(clock.now() - time.monotonic()) < 1.0
