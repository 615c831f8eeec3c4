"""Null backends for hardware that is absent: they report nothing and accept writes.

The autopilot's health monitor sees a null sensor as "no data" (never healthy), so a
missing sensor can never be mistaken for a working one.
"""
from __future__ import annotations

from hal.interfaces import (Compass, CompassHeading, Gps, GpsFix, ImuGps, ImuSample,
                            MotorCommand, MotorOutput, RcFrame, RcInput, StreamStats)


class NullImuGps(ImuGps):
    def __init__(self) -> None:
        self.stats = StreamStats()

    def poll(self) -> tuple[list[ImuSample], list[GpsFix]]:
        return [], []


class NullCompass(Compass):
    def __init__(self) -> None:
        self.stats = StreamStats()

    def poll(self) -> list[CompassHeading]:
        return []


class NullGps(Gps):
    def __init__(self) -> None:
        self.stats = StreamStats()

    def poll(self) -> list[GpsFix]:
        return []


class NullRcInput(RcInput):
    def __init__(self) -> None:
        self.stats = StreamStats()

    def poll(self) -> list[RcFrame]:
        return []


class NullMotorOutput(MotorOutput):
    """Accepts every write and remembers the last one (for status and tests)."""

    def __init__(self) -> None:
        self.last_command: MotorCommand | None = None
        self.last_armed = False
        self.last_pulses_us: tuple[int, int] = (0, 0)
        self.writes = 0

    def write(self, cmd: MotorCommand, armed: bool) -> None:
        self.last_command, self.last_armed = cmd, armed
        self.writes += 1
