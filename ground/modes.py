"""Mode numbering on the wire.

HEARTBEAT.custom_mode carries ``autopilot.status.Mode`` unchanged: with
``MAV_AUTOPILOT_ARDUPILOTMEGA`` and ``MAV_TYPE_SURFACE_BOAT`` MAVProxy, QGroundControl
and MAVSDK decode it with ArduPilot Rover's table (MANUAL 0, HOLD 4, AUTO 10, GUIDED 15).
TEST (20) has no Rover name; ground stations show it as a number.

Standard modes (MAVLink ``MAV_STANDARD_MODE``): AUTO, the course hold of speed and
heading, is CRUISE ("maintain heading and speed"); the other modes have no standard
equivalent and are NON_STANDARD.
"""
from __future__ import annotations

from autopilot.status import Mode

from .dialect import mavlink2

STANDARD_MODE = {Mode.AUTO: mavlink2.MAV_STANDARD_MODE_CRUISE}
MODE_BY_STANDARD = {number: mode for mode, number in STANDARD_MODE.items()}


def standard_mode(mode: Mode) -> int:
    return STANDARD_MODE.get(mode, mavlink2.MAV_STANDARD_MODE_NON_STANDARD)


def mode_from_name(name: str) -> Mode:
    """Mode by (case-insensitive) name or number; ValueError naming the choices."""
    text = name.strip().upper()
    if text.isdigit() and int(text) in Mode._value2member_map_:
        return Mode(int(text))
    try:
        return Mode[text]
    except KeyError:
        choices = ", ".join(m.name for m in Mode)
        raise ValueError(f"unknown mode {name!r}: choose one of {choices}") from None


def mode_name(custom_mode: int) -> str:
    try:
        return Mode(custom_mode).name
    except ValueError:
        return f"MODE({custom_mode})"


def base_mode_flags(mode: Mode, armed: bool) -> int:
    """HEARTBEAT.base_mode: custom-mode flag always, armed flag, and the generic flags."""
    flags = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    if mode == Mode.MANUAL:
        flags |= mavlink2.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if mode in (Mode.AUTO, Mode.GUIDED):
        flags |= mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode == Mode.AUTO:
        flags |= mavlink2.MAV_MODE_FLAG_AUTO_ENABLED
    return flags
