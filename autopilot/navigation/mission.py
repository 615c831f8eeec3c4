"""The stored mission: validated as a whole, immutable, replaced atomically.

``Mission.from_items(items)`` checks a complete upload (item 0 is home, as ArduPilot and
QGroundControl send it; its position is not flown) and raises :class:`MissionError` naming the
first item and field that is wrong; the caller keeps the old mission.  A ``Mission`` is a
frozen tuple, so swapping one in is a single assignment: the executor never sees half a
mission.

Checked: at most ``MAX_ITEMS`` items numbered 0..N-1, no parameter infinite (NaN is MAVLink's
"unused / default": QGroundControl writes null, MAVSDK sends NaN; ``param`` reads it as the
default), x/y integers,
latitude/longitude in range for the commands that carry a position (global frames only: the
executor flies lat/lon), DO_JUMP targets that exist, non-negative times, radii and servo
numbers.  Commands the vehicle does not know are *accepted*: the executor skips them with an
event and goes on, as ArduPilot does, so a mission planned for another vehicle still flies
what it can.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from autopilot.errors import AutopilotError
from autopilot.navigation.items import (CONDITION_DELAY, DO_CHANGE_SPEED, DO_JUMP, DO_SET_HOME,
                                        DO_SET_RELAY, DO_SET_SERVO, GLOBAL_FRAMES,
                                        MISSION_TYPE_MISSION, NAV_DELAY, NAV_LOITER_TIME,
                                        NAV_LOITER_UNLIM, NAV_RETURN_TO_LAUNCH, NAV_WAYPOINT,
                                        MissionItem)

MAX_ITEMS = 500
NAV_LAST = 95                     # MAV_CMD_NAV_LAST: commands up to this id are navigation commands
POSITIONED = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME})
NAV_SUPPORTED = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH,
                           NAV_DELAY})
DO_SUPPORTED = frozenset({DO_CHANGE_SPEED, DO_SET_HOME, DO_SET_SERVO, DO_SET_RELAY, CONDITION_DELAY})
SERVO_PULSE_US = (500, 2500)
COMMAND_NAMES = {NAV_WAYPOINT: "NAV_WAYPOINT", NAV_LOITER_UNLIM: "NAV_LOITER_UNLIM",
                 NAV_LOITER_TIME: "NAV_LOITER_TIME", NAV_RETURN_TO_LAUNCH: "NAV_RETURN_TO_LAUNCH",
                 NAV_DELAY: "NAV_DELAY", CONDITION_DELAY: "CONDITION_DELAY", DO_JUMP: "DO_JUMP",
                 DO_CHANGE_SPEED: "DO_CHANGE_SPEED", DO_SET_HOME: "DO_SET_HOME",
                 DO_SET_RELAY: "DO_SET_RELAY", DO_SET_SERVO: "DO_SET_SERVO"}


class MissionError(AutopilotError, ValueError):
    """A mission upload that cannot be stored; the message names the item and the field."""


def command_name(command: int) -> str:
    return COMMAND_NAMES.get(command, f"command {command}")


def param(value: float, default: float) -> float:
    """A mission parameter, NaN read as ``default`` (MAVLink: NaN = unused / default)."""
    return default if value != value else value


def is_nav(command: int) -> bool:
    """ArduPilot's AP_Mission::is_nav_cmd: ids up to MAV_CMD_NAV_LAST navigate."""
    return command <= NAV_LAST


def check_item_fields(item: object, i: int, what: str, mission_type: int) -> MissionItem:
    """The checks every stored item passes (mission, fence, rally); returns the item."""
    if not isinstance(item, MissionItem):
        raise MissionError(f"{what} item {i}: not a MissionItem ({type(item).__name__})")
    if item.seq != i:
        raise MissionError(f"{what} item {i}: seq {item.seq} (items must be numbered 0..N-1)")
    if item.mission_type != mission_type:
        raise MissionError(f"{what} item {i}: mission_type {item.mission_type}, expected {mission_type}")
    for name in ("param1", "param2", "param3", "param4", "z"):
        value = getattr(item, name)
        if not isinstance(value, (int, float)) or math.isinf(value):
            raise MissionError(f"{what} item {i}: {name} = {value!r} is not a number or NaN")
    if not (isinstance(item.x, int) and isinstance(item.y, int)):
        raise MissionError(f"{what} item {i}: x, y must be integers (degrees * 1e7)")
    return item


