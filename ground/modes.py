"""Mode numbering on the wire.

HEARTBEAT.custom_mode carries ``autopilot.status.Mode`` unchanged: with
``MAV_AUTOPILOT_ARDUPILOTMEGA`` and ``MAV_TYPE_SURFACE_BOAT`` MAVProxy, QGroundControl
and MAVSDK decode it with ArduPilot Rover's table (MANUAL 0, HOLD 4, AUTO 10, GUIDED 15).
TEST (20) has no Rover name; ground stations show it as a number.

Standard modes (MAVLink ``MAV_STANDARD_MODE``, as QGroundControl and MAVSDK map them for
ArduPilot): AUTO flies the mission (MISSION), RTL goes home (value 5: SAFE_RECOVERY in the
dialect installed here, RETURN_HOME in newer MAVLink; QGC reads both as "Return"), LOITER
keeps a position (POSITION_HOLD).  HOLD only idles the jets (the boat drifts, it holds no
position), so it is NON_STANDARD, like MANUAL, GUIDED and TEST.

HEARTBEAT.base_mode: the custom-mode flag, the armed flag, MANUAL_INPUT in MANUAL, and
GUIDED | STABILIZE in the modes that steer on the estimate (AUTO, RTL, LOITER, GUIDED), with
AUTO in those that follow a plan of their own (AUTO, RTL).
"""
from __future__ import annotations

from autopilot.status import Mode

from .dialect import mavlink2

STANDARD_MODE = {Mode.AUTO: mavlink2.MAV_STANDARD_MODE_MISSION,
                 Mode.RTL: mavlink2.MAV_STANDARD_MODE_SAFE_RECOVERY,
                 Mode.LOITER: mavlink2.MAV_STANDARD_MODE_POSITION_HOLD}
NAVIGATING = frozenset({Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.GUIDED})   # steer on the estimate
PLANNED = frozenset({Mode.AUTO, Mode.RTL})                                # targets of their own
ADVANCED = frozenset({Mode.TEST})                                         # AVAILABLE_MODES flag
MODE_BY_STANDARD = {number: mode for mode, number in STANDARD_MODE.items()}


def standard_mode(mode: Mode) -> int:
    return STANDARD_MODE.get(mode, mavlink2.MAV_STANDARD_MODE_NON_STANDARD)


def mode_properties(mode: Mode) -> int:
    """AVAILABLE_MODES.properties."""
    return mavlink2.MAV_MODE_PROPERTY_ADVANCED if mode in ADVANCED else 0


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
    if mode in NAVIGATING:
        flags |= mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode in PLANNED:
        flags |= mavlink2.MAV_MODE_FLAG_AUTO_ENABLED
    return flags