def check_position(item: MissionItem, i: int, what: str) -> None:
    if item.frame not in GLOBAL_FRAMES:
        raise MissionError(f"{what} item {i} ({command_name(item.command)}): frame {item.frame} "
                           f"is not a global (latitude/longitude) frame")
    if not -900_000_000 <= item.x <= 900_000_000:
        raise MissionError(f"{what} item {i}: latitude {item.x * 1e-7:g} deg outside -90..90")
    if not -1_800_000_000 <= item.y <= 1_800_000_000:
        raise MissionError(f"{what} item {i}: longitude {item.y * 1e-7:g} deg outside -180..180")


def _non_negative(item: MissionItem, i: int, name: str, meaning: str) -> None:
    if getattr(item, name) < 0.0:
        raise MissionError(f"mission item {i} ({command_name(item.command)}): {name} ({meaning}) = "
                           f"{getattr(item, name)!r} is negative")


def _check_semantics(item: MissionItem, i: int, n_items: int) -> None:
    c = item.command
    if c in POSITIONED or (c == DO_SET_HOME and item.param1 != 1.0) or (i == 0 and item.frame in GLOBAL_FRAMES):
        check_position(item, i, "mission")
    if c == NAV_WAYPOINT:
        _non_negative(item, i, "param1", "hold time s")
        _non_negative(item, i, "param2", "acceptance radius m")
    elif c in (NAV_LOITER_TIME, CONDITION_DELAY):
        _non_negative(item, i, "param1", "time s")
    elif c == NAV_DELAY and item.param1 < 0.0 and item.param1 != -1.0:
        raise MissionError(f"mission item {i} (NAV_DELAY): param1 = {item.param1!r} (seconds >= 0, "
                           f"or -1 for a time of day)")
    elif c == DO_JUMP:
        target, repeat = item.param1, param(item.param2, 0.0)
        if not (math.isfinite(target) and target == int(target) and 1 <= target < n_items) or target == i:
            raise MissionError(f"mission item {i} (DO_JUMP): target item {target!r} does not exist "
                               f"(1..{n_items - 1}, not itself)")
        if repeat != int(repeat) or repeat < -1:
            raise MissionError(f"mission item {i} (DO_JUMP): repeat count {repeat!r} (an integer "
                               f">= 0, or -1 for ever)")
    elif c in (DO_SET_SERVO, DO_SET_RELAY):
        if not math.isfinite(item.param1) or item.param1 != int(item.param1) \
                or item.param1 < (1 if c == DO_SET_SERVO else 0):
            raise MissionError(f"mission item {i} ({command_name(c)}): number param1 = {item.param1!r}")
        if c == DO_SET_SERVO and not SERVO_PULSE_US[0] <= item.param2 <= SERVO_PULSE_US[1]:
            raise MissionError(f"mission item {i} (DO_SET_SERVO): pulse param2 = {item.param2!r} us "
                               f"outside {SERVO_PULSE_US[0]}..{SERVO_PULSE_US[1]}")


@dataclass(frozen=True, slots=True)
class Mission:
    """A complete, validated mission (item 0 is home)."""

    items: tuple[MissionItem, ...] = ()

    @staticmethod
    def from_items(items: Sequence[MissionItem]) -> Mission:
        items = tuple(items)
        if len(items) > MAX_ITEMS:
            raise MissionError(f"mission of {len(items)} items exceeds {MAX_ITEMS}")
        for i, item in enumerate(items):
            check_item_fields(item, i, "mission", MISSION_TYPE_MISSION)
            _check_semantics(item, i, len(items))
        return Mission(items)

    def __len__(self) -> int:
        return len(self.items)

    def flyable_reason(self) -> str:
        """"" if AUTO can fly this mission, else why not (no items after home, no NAV item)."""
        if len(self.items) <= 1:
            return "no mission items"
        if not any(is_nav(item.command) for item in self.items[1:]):
            return "mission has no navigation items"
        return ""
